//! The C99 backend (`codegen::emit::c`) on every shipped spec, f64 and f32:
//!
//! - **bit identity**: the C filter (built by the `generated-c` crate with `cc`, called
//!   through FFI) against the Rust module of the same spec and precision, 0 ULP — the
//!   lockstep sequence of 1,000 calls and the equivalence configurations of
//!   `estimator_tests::harness::lockstep` (every function: predict, every row, every
//!   vector update, with rows switched off and states inhibited), the same reject codes;
//! - **warning-free C99**: every header and source compiled with
//!   `gcc -std=c99 -Wall -Wextra -Wpedantic -Werror -c` (and clang when installed);
//! - **the spec's hash** in every generated file's header (C and Rust): the first 16 hex
//!   digits of the sha256 of the spec file, as `sha2` computes it here;
//! - **snapshots** of the printed files (insta, as `generated_snapshots.rs` does for the
//!   Rust modules), generated deterministically, and what the files may use: only
//!   `<stdint.h>`, `<stdbool.h>`, `<math.h>`, no allocation, no mutable file-scope state.
//!
//! gcc is required in CI (`CI` set: a missing compiler fails); on a developer machine
//! without it the compile test is skipped with a message. clang is optional.

use std::path::{Path, PathBuf};
use std::process::Command;

use codegen::emit::{emit_c, CFiles, COptions};
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_spec::model::{Estimator, Precision};
use estimator_tests::harness::cases::spec_files;
use estimator_tests::harness::lockstep::{equivalence_cases, lockstep};

macro_rules! bit_identity_test {
    ($name:ident) => {
        #[test]
        fn $name() {
            let name = stringify!($name);
            let (r64, r32) = (
                generated::f64::$name::Filter::new(),
                generated::f32::$name::Filter::new(),
            );
            let (c64, c32) = (
                generated_c::f64::$name::filter(),
                generated_c::f32::$name::filter(),
            );
            lockstep(r64, c64.clone(), name, 1);
            lockstep(r32, c32.clone(), name, 2);
            equivalence_cases(&r64, &c64, name);
            equivalence_cases(&r32, &c32, name);
        }
    };
}

/// Bit identity with the Rust modules, one test per spec.
mod bit_identity {
    use super::*;
    generated_c::for_each_filter!(bit_identity_test);
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

fn load(path: &Path) -> Estimator {
    estimator_spec::load_file(path)
        .unwrap_or_else(|d| panic!("{} does not check:\n{}", path.display(), d.render(false)))
}

fn specs() -> Vec<(PathBuf, Estimator)> {
    let files = spec_files().unwrap_or_else(|e| panic!("{e}"));
    assert!(!files.is_empty(), "no spec in estimator-spec/specs");
    files
        .into_iter()
        .map(|p| {
            let spec = load(&p);
            (p, spec)
        })
        .collect()
}

/// The C files of `spec` as `estc gen --lang c` writes them (prefix: the spec's name).
fn generate(spec: &Estimator, path: &Path, precision: Precision) -> CFiles {
    let lf = LoweredFilter::new(spec);
    let ir = program::build(&lf, RankOneStyle::DEFAULT);
    let options = COptions {
        precision,
        source_name: format!("estimator-spec/specs/{}", file_name(path)),
        prefix: None,
    };
    emit_c(&lf, &ir, &options).expect("emits")
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// Whether `tool` runs (`tool --version`).
fn runs(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Compiles `source` (its header beside it) with `compiler` and the strict flags;
/// returns the compiler's complaint, if any.
fn compile(compiler: &str, source: &Path) -> Result<(), String> {
    let object = source.with_extension(format!("{compiler}.o"));
    let out = Command::new(compiler)
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
            "-c",
        ])
        .arg(source)
        .arg("-o")
        .arg(&object)
        .output()
        .map_err(|e| format!("{compiler}: {e}"))?;
    let _ = std::fs::remove_file(&object);
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{compiler} {}:\n{}",
            source.display(),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

/// Every spec's C, both precisions, compiles with gcc (and clang) at
/// `-std=c99 -Wall -Wextra -Wpedantic -Werror` without a diagnostic.
#[test]
fn every_c_output_compiles_warning_free_as_c99() {
    let mut compilers = Vec::new();
    for tool in ["gcc", "clang"] {
        if runs(tool) {
            compilers.push(tool);
        } else if tool == "gcc" {
            let msg = "gcc not found (Debian: gcc; `bash scripts/test.sh` installs it)";
            assert!(!in_ci(), "{msg}: CI must not skip the C compile test");
            eprintln!("SKIPPED: {msg}");
            return;
        } else {
            eprintln!("clang not found: the C output is compiled with gcc only");
        }
    }
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_backend");
    let mut sources = Vec::new();
    for (path, spec) in specs() {
        for precision in [Precision::F64, Precision::F32] {
            let files = generate(&spec, &path, precision);
            let d = dir.join(precision.as_str());
            std::fs::create_dir_all(&d).expect("test directory");
            std::fs::write(d.join(files.header_name()), &files.header).expect("writes");
            std::fs::write(d.join(files.source_name()), &files.source).expect("writes");
            sources.push(d.join(files.source_name()));
        }
    }
    // Two threads (two cores): every compiler on half of the files each.
    let jobs: Vec<(&str, &PathBuf)> = compilers
        .iter()
        .flat_map(|&c| sources.iter().map(move |s| (c, s)))
        .collect();
    let failures: Vec<String> = std::thread::scope(|s| {
        let half = jobs.len().div_ceil(2);
        let handles: Vec<_> = jobs
            .chunks(half.max(1))
            .map(|part| {
                s.spawn(move || {
                    part.iter()
                        .filter_map(|(c, src)| compile(c, src).err())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("compile thread"))
            .collect()
    });
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    eprintln!(
        "{} files compiled warning-free with {}",
        sources.len(),
        compilers.join(" and ")
    );
}

#[test]
fn every_c_output_matches_its_snapshot() {
    for (path, spec) in specs() {
        for precision in [Precision::F64, Precision::F32] {
            let files = generate(&spec, &path, precision);
            let base = format!("{}_{}", spec.name, precision.as_str());
            insta::assert_snapshot!(format!("{base}_h"), files.header);
            insta::assert_snapshot!(format!("{base}_c"), files.source);
        }
    }
}

#[test]
fn c_generation_is_deterministic() {
    for (path, spec) in specs() {
        for precision in [Precision::F64, Precision::F32] {
            let first = generate(&spec, &path, precision);
            let again = generate(&load(&path), &path, precision);
            assert!(
                first == again,
                "{} {}: two generations differ",
                path.display(),
                precision.as_str()
            );
        }
    }
}

/// The files include only the three allowed headers (and the source its own header),
/// allocate nothing, and keep no mutable state at file scope: every file-scope `static`
/// is a `const` table or a function, and nothing else is defined there but functions.
#[test]
fn c_output_needs_three_headers_and_keeps_no_global_state() {
    for (path, spec) in specs() {
        for precision in [Precision::F64, Precision::F32] {
            let files = generate(&spec, &path, precision);
            let what = format!("{} {}", path.display(), precision.as_str());
            let own = format!("#include \"{}\"", files.header_name());
            for (text, allowed) in [
                (
                    &files.header,
                    vec!["#include <stdbool.h>", "#include <stdint.h>"],
                ),
                (&files.source, vec![own.as_str(), "#include <math.h>"]),
            ] {
                for line in text.lines().filter(|l| l.starts_with("#include")) {
                    assert!(allowed.contains(&line), "{what}: {line}");
                }
                for word in ["malloc", "calloc", "realloc", "free("] {
                    assert!(!text.contains(word), "{what}: {word}");
                }
            }
            let lines: Vec<&str> = files.source.lines().collect();
            for (k, line) in lines.iter().enumerate() {
                let top_level = line.starts_with(|c: char| c.is_ascii_alphabetic());
                if !top_level {
                    continue;
                }
                let function = lines.get(k + 1) == Some(&"{");
                let table = line.starts_with("static const ") && line.ends_with("= {");
                assert!(function || table, "{what}: line {}: `{line}`", k + 1);
            }
        }
    }
}

/// The first 16 hex digits of the sha256 of `bytes`, computed here independently of the
/// compiler.
fn short_sha256(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    let digest = sha2::Sha256::digest(bytes);
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// The hash named in the first lines of a generated file.
fn printed_hash(text: &str) -> Option<&str> {
    let marker = "sha256 of the spec source: ";
    let line = text.lines().take(6).find(|l| l.contains(marker))?;
    let at = line.find(marker)? + marker.len();
    line.get(at..at + 16)
}

/// Every header (the C header and source, the Rust module) names the sha256 of the spec
/// file it was generated from.
#[test]
fn every_generated_file_names_the_sha256_of_its_spec_source() {
    for (path, spec) in specs() {
        let bytes = std::fs::read(&path).expect("the spec reads");
        let want = short_sha256(&bytes);
        let files = generate(&spec, &path, Precision::F32);
        let rust = codegen::emit::rust_module(
            &spec,
            Precision::F32,
            &file_name(&path),
            RankOneStyle::DEFAULT,
        )
        .expect("emits");
        for (what, text) in [
            ("header", &files.header),
            ("source", &files.source),
            ("Rust module", &rust),
        ] {
            assert_eq!(
                printed_hash(text),
                Some(want.as_str()),
                "{} {what}:\n{}",
                path.display(),
                text.lines().take(6).collect::<Vec<_>>().join("\n")
            );
        }
    }
}

/// Editing the spec's text — a comment only, which changes nothing else of the output —
/// changes the printed hash to the sha256 of the new text.
#[test]
fn the_printed_hash_follows_the_spec_source() {
    let (path, _) = specs()
        .into_iter()
        .find(|(p, _)| file_name(p) == "tracking.est")
        .expect("the tracking spec ships");
    let source = std::fs::read_to_string(&path).expect("the spec reads");
    let edited = format!("{source}\n// one more comment\n");
    let parse = |text: &str| {
        estimator_spec::parse_str("tracking.est", text)
            .unwrap_or_else(|d| panic!("{}", d.render(false)))
    };
    let (before, after) = (
        generate(&parse(&source), &path, Precision::F32),
        generate(&parse(&edited), &path, Precision::F32),
    );
    let (old, new) = (printed_hash(&before.header), printed_hash(&after.header));
    assert_eq!(old, Some(short_sha256(source.as_bytes()).as_str()));
    assert_eq!(new, Some(short_sha256(edited.as_bytes()).as_str()));
    let (old, new) = (old.expect("printed"), new.expect("printed"));
    assert_ne!(old, new);
    for (a, b) in [
        (&before.header, &after.header),
        (&before.source, &after.source),
    ] {
        assert_eq!(&a.replace(old, new), b, "only the hash differs");
    }
}

/// Both sides of the comparison print one rank-one style: feature `size-first` of
/// `estimator-tests` turns on the looped correction in `generated` and in `generated-c`.
#[test]
fn the_c_and_the_rust_modules_share_the_rank_one_style() {
    assert_eq!(
        generated_c::RANK_ONE_LOOPED,
        generated::RANK_ONE_LOOPED,
        "turn on size-first in both crates (`--features size-first` of estimator-tests)"
    );
}
