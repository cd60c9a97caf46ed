//! Compile estimator specs from a build script: each `*.est` file becomes a `no_std`,
//! allocation-free Rust module in `OUT_DIR`, the same module `estc gen` prints (or, with
//! [`Lang::C`], the C99 header and source `estc gen --lang c` prints).
//!
//! ```toml
//! [dependencies]
//! estimator-core = "0.1"     # the generated module's only run-time dependency
//!
//! [build-dependencies]
//! estc-build = "0.1"
//! ```
//!
//! ```no_run
//! // build.rs
//! fn main() -> Result<(), estc_build::Error> {
//!     estc_build::Config::new()
//!         .precision(estc_build::Precision::F32) // default: the spec's own precision
//!         .fix(["S_g", "S_a", "beta_a"])         // parameters folded in at their defaults
//!         .rank_one(estc_build::RankOne::Looped) // Unrolled | Looped | Auto (default)
//!         .predict(estc_build::Predict::Cheapest)
//!         .compile(&["filters/tracking.est"])
//! }
//! ```
//!
//! or, with every option at its default, `estc_build::compile(&["filters/tracking.est"])`.
//!
//! The same filter as C99 for a C or mixed project, [`Lang::C`]: `OUT_DIR/tracking.h` and
//! `OUT_DIR/tracking.c` (what `estc gen --lang c` writes), to compile with the `cc` crate
//! or your own build:
//!
//! ```no_run
//! // build.rs
//! fn main() -> Result<(), estc_build::Error> {
//!     estc_build::Config::new()
//!         .lang(estc_build::Lang::C)
//!         .precision(estc_build::Precision::F32)
//!         .compile(&["filters/tracking.est"])?;
//!     // then, e.g. with `cc`: cc::Build::new()
//!     //     .file(Path::new(&env::var("OUT_DIR")?).join("tracking.c"))
//!     //     .flag("-ffp-contract=off")   // the Rust module's bits: no fused multiply-add
//!     //     .compile("tracking");
//!     Ok(())
//! }
//! ```
//!
//! The spec declaring `estimator tracking;` is written to `OUT_DIR/tracking.rs`; include it
//! with `estimator_core::include_filter!` (the run-time crate's, as `estc-build` is only a
//! build-dependency), which declares the module:
//!
//! ```text
//! // src/main.rs
//! estimator_core::include_filter!(mod tracking);
//!
//! fn main() {
//!     let mut filter = tracking::Filter::new();
//!     filter.predict(0.04, &tracking::Inputs::default());
//!     let _ = filter.update_gyro([0.01, -0.02, 0.0]);
//! }
//! ```
//!
//! (Not compiled as a doc test: it needs a build script's `OUT_DIR`. `tests/user_crate.rs`
//! builds and runs a crate doing exactly this.)
//!
//! What [`Config::compile`] does, for each spec:
//! - a relative path is relative to the crate (`CARGO_MANIFEST_DIR`), and it prints
//!   `cargo:rerun-if-changed=<spec>`, so cargo reruns the build script when a spec changes
//!   and only then;
//! - a spec error fails the build with the diagnostics `estc check` prints (file, line,
//!   column, the source line, what was expected), for every spec at once;
//! - the module (C: each of the two files) is written only when its text changed, so an
//!   unchanged spec recompiles nothing;
//! - with [`Config::check`], nothing is written: a committed module (or C file) that differs
//!   from what the spec generates now fails the build with a short summary of the
//!   differences.
//!
//! The options are `estc gen`'s, through the same call
//! ([`codegen::emit::generate`]): the same spec and options give the same bytes.

mod error;

use std::collections::BTreeMap;
use std::env;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use codegen::emit::GenOptions;
use codegen::lower::{PredictStrategy, RankOneStyle};
use estimator_spec::model::Precision as SpecPrecision;

pub use error::Error;

/// Compiles `specs` into `OUT_DIR` with every option at its default (the spec's precision,
/// the automatic rank-one style, the cheapest `predict`, no parameter fixed).
pub fn compile(specs: &[impl AsRef<Path>]) -> Result<(), Error> {
    Config::new().compile(specs)
}

/// The scalar type of the generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    F32,
    F64,
}

/// How each row's rank-one covariance correction is written (`estc gen --rank-one`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RankOne {
    /// Straight-line code: fastest, largest.
    Unrolled,
    /// One shared loop over the stored triangle (`estimator_core::correct`): the smallest
    /// flash, more instructions. The `generated` crate's `size-first` feature.
    Looped,
    /// Unrolled for rows touching at most 256 stored covariance entries, looped above.
    #[default]
    Auto,
}

/// How `predict` computes `F P Fᵀ` (`estc gen --predict`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Predict {
    /// Every strategy built, the one with the fewest operations kept.
    #[default]
    Cheapest,
    /// F factored into elementary row-group factors applied to P in place.
    Chained,
    /// `M = F P` where needed, then `M Fᵀ` on the stored triangle.
    Staged,
    /// Every new entry `Σ F_ik P_kl F_jl` expanded at once.
    Expanded,
}

/// The language of the generated code (`estc gen --lang`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Lang {
    /// A `no_std` Rust module, `<out dir>/<estimator name>.rs`.
    #[default]
    Rust,
    /// A C99 header and source, `<out dir>/<estimator name>.h` and `.c`, every file-scope
    /// name prefixed with the estimator's name; compile the source with
    /// `-ffp-contract=off` (and without `-ffast-math`) for the Rust module's bits.
    C,
}

/// The build of one or more specs: options, where the modules go, write or check.
#[derive(Clone, Debug, Default)]
pub struct Config {
    options: GenOptions,
    lang: Lang,
    out_dir: Option<PathBuf>,
    check: bool,
}

impl Config {
    /// Every option at its default; modules go to `OUT_DIR`.
    pub fn new() -> Self {
        Self::default()
    }

    /// The scalar type of the generated code, instead of the spec's `precision`.
    pub fn precision(mut self, precision: Precision) -> Self {
        self.options.precision = Some(match precision {
            Precision::F32 => SpecPrecision::F32,
            Precision::F64 => SpecPrecision::F64,
        });
        self
    }

    /// Fixes these parameters at their spec defaults: they leave the run-time `Params` and
    /// fold into the code (an identity gain matrix then costs nothing). Adds to the
    /// parameters fixed so far; a name the spec does not declare fails the build.
    pub fn fix<I, S>(mut self, params: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let fixed = &mut self.options.lower.fixed_params;
        fixed.extend(params.into_iter().map(Into::into));
        self
    }

    /// How each row's covariance correction is written.
    pub fn rank_one(mut self, style: RankOne) -> Self {
        self.options.rank_one = match style {
            RankOne::Unrolled => RankOneStyle::Unrolled,
            RankOne::Looped => RankOneStyle::Looped,
            RankOne::Auto => RankOneStyle::DEFAULT,
        };
        self
    }

    /// The smallest flash: [`RankOne::Looped`], what the `generated` crate's `size-first`
    /// feature chooses (pair it with `opt-level = "z"` in your profile).
    pub fn size_first(self) -> Self {
        self.rank_one(RankOne::Looped)
    }

    /// How `predict` computes `F P Fᵀ`.
    pub fn predict(mut self, strategy: Predict) -> Self {
        self.options.lower.predict = match strategy {
            Predict::Cheapest => PredictStrategy::Cheapest,
            Predict::Chained => PredictStrategy::Chained,
            Predict::Staged => PredictStrategy::Staged,
            Predict::Expanded => PredictStrategy::Expanded,
        };
        self
    }

    /// The language of the generated files: a Rust module (the default) or a C header
    /// and source ([`Lang::C`]), each written (or checked) as a module is.
    pub fn lang(mut self, lang: Lang) -> Self {
        self.lang = lang;
        self
    }

    /// Where the modules go instead of `OUT_DIR` (relative: to the crate), e.g. a
    /// directory of your sources whose generated files you commit; created if missing.
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// With `true`, write nothing: compare each module already in the output directory
    /// with what its spec generates now, and fail the build with a short summary of the
    /// differences when one is stale or missing (for a generated file you commit; it
    /// also prints `cargo:rerun-if-changed` for that file).
    ///
    /// A common pattern checks by default and regenerates on request:
    /// `.check(std::env::var_os("ESTC_REGENERATE").is_none())`, with
    /// `println!("cargo:rerun-if-env-changed=ESTC_REGENERATE")` in your build script.
    ///
    /// ```
    /// # fn main() -> Result<(), Box<dyn std::error::Error>> {
    /// let dir = std::env::temp_dir().join(format!("estc-build-doc-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// let spec = dir.join("cart.est");
    /// let cart = "estimator cart;\nperiod dt = 0.01;\nstate p: scalar { init_var = 1.0; }\n\
    ///             state v: scalar { noise density = 0.1; }\nprocess { p = p + dt * v; }\n\
    ///             measurement pos: scalar { model = p; variance = 0.01; }\n";
    /// std::fs::write(&spec, cart)?;
    ///
    /// // Generate the module you commit, then check it as a build script would.
    /// let committed = dir.join("src-generated");
    /// estc_build::Config::new().out_dir(&committed).compile(&[&spec])?;
    /// assert!(committed.join("cart.rs").exists());
    /// estc_build::Config::new().out_dir(&committed).check(true).compile(&[&spec])?;
    ///
    /// // The spec changes, the committed module does not: the check fails, and says so.
    /// std::fs::write(&spec, cart.replace("variance = 0.01", "variance = 0.04"))?;
    /// let stale = estc_build::Config::new().out_dir(&committed).check(true).compile(&[&spec]);
    /// let message = stale.unwrap_err().to_string();
    /// assert!(message.contains("cart.rs"), "{message}");
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok(())
    /// # }
    /// ```
    pub fn check(mut self, check: bool) -> Self {
        self.check = check;
        self
    }

    /// Compiles every spec, writing (or checking) `<out dir>/<estimator name>.rs` (with
    /// [`Lang::C`]: `.h` and `.c`). Every spec is compiled even when an earlier one fails;
    /// the error holds every failure.
    pub fn compile(&self, specs: &[impl AsRef<Path>]) -> Result<(), Error> {
        let crate_dir = env::var_os("CARGO_MANIFEST_DIR").map(PathBuf::from);
        let out_dir = self.resolve_out_dir(crate_dir.as_deref())?;
        let mut failures = Vec::new();
        // Estimator name → the spec that declared it, so two specs never share a file.
        let mut names: BTreeMap<String, PathBuf> = BTreeMap::new();
        for spec in specs {
            let spec = spec.as_ref();
            if let Err(failure) = self.compile_one(spec, crate_dir.as_deref(), &out_dir, &mut names)
            {
                failures.push(failure);
            }
        }
        if failures.is_empty() {
            Ok(())
        } else {
            Err(Error::new(failures))
        }
    }

    fn resolve_out_dir(&self, crate_dir: Option<&Path>) -> Result<PathBuf, Error> {
        match &self.out_dir {
            Some(dir) => Ok(resolve(crate_dir, dir)),
            None => env::var_os("OUT_DIR").map(PathBuf::from).ok_or_else(|| {
                Error::new(vec![
                    "OUT_DIR is not set: call `compile` from a build script, or choose \
                     the output directory with `Config::out_dir`"
                        .to_owned(),
                ])
            }),
        }
    }

    /// One spec: loaded, generated, written or checked; the failure's whole message.
    fn compile_one(
        &self,
        spec: &Path,
        crate_dir: Option<&Path>,
        out_dir: &Path,
        names: &mut BTreeMap<String, PathBuf>,
    ) -> Result<(), String> {
        let path = resolve(crate_dir, spec);
        rerun_if_changed(&path);
        let shown = spec.display();
        let model = estimator_spec::load_file_as(&path, &shown.to_string())
            .map_err(|diags| format!("could not compile `{shown}`:\n{}", diags.render(false)))?;
        if let Some(first) = names.insert(model.name.clone(), spec.to_owned()) {
            let ext = match self.lang {
                Lang::Rust => "rs",
                Lang::C => "{h,c}",
            };
            return Err(format!(
                "`{}` and `{shown}` both declare `estimator {};`: both would be written to \
                 `{}.{ext}` (rename one estimator, or compile them into different directories)",
                first.display(),
                model.name,
                model.name
            ));
        }
        let source_name = codegen::emit::source_name(spec);
        let files = self
            .generate(&model, &source_name)
            .map_err(|e| format!("could not compile `{shown}`: {e}"))?;
        // Every file is checked (or written), each failure reported.
        let failures: Vec<String> = files
            .iter()
            .filter_map(|(file, text)| {
                let target = out_dir.join(file);
                if self.check {
                    self.check_one(spec, &target, file, text).err()
                } else {
                    write_if_changed(&target, text).err()
                }
            })
            .collect();
        if failures.is_empty() {
            Ok(())
        } else {
            Err(failures.join("\n"))
        }
    }

    /// The files `model` generates in this configuration: (file name, text).
    fn generate(
        &self,
        model: &estimator_spec::model::Estimator,
        source_name: &str,
    ) -> Result<Vec<(String, String)>, codegen::emit::GenError> {
        Ok(match self.lang {
            Lang::Rust => {
                let text = codegen::emit::generate(model, source_name, &self.options)?;
                vec![(format!("{}.rs", model.name), text)]
            }
            Lang::C => {
                let files = codegen::emit::generate_c(model, source_name, &self.options)?;
                let (h, c) = (files.header_name(), files.source_name());
                vec![(h, files.header), (c, files.source)]
            }
        })
    }

    /// Check mode for one file: `target` must hold `text` (and reruns when it changes).
    fn check_one(&self, spec: &Path, target: &Path, file: &str, text: &str) -> Result<(), String> {
        rerun_if_changed(target);
        // The command names the output as the build script does (relative: to the crate).
        let shown_target = self
            .out_dir
            .as_ref()
            .map_or(target.to_owned(), |d| d.join(file));
        codegen::emit::check_file(target, text).map_err(|summary| {
            format!(
                "{summary}\n  regenerate it: {}",
                self.estc_gen_command(spec, &shown_target)
            )
        })
    }

    /// The `estc gen` command line that writes what this configuration generates.
    fn estc_gen_command(&self, spec: &Path, target: &Path) -> String {
        let options = &self.options;
        let mut command = format!("estc gen {}", spec.display());
        if self.lang == Lang::C {
            command.push_str(" --lang c");
        }
        if let Some(precision) = options.precision {
            let _ = write!(command, " --precision {}", precision.as_str());
        }
        let fixed = &options.lower.fixed_params;
        if !fixed.is_empty() {
            let _ = write!(command, " --fix {}", fixed.join(","));
        }
        let rank_one = match options.rank_one {
            RankOneStyle::Unrolled => Some("unrolled"),
            RankOneStyle::Looped => Some("looped"),
            RankOneStyle::Auto(_) => None,
        };
        if let Some(style) = rank_one {
            let _ = write!(command, " --rank-one {style}");
        }
        let predict = match options.lower.predict {
            PredictStrategy::Cheapest => None,
            PredictStrategy::Chained => Some("chained"),
            PredictStrategy::Staged => Some("staged"),
            PredictStrategy::Expanded => Some("expanded"),
        };
        if let Some(strategy) = predict {
            let _ = write!(command, " --predict {strategy}");
        }
        // C: the files' directory.
        let output = match self.lang {
            Lang::Rust => target,
            Lang::C => target.parent().unwrap_or(Path::new(".")),
        };
        let _ = write!(command, " -o {}", output.display());
        command
    }
}

/// `path` relative to the crate directory when it is relative and the directory is known.
fn resolve(crate_dir: Option<&Path>, path: &Path) -> PathBuf {
    match crate_dir {
        Some(dir) if path.is_relative() => dir.join(path),
        _ => path.to_owned(),
    }
}

fn rerun_if_changed(path: &Path) {
    println!("cargo:rerun-if-changed={}", path.display());
}

/// Writes `text` to `path` unless it already holds it (an unchanged file keeps its
/// modification time, so cargo recompiles nothing), creating its directory if missing.
fn write_if_changed(path: &Path, text: &str) -> Result<(), String> {
    if std::fs::read(path).is_ok_and(|old| old == text.as_bytes()) {
        return Ok(());
    }
    let written = match path.parent() {
        Some(dir) => std::fs::create_dir_all(dir).and_then(|()| std::fs::write(path, text)),
        None => std::fs::write(path, text),
    };
    written.map_err(|e| format!("cannot write `{}`: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_are_relative_to_the_crate() {
        let krate = Path::new("/home/user/crate");
        // (path, crate directory known, resolved)
        let cases = [
            ("filters/t.est", true, "/home/user/crate/filters/t.est"),
            ("/abs/t.est", true, "/abs/t.est"),
            ("filters/t.est", false, "filters/t.est"),
        ];
        for (path, known, want) in cases {
            let dir = known.then_some(krate);
            assert_eq!(resolve(dir, Path::new(path)), Path::new(want), "{path}");
        }
    }

    #[test]
    fn the_regenerate_command_has_the_options_of_the_config() {
        let out = Path::new("src/generated/t.rs");
        let spec = Path::new("t.est");
        // (configuration, the `estc gen` command line that writes its module)
        let cases = [
            (Config::new(), "estc gen t.est -o src/generated/t.rs"),
            (
                Config::new()
                    .precision(Precision::F64)
                    .fix(["a", "b"])
                    .size_first()
                    .predict(Predict::Expanded),
                "estc gen t.est --precision f64 --fix a,b --rank-one looped --predict expanded \
                 -o src/generated/t.rs",
            ),
            (
                Config::new()
                    .rank_one(RankOne::Unrolled)
                    .predict(Predict::Chained),
                "estc gen t.est --rank-one unrolled --predict chained -o src/generated/t.rs",
            ),
        ];
        for (config, want) in cases {
            assert_eq!(config.estc_gen_command(spec, out), want);
        }
        // C: the directory of the two files.
        let c = Config::new().lang(Lang::C).precision(Precision::F32);
        assert_eq!(
            c.estc_gen_command(spec, Path::new("src/generated/t.h")),
            "estc gen t.est --lang c --precision f32 -o src/generated"
        );
    }
}
