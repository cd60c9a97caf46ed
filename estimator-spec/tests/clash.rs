//! Names that would collide in the generated Rust module, table-driven: each case is a
//! spec (one declaration per line, from line 3) that the checker must reject with one
//! diagnostic at the later declaration naming the earlier one, or accept because its
//! generated identifiers differ. The expected messages follow from the generated names
//! (`check/generated_names.rs`); every rejected case about Rust identifiers was also
//! checked to fail to compile when the check is off, and every accepted one to compile
//! (the `var_x` and `t` cases would write two estimate columns of one name instead).

use estimator_spec::model::Span;

const HEADER: &str = "estimator t;\nperiod Te = 0.1;\n";
const M: &str = "measurement m: scalar { model = x; variance = 1; }";

fn source(lines: &[&str]) -> String {
    format!("{HEADER}{}\n", lines.join("\n"))
}

fn line_of(source: &str, span: Span) -> usize {
    source[..span.start].matches('\n').count() + 1
}

struct Case {
    lines: &'static [&'static str],
    message: &'static str,
    /// Line of the later declaration (the primary span).
    at: usize,
    /// Line of the earlier one (a secondary span), `None` for the module's own names.
    first: Option<usize>,
}

const CASES: &[Case] = &[
    Case {
        lines: &["state x: scalar { floor = 1e-3; }", "param floor_x: scalar = 1;", M],
        message: "parameter `floor_x` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state x: scalar { ceiling = 1e3; }",
            "param ceiling_x: scalar = 1;",
            M,
        ],
        message: "parameter `ceiling_x` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state x: scalar;",
            "param prediction_limit: scalar = 1;",
            "process { prediction_limit = 10; }",
            M,
        ],
        message: "parameter `prediction_limit` clashes with a name of the generated module",
        at: 4,
        first: None,
    },
    Case {
        lines: &["state x: scalar;", "param r_m: scalar = 1;", M],
        message: "measurement `m` clashes with parameter `r_m` in the generated code",
        at: 5,
        first: Some(4),
    },
    Case {
        lines: &["state x: scalar;", M, "param gate_m: scalar = 1;"],
        message: "parameter `gate_m` clashes with measurement `m` in the generated code",
        at: 5,
        first: Some(4),
    },
    Case {
        lines: &[
            "state x: scalar { noise density = 1; }",
            "param q_x: vec1 = [1];",
            M,
        ],
        message: "parameter `q_x` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state x: vec3;",
            "measurement m: vec3 { model = x; variance = 1; }",
            "measurement m_x: scalar { model = x[0]; variance = 1; }",
        ],
        message: "measurement `m_x` clashes with row `x` of measurement `m` in the generated code",
        at: 5,
        first: Some(4),
    },
    Case {
        lines: &[
            "state x: vec2;",
            "measurement m: vec2 { model = x; variance = 1; }",
            "measurement m_0: scalar { model = x[0]; variance = 1; }",
        ],
        message: "measurement `m_0` clashes with row `0` of measurement `m` in the generated code",
        at: 5,
        first: Some(4),
    },
    Case {
        // `update_a_b` would be both the row function and the vector update.
        lines: &[
            "state x: vec2;",
            "measurement a: vec2 { model = x; variance = 1; rows = [b, c]; }",
            "measurement a_b: vec2 { model = x; variance = 1; }",
        ],
        message: "measurement `a_b` clashes with row `b` of measurement `a` in the generated code",
        at: 5,
        first: Some(4),
    },
    Case {
        lines: &[
            "state x: vec2;",
            "state x_0: scalar;",
            "measurement m: scalar { model = x_0; variance = 1; }",
        ],
        message: "state `x_0` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state x: scalar;",
            "state X: scalar;",
            "measurement m: scalar { model = x + X; variance = 1; }",
        ],
        message: "state `X` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state x: vec2;",
            "state x_len: scalar;",
            "measurement m: scalar { model = x_len; variance = 1; }",
        ],
        message: "state `x_len` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state x: vec2;",
            "measurement m: vec2 { model = x; variance = 1; rows = [a, A]; }",
        ],
        message: "row `A` of measurement `m` clashes with row `a` of measurement `m` in the generated code",
        at: 4,
        first: Some(4),
    },
    Case {
        lines: &[
            "state x: vec2;",
            "measurement m: vec2 { model = x; variance = 1; rows = [a_b, aB]; }",
        ],
        message: "row `aB` of measurement `m` clashes with row `a_b` of measurement `m` in the generated code",
        at: 4,
        first: Some(4),
    },
    Case {
        lines: &[
            "state x: scalar;",
            "measurement row: scalar { model = x; variance = 1; }",
        ],
        message: "measurement `row` clashes with a name of the generated module",
        at: 4,
        first: None,
    },
    Case {
        // `estc run` writes the columns `t`, `x`, `var_x`, `var_x`, `var_var_x`.
        lines: &[
            "state x: scalar;",
            "state var_x: scalar;",
            "measurement m: scalar { model = x + var_x; variance = 1; }",
        ],
        message: "state `var_x` clashes with state `x` in the generated code",
        at: 4,
        first: Some(3),
    },
    Case {
        lines: &[
            "state t: scalar;",
            "measurement m: scalar { model = t; variance = 1; }",
        ],
        message: "state `t` clashes with a name of the generated module",
        at: 3,
        first: None,
    },
    Case {
        lines: &[
            "state x: scalar;",
            "measurement a_l_l: scalar { model = x; variance = 1; }",
        ],
        message: "measurement `a_l_l` clashes with a name of the generated module",
        at: 4,
        first: None,
    },
];

#[test]
fn clashing_names_are_located_errors_naming_both() {
    for case in CASES {
        let src = source(case.lines);
        let diags = match estimator_spec::parse_str("clash.est", &src) {
            Ok(_) => panic!("accepted:\n{src}"),
            Err(d) => d,
        };
        let all: Vec<&str> = diags.iter().map(|(m, ..)| m).collect();
        assert_eq!(all, [case.message], "{src}");
        let d = &diags.diagnostics()[0];
        let span = d.span.expect("located");
        assert_eq!(line_of(&src, span), case.at, "{src}");
        let first: Vec<usize> = d.secondary.iter().map(|(s, _)| line_of(&src, *s)).collect();
        assert_eq!(first, case.first.into_iter().collect::<Vec<_>>(), "{src}");
        let rendered = diags.render(false);
        assert!(rendered.contains("generates the "), "{rendered}");
    }
}

/// Names the generated code cannot use at all, with the line of the name.
const UNUSABLE: &[(&[&str], &str, usize)] = &[
    (
        &[
            "state fn: scalar;",
            "measurement m: scalar { model = fn; variance = 1; }",
        ],
        "`fn` cannot be used as a name",
        3,
    ),
    (
        &["state x: scalar;", "param Self: scalar = 1;", M],
        "`Self` cannot be used as a name",
        4,
    ),
    (
        &["state x: scalar;", "param _: scalar = 1;", M],
        "`_` cannot be used as a name",
        4,
    ),
    (
        &["state x: scalar;", "input r#type: scalar;", M],
        "`type` cannot be used as a name",
        4,
    ),
    (
        &[
            "state é: scalar;",
            "measurement m: scalar { model = é; variance = 1; }",
        ],
        "`é` cannot be used as a name",
        3,
    ),
    (
        &[
            "state Filter: scalar;",
            "measurement m: scalar { model = Filter; variance = 1; }",
        ],
        "`Filter` cannot be used as a name",
        3,
    ),
    (
        &["state x: scalar;", "param N_STATES: scalar = 1;", M],
        "`N_STATES` cannot be used as a name",
        4,
    ),
    (
        &[
            "state gain_u0: scalar;",
            "measurement m: scalar { model = gain_u0; variance = 1; }",
        ],
        "`gain_u0` cannot be used as a name",
        3,
    ),
    (
        &[
            "state x: vec2;",
            "measurement m: vec2 { model = x; variance = 1; rows = [fn, b]; }",
        ],
        "`fn` cannot be used as a name",
        4,
    ),
];

#[test]
fn estimator_names_are_module_names() {
    for (name, label) in [
        ("fn", "`fn` is a Rust keyword"),
        (
            "f64",
            "the generated crate has modules `f32` and `f64` for the precisions",
        ),
    ] {
        let src = format!("estimator {name};\nperiod Te = 0.1;\nstate x: scalar;\n{M}\n");
        let d = estimator_spec::parse_str("name.est", &src).unwrap_err();
        let all: Vec<(&str, usize, usize)> = d.iter().collect();
        let message = format!("`{name}` cannot be used as a name");
        assert_eq!(all, [(message.as_str(), 1, 11)]);
        assert_eq!(d.diagnostics()[0].label, label);
    }
}

#[test]
fn names_the_generated_code_cannot_use_are_errors() {
    for (lines, message, line) in UNUSABLE {
        let src = source(lines);
        let diags = estimator_spec::parse_str("names.est", &src).unwrap_err();
        let all: Vec<(&str, usize)> = diags.iter().map(|(m, l, _)| (m, l)).collect();
        assert_eq!(all, [(*message, *line)], "{src}");
    }
}

/// Specs whose generated identifiers all differ (they compile).
const DISTINCT: &[&[&str]] = &[
    // `q_x` is only generated for a block with process noise.
    &["state x: scalar;", "param q_x: vec1 = [1];", M],
    // `Row::Ab` and `Row::AB`, `update_ab` and `update_a_b`.
    &[
        "state x: scalar;",
        "measurement ab: scalar { model = x; variance = 1; }",
        "measurement a_b: scalar { model = x; variance = 1; }",
    ],
    // Names that look generated but are not: `x_new`, `h`, `s`, `t0` are renamed apart.
    &[
        "state x_new: scalar;",
        "state h: scalar;",
        "param s: scalar = 1;",
        "input t0: scalar;",
        "measurement m: scalar { model = x_new + h * s * t0; variance = 1; }",
    ],
    // Without a floor or a prediction limit, `floor_x` and `prediction_limit` are free.
    &[
        "state x: scalar;",
        "param floor_x: scalar = 1;",
        "param prediction_limit: scalar = 1;",
        "measurement m: scalar { model = x * floor_x * prediction_limit; variance = 1; }",
    ],
];

#[test]
fn distinct_generated_names_are_accepted() {
    for lines in DISTINCT {
        let src = source(lines);
        if let Err(d) = estimator_spec::parse_str("ok.est", &src) {
            panic!("{src}\n{d}");
        }
    }
}
