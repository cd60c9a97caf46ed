//! The C99 printer: a filter's IR as a header and a source file that need nothing but
//! `<stdint.h>`, `<stdbool.h>` and `<math.h>`, allocate nothing and keep no global mutable
//! state; every file-scope name starts with the prefix (the spec's name by default), so
//! several filters link into one program.
//!
//! The statements are the IR's, printed in its order with the Rust printer's expressions
//! (one operation per `Let`, or the same single-use operation written into the next
//! statement, parenthesised the same way), the masked correction and renormalisation are
//! the looped forms of `estimator_core::correct` with its operation order, and constants
//! print in the shortest form that reads back as the same value. Compiled with
//! `-ffp-contract=off` and without `-ffast-math`, the C filter computes the same bits as
//! the Rust module of the same spec (`tests/tests/c_backend.rs` holds it to that).
//!
//! - `api`, the header (types, constants, prototypes) and what both files share;
//! - `source`, the source around the bodies (tables, constructor, dispatchers, masks,
//!   schedules, parameters by name, the shared correction);
//! - `body`, the statements of each function;
//! - `names`, identifiers.

mod api;
mod body;
mod names;
mod source;

pub use estimator_spec::model::Precision;

use super::rust::{check_constants, EmitError};
use crate::ir::FilterIr;
use crate::lower::LoweredFilter;

/// Options of the C printer.
#[derive(Clone, Debug)]
pub struct COptions {
    /// Scalar type of the generated code (the spec's, unless overridden).
    pub precision: Precision,
    /// The spec file name written in the header comments.
    pub source_name: String,
    /// The prefix of every file-scope name (`tracking` → `tracking_filter`,
    /// `TRACKING_N_STATES`) and the files' base name; `None`: the spec's name.
    pub prefix: Option<String>,
}

/// A printed filter: `<prefix>.h` and `<prefix>.c`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CFiles {
    /// The base name of both files (the prefix).
    pub name: String,
    pub header: String,
    pub source: String,
}

impl CFiles {
    /// `tracking.h`.
    pub fn header_name(&self) -> String {
        format!("{}.h", self.name)
    }

    /// `tracking.c`.
    pub fn source_name(&self) -> String {
        format!("{}.c", self.name)
    }
}

/// The filter's header and source.
pub fn emit(lf: &LoweredFilter, ir: &FilterIr, opts: &COptions) -> Result<CFiles, EmitError> {
    check_constants(lf, ir, opts.precision)?;
    let prefix = opts.prefix.clone().unwrap_or_else(|| lf.spec.name.clone());
    let names = names::CNames::new(lf, &prefix);
    names::check(lf, ir, &names).map_err(EmitError)?;
    let printer = api::Api::new(lf, ir, &names, opts);
    Ok(CFiles {
        name: prefix,
        header: printer.header(),
        source: printer.source(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lower::program::RankOneStyle;

    fn files(spec: &str, prefix: Option<&str>) -> Result<CFiles, EmitError> {
        let spec = estimator_spec::parse_str("e.est", spec).expect("valid");
        let lf = LoweredFilter::new(&spec);
        let ir = crate::lower::program::build(&lf, RankOneStyle::DEFAULT);
        let opts = COptions {
            precision: Precision::F64,
            source_name: "e.est".into(),
            prefix: prefix.map(str::to_owned),
        };
        emit(&lf, &ir, &opts)
    }

    const SPEC: &str = "estimator e;\nprecision f64;\nperiod dt = 0.1;\n\
        state x: scalar { init_var = 1.0; }\nPARAM: scalar = 2;\n\
        process { x = x * k; }\nmeasurement m: scalar { model = x; variance = 1; }\n";

    /// A parameter named after a C keyword is an error naming it, not a broken file.
    #[test]
    fn a_c_keyword_as_a_field_is_refused() {
        let spec = SPEC
            .replace("PARAM", "param double")
            .replace("* k", "* double");
        let e = files(&spec, None).expect_err("`double` is a C keyword");
        assert!(e.to_string().contains("`double`"), "{e}");
        let ok = SPEC.replace("PARAM", "param k");
        let c = files(&ok, None).expect("valid C names");
        assert!(
            c.header.contains("typedef double e_scalar;"),
            "{}",
            c.header
        );
        assert!(c.source.contains("#include \"e.h\""));
    }

    /// Two rows whose C constants coincide (`ab`, `aB`: `E_ROW_AB` twice) are an error.
    #[test]
    fn rows_that_clash_in_upper_case_are_refused() {
        let spec = SPEC.replace("PARAM", "param k").replace(
            "measurement m:",
            "measurement ab: scalar { model = x; variance = 1; }\nmeasurement aB:",
        );
        match files(&spec, None) {
            Err(e) => assert!(e.to_string().contains("E_ROW_AB"), "{e}"),
            Ok(c) => panic!("clashing constants printed:\n{}", c.header),
        }
    }

    /// The body of function `name` in `source` (from its signature to the closing brace).
    fn body<'a>(source: &'a str, name: &str) -> &'a str {
        let start = source.find(&format!("void {name}(")).expect("defined");
        let len = source[start..].find("\n}\n").expect("closed");
        &source[start..start + len]
    }

    /// A fused vector update keeps its gains in `volatile` arrays and its single pass
    /// reads each `k` gain once (at the start of its tile) and each `u` gain once per tile,
    /// into `const` locals; the pass itself is the same 3 × 190 corrections.
    #[test]
    fn the_single_pass_reads_each_gain_once_per_tile() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../estimator-spec/specs/tracking.est"
        );
        let spec = estimator_spec::load_file(path.as_ref()).expect("valid");
        let lf = LoweredFilter::new(&spec);
        let ir = crate::lower::program::build(&lf, RankOneStyle::DEFAULT);
        let opts = COptions {
            precision: Precision::F32,
            source_name: "tracking.est".into(),
            prefix: None,
        };
        let c = emit(&lf, &ir, &opts).expect("emits");
        let gyro = body(&c.source, "tracking_update_gyro");
        assert!(gyro.contains("volatile tracking_scalar gain_u0[19], gain_k0[19];"));
        let pass_start = gyro.rfind("row2_end").expect("three row scopes");
        let pass = &gyro[pass_start..];
        let corrections = pass.lines().filter(|l| l.contains("f->p[")).count();
        assert_eq!(corrections, 3 * 190);
        let mut reads = std::collections::HashMap::<&str, usize>::new();
        for line in pass.lines().map(str::trim) {
            if let Some(read) = line.strip_prefix("const tracking_scalar ") {
                let (_, array) = read.split_once(" = ").expect("a read");
                *reads.entry(array).or_default() += 1;
            } else {
                assert!(
                    !line.contains("gain_k0[") && !line.contains("gain_u0["),
                    "{line}"
                );
            }
        }
        for (array, n) in &reads {
            let limit = if array.starts_with("gain_k") { 1 } else { 3 };
            assert!(*n <= limit, "{array} read {n} times");
        }
        // 3 rows × 19 k gains, once each; u gains once per tile that holds their row.
        let k_reads = reads
            .iter()
            .filter(|(a, _)| a.starts_with("gain_k"))
            .count();
        assert_eq!(k_reads, 3 * 19);
    }

    /// A prefix that is no identifier is refused; a valid one names every symbol.
    #[test]
    fn the_prefix_names_every_file_scope_symbol() {
        let ok = SPEC.replace("PARAM", "param k");
        assert!(files(&ok, Some("9e")).is_err());
        let c = files(&ok, Some("e_f64")).expect("valid prefix");
        assert_eq!(c.header_name(), "e_f64.h");
        assert!(c.header.contains("void e_f64_predict(e_f64_filter *f"));
        assert!(c.header.contains("E_F64_ROW_M = 0"));
    }
}
