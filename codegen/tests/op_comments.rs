//! The op-count comment of every generated function (`/// Ops: …`) against the arithmetic
//! the function's body actually contains: products, additions and subtractions, divisions
//! and negations, counted in the emitted text, must equal the comment's core,
//! renormalisation and check counts added up. The 28-, 34- and 40-state specs, whose rows
//! use the looped correction by default (its ops live in a shared helper, not in the
//! row's body), are emitted with the correction unrolled: the comment counts the same
//! arithmetic either way. The comment counts the nominal path, no state inhibited: a
//! vector update's inhibited-state branch (each row's gain, then the shared correction)
//! is left out of the count. The C printer's functions (`codegen::emit::c`, the same IR)
//! are held to their comments the same way.

use std::collections::BTreeMap;
use std::path::PathBuf;

use codegen::emit::{emit_c, rust_module, COptions};
use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;
use estimator_spec::model::Precision;

const SPECS: [(&str, RankOneStyle); 8] = [
    ("tracking", RankOneStyle::DEFAULT),
    ("ahrs", RankOneStyle::DEFAULT),
    ("orientation", RankOneStyle::DEFAULT),
    ("localisation", RankOneStyle::DEFAULT),
    ("tracking_split", RankOneStyle::DEFAULT),
    ("gyro_calibration", RankOneStyle::Unrolled),
    ("calibration", RankOneStyle::Unrolled),
    ("full", RankOneStyle::Unrolled),
];

/// Operator counts of one piece of Rust text (one statement per line, as prettyplease
/// writes it; binary operators are surrounded by spaces, unary minus is not).
fn count(body: &str) -> BTreeMap<&'static str, usize> {
    let mut c = BTreeMap::new();
    for line in body.lines() {
        let code = line.split("//").next().unwrap_or("");
        *c.entry("mul").or_default() += code.matches(" * ").count();
        // `p -= u * k`: the rank-one correction's subtraction.
        *c.entry("add").or_default() += code.matches(" + ").count()
            + code.matches(" - ").count()
            + code.matches(" -= ").count();
        *c.entry("div").or_default() += code.matches(" / ").count();
        let unary = ["= -", "(-", ", -", "[-"];
        let negs = unary
            .iter()
            .map(|u| {
                code.match_indices(u)
                    .filter(|(i, _)| {
                        // `-x` of a name or `-(…)` of an expression (the AHRS's
                        // accelerometer), not a negative literal such as `(-0.5)`.
                        code[i + u.len()..]
                            .chars()
                            .next()
                            .is_some_and(|ch| ch.is_ascii_alphabetic() || "_(".contains(ch))
                    })
                    .count()
            })
            .sum::<usize>();
        *c.entry("neg").or_default() += negs;
    }
    c
}

/// `body` without the branch taken while states are inhibited (`if !self.inhibit.is_empty()
/// { … } else {`, up to its matching brace); the rows' own branch holds no arithmetic.
fn nominal_path(body: &str) -> String {
    nominal_path_after(body, "if !self.inhibit.is_empty() {")
}

/// `body` without the branch that opens with `head`, up to its matching brace.
fn nominal_path_after(body: &str, head: &str) -> String {
    let Some(start) = body.find(head) else {
        return body.to_owned();
    };
    let mut depth = 0usize;
    for (i, ch) in body[start..].char_indices() {
        match ch {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    let end = start + i + 1;
                    let rest = nominal_path_after(&body[end..], head);
                    return format!("{}{rest}", &body[..start]);
                }
            }
            _ => {}
        }
    }
    body.to_owned()
}

/// The sum of every `N kind` of an `Ops:` comment (core, renormalisation, checks).
fn claimed(doc: &str) -> BTreeMap<&'static str, usize> {
    let mut c: BTreeMap<&'static str, usize> = ["mul", "add", "div", "neg"]
        .into_iter()
        .map(|k| (k, 0))
        .collect();
    let words: Vec<&str> = doc
        .split(|ch: char| ch.is_whitespace() || ",;.()".contains(ch))
        .filter(|w| !w.is_empty())
        .collect();
    for pair in words.windows(2) {
        if let (Ok(n), Some(slot)) = (pair[0].parse::<usize>(), c.get_mut(pair[1])) {
            *slot += n;
        }
    }
    c
}

#[test]
fn every_op_comment_counts_the_emitted_arithmetic() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs");
    let mut checked = 0;
    for (name, rank_one) in SPECS {
        let spec = estimator_spec::load_file(&root.join(format!("{name}.est")))
            .unwrap_or_else(|d| panic!("{name}: {d:?}"));
        let text =
            rust_module(&spec, Precision::F64, &format!("{name}.est"), rank_one).expect("emits");
        let mut rest = text.as_str();
        while let Some(at) = rest.find("/// Ops: ") {
            let doc_line = rest[at..].lines().next().unwrap_or("");
            let fn_at = rest[at..]
                .find("pub fn ")
                .expect("a function after its comment")
                + at;
            let fn_name: String = rest[fn_at + 7..]
                .chars()
                .take_while(|ch| ch.is_alphanumeric() || *ch == '_')
                .collect();
            let end = rest[fn_at..].find("\n    }\n").expect("the function's end") + fn_at;
            let body = &rest[fn_at..end];
            let got = count(&nominal_path(body));
            let want = claimed(&doc_line["/// Ops: ".len()..]);
            assert_eq!(
                got, want,
                "{name}::{fn_name}: emitted arithmetic vs its comment"
            );
            checked += 1;
            rest = &rest[end..];
        }
    }
    // predict and every row and fused vector update of the eight specs.
    assert!(checked >= 100, "only {checked} functions checked");
}

#[test]
fn every_c_op_comment_counts_the_emitted_arithmetic() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../estimator-spec/specs");
    let mut checked = 0;
    for (name, rank_one) in SPECS {
        let spec = estimator_spec::load_file(&root.join(format!("{name}.est")))
            .unwrap_or_else(|d| panic!("{name}: {d:?}"));
        let lf = LoweredFilter::new(&spec);
        let ir = program::build(&lf, rank_one);
        let options = COptions {
            precision: Precision::F64,
            source_name: format!("{name}.est"),
            prefix: None,
        };
        let source = emit_c(&lf, &ir, &options).expect("emits").source;
        let inhibiting = format!("if ({name}_inhibiting(f)) {{");
        let mut rest = source.as_str();
        while let Some(at) = rest.find(" * Ops: ") {
            let doc_line = rest[at..].lines().next().unwrap_or("");
            let open = rest[at..]
                .find("\n{\n")
                .expect("a function after its comment")
                + at;
            let signature = rest[..open].lines().last().unwrap_or("");
            let end = rest[open..].find("\n}\n").expect("the function's end") + open;
            let got = count(&nominal_path_after(&rest[open..end], &inhibiting));
            let want = claimed(&doc_line[" * Ops: ".len()..]);
            assert_eq!(
                got, want,
                "{name}: `{signature}`: emitted arithmetic vs its comment"
            );
            checked += 1;
            rest = &rest[end..];
        }
    }
    assert!(checked >= 100, "only {checked} functions checked");
}
