//! Data-driven diagnostics tests: every spec in `tests/fixtures/bad/` must fail with the
//! number of errors its first line announces (`// errors: N`), and its rendered
//! diagnostics (no color) are kept as insta snapshots in `tests/snapshots/`.

use std::path::{Path, PathBuf};

fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("fixtures directory")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "est"))
        .collect();
    paths.sort();
    paths
}

/// The `N` of a first line `// errors: N`.
fn announced(source: &str) -> usize {
    source
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("// errors: "))
        .and_then(|n| n.trim().parse().ok())
        .expect("fixture must start with `// errors: N`")
}

#[test]
fn there_are_enough_fixtures() {
    assert!(fixtures().len() >= 25);
}

#[test]
fn each_bad_spec_reports_its_errors() {
    for path in fixtures() {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let source = std::fs::read_to_string(&path).unwrap();
        let diags = match estimator_spec::parse_str(&name, &source) {
            Ok(_) => panic!("{name} was accepted"),
            Err(d) => d,
        };
        let rendered = diags.render(false);
        assert_eq!(diags.len(), announced(&source), "{name}:\n{rendered}");
        for (message, line, column) in diags.iter() {
            assert!(
                line >= 1 && column >= 1,
                "{name}: `{message}` has no position"
            );
        }
        assert_eq!(diags.to_string(), rendered);
        let stem = name.trim_end_matches(".est").to_string();
        insta::with_settings!({ snapshot_path => "snapshots", prepend_module_to_snapshot => false }, {
            insta::assert_snapshot!(stem, rendered);
        });
    }
}

#[test]
fn colored_rendering_has_the_same_text() {
    let path = fixtures().into_iter().next().unwrap();
    let source = std::fs::read_to_string(&path).unwrap();
    let diags = estimator_spec::parse_str("x.est", &source).unwrap_err();
    let colored = diags.render(true);
    assert!(colored.contains("\u{1b}["), "no ANSI escapes");
    let stripped = strip_ansi(&colored);
    assert_eq!(stripped, diags.render(false));
}

fn strip_ansi(s: &str) -> String {
    let mut out = String::new();
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for d in chars.by_ref() {
                if d == 'm' {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[test]
fn unreadable_file_is_a_diagnostic() {
    let err = estimator_spec::load_file(Path::new("/nonexistent/spec.est")).unwrap_err();
    assert_eq!(err.len(), 1);
    let (message, line, column) = err.iter().next().unwrap();
    assert!(
        message.contains("cannot read `/nonexistent/spec.est`"),
        "{message}"
    );
    assert_eq!((line, column), (0, 0));
    assert!(err.render(false).contains("error: cannot read"));
}
