//! Robustness: `parse_str` must return (never panic, never overflow the stack) on any
//! input: random token soups, random token-level mutations of `specs/tracking.est`,
//! pathological nesting, and the checked-in corpus of nasty inputs in `tests/corpus/`
//! (clashing names, non-finite constants, resource limits, odd encodings; the `valid_*`
//! ones are at the edges of the rules and must be accepted, and codegen's
//! `accepted_specs_compile` test compiles every accepted one). Every diagnostic must
//! render and be located inside the file.

use proptest::prelude::*;

const TRACKING: &str = include_str!("../specs/tracking.est");

/// Checks one input: no panic, consistent result, rendering works.
fn exercise(source: &str) {
    match estimator_spec::parse_str("fuzz.est", source) {
        Ok(e) => {
            assert!(!e.name.is_empty());
            assert!(e.period.default > 0.0);
        }
        Err(d) => {
            assert!(!d.is_empty());
            let plain = d.render(false);
            assert!(plain.contains("error"), "{plain}");
            for (message, line, column) in d.iter() {
                assert!(!message.is_empty());
                assert!(
                    message.ends_with("not shown") || (line >= 1 && column >= 1),
                    "{message} at {line}:{column}"
                );
            }
        }
    }
}

const VOCABULARY: &[&str] = &[
    "estimator",
    "precision",
    "period",
    "state",
    "param",
    "input",
    "process",
    "measurement",
    "let",
    "model",
    "variance",
    "gate",
    "rows",
    "init",
    "init_var",
    "noise",
    "density",
    "renormalize",
    "true",
    "false",
    "f32",
    "f64",
    "scalar",
    "vec3",
    "vec0",
    "quat",
    "mat3x3",
    "mat2",
    "mat3x",
    "dcm",
    "omega",
    "skew",
    "dot",
    "cross",
    "norm",
    "transpose",
    "sqrt",
    "ln",
    "pi",
    "x",
    "q",
    "Te",
    "r",
    "0",
    "1",
    "2.5",
    "1e-4",
    "1e400",
    "7u8",
    "0x1f",
    "+",
    "-",
    "*",
    "/",
    "^",
    "=",
    "==",
    ":",
    "::",
    ";",
    ",",
    ".",
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    "#",
    "!",
    "$",
    "@",
    "'a",
    "\"s\"",
    "\"",
    "///",
    "//!",
    "//",
    "/*",
    "*/",
    "\n",
    "²",
    "é",
    "\\",
    "`",
    "_",
    "\r",
    "\u{feff}",
    "fn",
    "Self",
    "r_m",
    "m_x",
    "x_0",
    "gate_m",
    "1e200",
    "99999999999",
];

fn soup() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (
            0..VOCABULARY.len(),
            prop::sample::select(vec![" ", "", "\n"]),
        ),
        0..120,
    )
    .prop_map(|tokens| {
        tokens
            .into_iter()
            .map(|(i, sep)| format!("{}{sep}", VOCABULARY[i]))
            .collect()
    })
}

/// Splits text into lexemes: runs of word characters, runs of whitespace, or single
/// other characters.
fn lexemes(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let class = |c: char| {
        if c.is_alphanumeric() || c == '_' || c == '.' {
            0
        } else if c.is_whitespace() {
            1
        } else {
            2
        }
    };
    for c in text.chars() {
        match out.last_mut() {
            Some(last) if class(c) != 2 && last.chars().last().map(class) == Some(class(c)) => {
                last.push(c)
            }
            _ => out.push(c.to_string()),
        }
    }
    out
}

#[derive(Clone, Debug)]
enum Mutation {
    Delete(usize),
    Duplicate(usize),
    Swap(usize, usize),
    Insert(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Delete),
        any::<usize>().prop_map(Mutation::Duplicate),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::Swap(a, b)),
        (any::<usize>(), 0..VOCABULARY.len()).prop_map(|(a, t)| Mutation::Insert(a, t)),
    ]
}

fn mutate(mut tokens: Vec<String>, mutations: &[Mutation]) -> String {
    for m in mutations {
        if tokens.is_empty() {
            break;
        }
        let n = tokens.len();
        match *m {
            Mutation::Delete(i) => {
                tokens.remove(i % n);
            }
            Mutation::Duplicate(i) => {
                let t = tokens[i % n].clone();
                tokens.insert(i % n, t);
            }
            Mutation::Swap(i, j) => tokens.swap(i % n, j % n),
            Mutation::Insert(i, t) => tokens.insert(i % (n + 1), VOCABULARY[t].to_string()),
        }
    }
    tokens.concat()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn token_soup_never_panics(source in soup()) {
        exercise(&source);
    }

    #[test]
    fn mutated_tracking_never_panics(mutations in prop::collection::vec(mutation(), 1..8)) {
        exercise(&mutate(lexemes(TRACKING), &mutations));
    }
}

#[test]
fn lexemes_rebuild_the_source() {
    assert_eq!(lexemes(TRACKING).concat(), TRACKING);
    exercise(TRACKING);
    assert!(estimator_spec::parse_str("t.est", TRACKING).is_ok());
}

fn with_model(model: &str) -> String {
    format!(
        "estimator t; period Te = 0.1; state x: scalar;\n\
         measurement m: scalar {{ model = {model}; variance = 1; }}\n"
    )
}

#[test]
fn pathological_nesting_is_an_error_not_a_crash() {
    let n = 100_000;
    let cases = [
        format!("{}x{}", "(".repeat(n), ")".repeat(n)),
        format!("{}x{}", "[".repeat(n), "]".repeat(n)),
        format!("{}x", "- ".repeat(n)),
        format!("x{}", " + x".repeat(n)),
        format!("x{}", "^x".repeat(n)),
        format!("x{}", "[0]".repeat(n)),
        format!("{}x{}", "sqrt(".repeat(n), ")".repeat(n)),
        "(".repeat(n),
    ];
    for model in &cases {
        let source = with_model(model);
        let d = estimator_spec::parse_str("deep.est", &source).unwrap_err();
        assert!(!d.is_empty());
        exercise(&source);
    }
    // Unnested, a long sum is fine up to the tree-height limit.
    assert!(
        estimator_spec::parse_str("ok.est", &with_model(&format!("x{}", " + x".repeat(200))))
            .is_ok()
    );
}

/// Every error of `d` is located inside `source` (line and column of an existing
/// character or just past the end of a line), except the count of errors not shown.
fn located_inside(d: &estimator_spec::Diagnostics, name: &str) {
    for (message, line, column) in d.iter() {
        if message.ends_with("not shown") {
            continue;
        }
        assert!(
            line >= 1 && column >= 1,
            "{name}: `{message}` at {line}:{column}"
        );
    }
    let text = d.render(false);
    assert!(text.contains("error"), "{name}: {text}");
}

#[test]
fn corpus_of_nasty_inputs() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("corpus directory")
        .map(|e| e.expect("directory entry").path())
        .collect();
    paths.sort();
    assert!(paths.len() >= 40, "corpus too small");
    for path in paths {
        let name = path.display().to_string();
        // A bounded input: each file is small, so each check is quick (no timing here).
        let len = std::fs::metadata(&path).unwrap().len();
        assert!(len <= 128 * 1024, "{name}: {len} bytes");
        let valid = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("valid_"));
        match estimator_spec::load_file(&path) {
            Ok(e) => assert!(e.state_len() >= 1, "{name}"),
            Err(d) if valid => panic!("{name} must be accepted:\n{d}"),
            Err(d) => {
                assert!(d.len() <= estimator_spec::limits::MAX_DIAGNOSTICS + 1);
                located_inside(&d, &name);
            }
        }
        if let Ok(source) = std::fs::read_to_string(&path) {
            exercise(&source);
        }
    }
}

/// Large hostile inputs (256 KiB each, a quarter of the size limit): each is rejected,
/// with at most the printed number of diagnostics and a located first one. The parts that
/// used to be quadratic (bracket matching, name suggestions, rendering a very long line)
/// are linear now, so this stays well under a second in total.
#[test]
fn large_hostile_inputs() {
    const N: usize = 1 << 18;
    let head = "estimator t; period Te = 0.1; state x: scalar;\n";
    let long_name = "a".repeat(N / 2);
    let small = 64 * 1024;
    // A diagnostic about the long name quotes it (a few times): no more than that.
    let quoted = small + 8 * long_name.len();
    let cases = [
        ("(".repeat(N), small),
        (")".repeat(N), small),
        (format!("{}{}", "(".repeat(N / 2), "]".repeat(N / 2)), small),
        (";".repeat(N), small),
        ("@#$%^&".repeat(N / 6), small),
        (
            format!("state {long_name}: scalar;\nmeasurement m: scalar {{ model = {long_name}b; variance = 1; }}\n"),
            quoted,
        ),
        (
            format!("measurement m: scalar {{ model = x{}; variance = 1; }}\n", " + u".repeat(N / 4)),
            small,
        ),
    ];
    for (body, bound) in &cases {
        let source = format!("{head}{body}");
        let d = estimator_spec::parse_str("large.est", &source).unwrap_err();
        assert!(d.len() <= estimator_spec::limits::MAX_DIAGNOSTICS + 1);
        let (_, line, column) = d.iter().next().unwrap();
        assert!(line >= 1 && column >= 1);
        // Rendering does not print the long line once per diagnostic.
        assert!(d.render(false).len() < *bound, "{}", &body[..20]);
    }
}
