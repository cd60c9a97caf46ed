//! `estc new` as a process: the files it writes, the project's manifest (its own
//! workspace, the dependencies by path into this repository), and the refusals — a
//! non-empty directory, a bad name, a repository without the crates — each with exit 1, a
//! message naming the problem, and nothing written. Building and running the projects is
//! `scripts/user-projects.sh`'s job (it needs cargo and QEMU).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn estc_new(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_estc"))
        .arg("new")
        .args(args)
        .output()
        .expect("estc runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A fresh, empty directory for this test.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("estc_new_{}_{test}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .expect("readable")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("estc is in the repository")
        .to_path_buf()
}

fn text(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_host_project_is_a_workspace_of_its_own_depending_on_this_repository() {
    let dir = temp_dir("host");
    let project = dir.join("my-filter");
    let out = estc_new(&[project.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        entries(&project),
        [
            ".gitignore",
            "Cargo.toml",
            "README.md",
            "build.rs",
            "filters",
            "src"
        ]
    );
    assert_eq!(entries(&project.join("src")), ["main.rs", "motion.rs"]);
    assert_eq!(entries(&project.join("filters")), ["my_filter.est"]);

    let manifest = text(&project.join("Cargo.toml"));
    assert!(manifest.contains("name = \"my-filter\""), "{manifest}");
    assert!(manifest.contains("\n[workspace]\n"), "{manifest}");
    for krate in ["estimator-core", "estc-build"] {
        let path = repo().join(krate);
        let line = format!(
            "{krate} = {{ version = \"0.1\", path = \"{}\" }}",
            path.display()
        );
        assert!(manifest.contains(&line), "no `{line}` in:\n{manifest}");
    }
    let spec = text(&project.join("filters/my_filter.est"));
    assert!(spec.contains("estimator my_filter;"));
    let main = text(&project.join("src/main.rs"));
    assert!(main.contains("include_filter!(\"my_filter\")"));
    assert!(text(&project.join("build.rs")).contains("filters/my_filter.est"));
    // Only the project: no staging directory left beside it.
    assert_eq!(entries(&dir), ["my-filter"]);
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn a_firmware_project_targets_the_cortex_m4f_under_qemu() {
    let dir = temp_dir("firmware");
    let project = dir.join("fw");
    let out = estc_new(&["--firmware", project.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let config = text(&project.join(".cargo/config.toml"));
    assert!(
        config.contains("target = \"thumbv7em-none-eabihf\""),
        "{config}"
    );
    assert!(config.contains("qemu-system-arm -cpu cortex-m4 -machine mps2-an386"));
    assert!(project.join("memory.x").is_file());
    assert!(text(&project.join("src/main.rs")).starts_with("//! fw: Cortex-M4F firmware"));
    assert!(text(&project.join("build.rs")).contains("Precision::F32"));
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn an_empty_directory_is_filled_a_non_empty_one_refused() {
    let dir = temp_dir("existing");
    let empty = dir.join("empty");
    fs::create_dir(&empty).unwrap();
    let out = estc_new(&[empty.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(empty.join("Cargo.toml").is_file());

    let full = dir.join("full");
    fs::create_dir(&full).unwrap();
    fs::write(full.join("notes.txt"), "mine").unwrap();
    let out = estc_new(&[full.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("already exists and is not empty"),
        "{}",
        stderr(&out)
    );
    assert_eq!(entries(&full), ["notes.txt"]);

    fs::write(dir.join("file"), "").unwrap();
    let out = estc_new(&[dir.join("file").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("not a directory"), "{}", stderr(&out));
    assert_eq!(entries(&dir), ["empty", "file", "full"]);
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn bad_names_and_repositories_are_refused_with_nothing_written() {
    let dir = temp_dir("refused");
    let cases: [(&str, &[&str], &str); 6] = [
        ("My-Filter", &[], "lowercase"),
        ("2d", &[], "starting with a letter"),
        ("match", &[], "Rust keyword"),
        ("estimator-core", &[], "a dependency of the project"),
        (
            "ok",
            &["--path", "/nonexistent/estc"],
            "no `estimator-core/Cargo.toml`",
        ),
        ("ok", &["--path", "../.."], "relative --path"),
    ];
    for (name, extra, expected) in cases {
        let mut args = vec![dir.join(name).to_str().unwrap().to_owned()];
        args.extend(extra.iter().map(|s| (*s).to_owned()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = estc_new(&args);
        assert_eq!(out.status.code(), Some(1), "{name} {extra:?}");
        let err = stderr(&out);
        assert!(
            err.starts_with("error: ") && err.contains(expected),
            "{name}: {err}"
        );
        assert!(
            entries(&dir).is_empty(),
            "{name}: wrote {:?}",
            entries(&dir)
        );
    }
    let out = estc_new(&[dir.join("missing/x").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("does not exist"), "{}", stderr(&out));
    let _ = fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_relative_path_is_taken_from_the_new_project() {
    let dir = temp_dir("relative");
    let project = dir.join("rel");
    // From the project's directory, the repository is found through its absolute path's
    // components: `../..` up to `/`, then down again.
    let up = "../".repeat(project.components().count() - 1);
    let relative = format!("{up}{}", repo().strip_prefix("/").unwrap().display());
    let out = estc_new(&[project.to_str().unwrap(), "--path", &relative]);
    assert!(out.status.success(), "{}", stderr(&out));
    let manifest = text(&project.join("Cargo.toml"));
    assert!(manifest.contains(&format!("path = \"{relative}/estimator-core\"")));
    let _ = fs::remove_dir_all(&dir);
}
