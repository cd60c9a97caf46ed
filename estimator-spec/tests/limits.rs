//! Non-finite constants, powers and the resource limits of `estimator_spec::limits`,
//! table-driven: each spec is rejected with the expected message at the expected line,
//! and the specs just inside a limit are accepted.

use estimator_spec::limits::{MAX_DIAGNOSTICS, MAX_LETS, MAX_LITERAL_LEN, MAX_SOURCE_LEN};
use estimator_spec::model::ExprKind;

/// A spec with a scalar state `x`; `body` starts at line 4.
fn spec(body: &str) -> String {
    format!("estimator t;\nperiod Te = 0.1;\nstate x: scalar;\n{body}\n")
}

fn model(expr: &str) -> String {
    spec(&format!(
        "measurement m: scalar {{ model = {expr}; variance = 1; }}"
    ))
}

/// `(message, line)` of every diagnostic.
fn errors(source: &str) -> Vec<(String, usize)> {
    match estimator_spec::parse_str("limits.est", source) {
        Ok(_) => panic!("accepted:\n{}", &source[..source.len().min(400)]),
        Err(d) => d.iter().map(|(m, l, _)| (m.to_string(), l)).collect(),
    }
}

fn accepted(source: &str) -> estimator_spec::model::Estimator {
    estimator_spec::parse_str("ok.est", source).unwrap_or_else(|d| panic!("{d}"))
}

#[test]
fn constants_folded_into_expressions_are_finite() {
    let overflow = "constants may overflow once folded together";
    let not_finite = "constant sub-expression is not finite";
    let table: &[(String, &str)] = &[
        (model("x / 0"), "division by zero"),
        (model("x / (1 - 1)"), "division by zero"),
        (model("x + ln(0)"), not_finite),
        (model("x * sqrt(-1)"), not_finite),
        (model("x * 1e200 * 1e200"), overflow),
        (model("(1e100 * x)^4"), overflow),
        (model("x / 1e-200 / 1e-200"), overflow),
        (model("(1e-100 * x)^-4"), overflow),
        (
            spec("process { x = x + Te / 0; }\nmeasurement m: scalar { model = x; variance = 1; }"),
            "division by zero",
        ),
        (
            spec("measurement m: scalar { let c = 1 / 0; model = x; variance = 1; }"),
            not_finite,
        ),
        // Constant `let`s are substituted and folded like the constants they are.
        (
            spec("measurement m: scalar { let c = 1 - 1; model = x / c; variance = 1; }"),
            "division by zero",
        ),
        (
            spec("measurement m: scalar { let c = 1e200; model = x * c * c; variance = 1; }"),
            overflow,
        ),
        (
            spec("measurement m: scalar { model = x; variance = 1e308 * 10; }"),
            "constant is not finite",
        ),
        (
            spec("measurement m: scalar { model = x; variance = 1; gate = ln(0); }"),
            "constant is not finite",
        ),
        (
            spec("precision f32;\nmeasurement m: scalar { model = x * 1e39; variance = 1; }"),
            overflow,
        ),
    ];
    for (source, message) in table {
        let errs = errors(source);
        assert!(
            errs.iter().any(|(m, l)| m == message && *l >= 4),
            "{source}: {errs:?}"
        );
    }
    // Large but representable constants are fine, and tiny ones too.
    accepted(&model("x * 1e200 + 1e-200"));
    accepted(&model("x * 1e-200 * 1e-200"));
    // A non-finite constant `let` is reported where it is defined, not again where used.
    let once = spec("measurement m: scalar {\n let c = ln(0);\n model = x * c; variance = 1; }");
    assert_eq!(errors(&once), [(not_finite.to_string(), 5)]);
}

#[test]
fn powers_are_bounded_never_saturated() {
    let high = "power too high once powers of powers are multiplied out";
    let table: &[(String, &str)] = &[
        (model("x^99999999999"), "exponent too large"),
        (model("x^-1025"), "exponent too large"),
        (model("(x^3)^1000"), high),
        (
            spec("measurement m: scalar { let a = x^3; let b = a^1000; model = b; variance = 1; }"),
            high,
        ),
    ];
    for (source, message) in table {
        let errs = errors(source);
        assert_eq!(errs, [(message.to_string(), 4)], "{source}");
    }
    // An odd power stays the power written.
    let e = accepted(&model("(x^3)^341"));
    let ExprKind::Pow(inner, 341) = &e.measurements[0].model.kind else {
        panic!("{:?}", e.measurements[0].model);
    };
    assert!(matches!(inner.kind, ExprKind::Pow(_, 3)));
    accepted(&model("x^1023"));
}

/// `let a0 = x; let a1 = a0 * a0; ...`: `a_k` is `x^(2^k)`.
fn doubling(links: usize) -> String {
    let lets: String = (1..=links)
        .map(|i| format!("  let a{i} = a{} * a{};\n", i - 1, i - 1))
        .collect();
    spec(&format!(
        "measurement m: scalar {{\n  let a0 = x;\n{lets}  model = a{links}; variance = 1; }}"
    ))
}

#[test]
fn let_chains_are_bounded() {
    // 2^10 = 1024 is the largest power.
    accepted(&doubling(10));
    let errs = errors(&doubling(11));
    assert_eq!(
        errs[0],
        (
            "power too high once powers of powers are multiplied out".to_string(),
            // `let a11` is on line 4 + 1 + 11.
            16
        )
    );
    // 20,000 links: one error at the first `let` past the limit, the rest unchecked.
    let lets: String = (1..20_000)
        .map(|i| format!("  let a{i} = a{} + x;\n", i - 1))
        .collect();
    let chain = spec(&format!(
        "measurement m: scalar {{\n  let a0 = x;\n{lets}  model = a19999; variance = 1; }}"
    ));
    let errs = errors(&chain);
    // `let a0` is on line 5, so `let a{MAX_LETS}` on line 5 + MAX_LETS.
    assert_eq!(
        errs,
        [("too many `let`s in this block".to_string(), 5 + MAX_LETS)]
    );
    // Within the let limit, a chain 5 levels deeper per `let` is too deep (1276 > 1024).
    let lets: String = (1..MAX_LETS)
        .map(|i| format!("  let a{i} = a{} + x + x + x + x + x;\n", i - 1))
        .collect();
    let deep = spec(&format!(
        "measurement m: scalar {{\n  let a0 = x;\n{lets}  model = a{}; variance = 1; }}",
        MAX_LETS - 1
    ));
    let errs = errors(&deep);
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(
        errs[0].0,
        "expression too deep once its `let`s are substituted"
    );
}

#[test]
fn sizes_are_bounded() {
    // Two products of 32x32 matrices are 2 · 2 · 32³ = 131,072 operations.
    let big = spec(
        "input A: mat32;\nmeasurement m: scalar { model = (A * A * A)[0, 0] * x; variance = 1; }",
    );
    assert_eq!(
        errors(&big),
        [(
            "expression too large once its `let`s are substituted".to_string(),
            5
        )]
    );
    let states = "estimator t;\nperiod Te = 0.1;\nstate x: vec65;\nmeasurement m: scalar { model = x[0]; variance = 1; }\n";
    assert_eq!(
        errors(states),
        [("too many states for the code generator".to_string(), 3)]
    );
    // A dense filter: every state driven by every other through a runtime matrix.
    let dense = |n: usize| {
        format!(
            "estimator d;\nperiod Te = 0.1;\nstate x: vec{n} {{ noise density = 1; }}\ninput A: mat{n};\n\
             process {{ x = A * x; }}\nmeasurement m: vec{n} {{ model = A * x; variance = 1; }}\n"
        )
    };
    accepted(&dense(16));
    assert_eq!(
        errors(&dense(32)),
        [("estimator too large for the code generator".to_string(), 3)]
    );
}

#[test]
fn long_literals_and_files_are_refused_unread() {
    for literal in ["9".repeat(100_000), format!("0.{}e5", "9".repeat(100_000))] {
        let errs = errors(&spec(&format!(
            "param p: scalar = {literal};\n{}",
            "measurement m: scalar { model = x; variance = 1; }"
        )));
        assert_eq!(errs, [("literal too long".to_string(), 4)]);
    }
    accepted(&model(&format!("x * {}", "1".repeat(MAX_LITERAL_LEN))));
    let huge = format!("{}{}", spec(""), " ".repeat(MAX_SOURCE_LEN));
    assert_eq!(errors(&huge), [("spec file too large".to_string(), 1)]);
}

#[test]
fn printed_diagnostics_are_capped() {
    let unknown: String = (0..150).map(|i| format!(" + u{i}")).collect();
    let d = estimator_spec::parse_str("many.est", &model(&format!("x{unknown}"))).unwrap_err();
    assert_eq!(d.len(), MAX_DIAGNOSTICS + 1);
    let last = d.iter().last().unwrap();
    assert_eq!(last, ("… and 50 more errors not shown", 0, 0));
}

#[test]
fn byte_order_marks_and_cr_only_lines() {
    let source = "estimator t; period Te = 0.1; state x: scalar;\nmeasurement m: scalar { model = y; variance = 1; }\n";
    for (text, line) in [
        (format!("\u{feff}{source}"), 2),
        (source.replace('\n', "\r"), 2),
        (source.replace('\n', "\r\n"), 2),
        (format!("//! doc\r{}", source.replace('\n', "\r")), 3),
    ] {
        let d = estimator_spec::parse_str("lines.est", &text).unwrap_err();
        let all: Vec<(&str, usize, usize)> = d.iter().collect();
        // `y` follows the 32 characters of `measurement m: scalar { model = `.
        assert_eq!(all, [("unknown name `y`", line, 33)], "{text:?}");
        assert!(!d.render(false).contains('\r'), "{text:?}");
    }
    accepted(&format!("\u{feff}{}", model("x")).replace('\n', "\r"));
}

#[test]
fn a_file_that_is_not_utf8_is_located() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("not_utf8.est");
    std::fs::write(&path, b"estimator t;\nperiod \xff = 0.1;\n").unwrap();
    let d = estimator_spec::load_file(&path).unwrap_err();
    let all: Vec<(&str, usize, usize)> = d.iter().collect();
    assert_eq!(all, [("the file is not valid UTF-8", 2, 8)]);
}

#[test]
fn values_are_as_small_as_declared_types() {
    // A 2000-element literal, and a product whose value has 64² elements.
    let wide = format!("x * [{}][0]", vec!["1"; 2000].join(", "));
    assert_eq!(errors(&model(&wide)), [("value too large".to_string(), 4)]);
    let outer = spec("input a: mat64x1;\nmeasurement m: scalar { model = (a * transpose(a))[0, 0] * x; variance = 1; }");
    assert_eq!(errors(&outer), [("value too large".to_string(), 5)]);
}

#[test]
fn constants_of_an_f32_spec_fit_in_f32() {
    let f32_spec = |key: &str| {
        format!(
            "estimator t;\nprecision f32;\nperiod Te = 0.1;\nstate x: scalar {{ {key} }}\n\
             measurement m: scalar {{ model = x; variance = 1; }}\n"
        )
    };
    for (key, message) in [
        ("init = 1e39;", "`init` of `x` does not fit in f32"),
        ("init_var = 1e-50;", "`init_var` of `x` does not fit in f32"),
        (
            "noise density = 1e300;",
            "the noise of `x` does not fit in f32",
        ),
    ] {
        assert_eq!(errors(&f32_spec(key)), [(message.to_string(), 4)]);
    }
    accepted(&f32_spec("init = 3e38; init_var = 1e-44;"));
    // The same values are fine in f64.
    accepted(&spec(
        "param p: scalar = 1e39;\nmeasurement m: scalar { model = x; variance = 1e-50; }",
    ));
}

#[test]
fn line_endings_and_bom_do_not_change_the_model() {
    let tracking = include_str!("../specs/tracking.est");
    let reference = accepted(tracking);
    for text in [
        tracking.replace('\n', "\r\n"),
        tracking.replace('\n', "\r"),
        format!("\u{feff}{tracking}"),
    ] {
        let e = accepted(&text);
        // Spans differ by the BOM only; the model is the same.
        assert_eq!(e.states.len(), reference.states.len());
        assert_eq!(e.doc, reference.doc);
        assert_eq!(e.state_element_names(), reference.state_element_names());
        assert_eq!(e.measurements.len(), reference.measurements.len());
        assert_eq!(e.states[3].doc, reference.states[3].doc);
    }
}
