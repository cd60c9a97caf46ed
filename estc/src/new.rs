//! `estc new DIR [--firmware] [--path REPO]`: a standalone project around one filter.
//!
//! The project is its own cargo workspace: `Cargo.toml`, `build.rs` (the build API compiles
//! `filters/<name>.est` into `OUT_DIR`), `src/main.rs` and `src/motion.rs` (a simulated body
//! the filter tracks), a README and a `.gitignore`; `--firmware` makes it a `no_std`
//! Cortex-M4F image run under QEMU (`memory.x`, `.cargo/config.toml`). The templates are
//! the files of `estc/templates/`, with `{{name}}` (the crate), `{{filter}}` (the
//! estimator and its module: the crate name with `_` for `-`) and `{{repo}}` (this
//! repository, which `estimator-core` and `estc-build` come from by path) filled in.
//!
//! The project is written into a temporary directory beside `DIR` and renamed into place,
//! so a failure leaves nothing behind.

use std::fmt;
use std::fs;
use std::path::{Component, Path, PathBuf};

/// The kind of project.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A host binary running the filter on a simulated body.
    Host,
    /// `no_std` Cortex-M4F firmware doing the same under QEMU.
    Firmware,
}

/// A template: where it goes in the project and its text.
struct Template {
    path: &'static str,
    text: &'static str,
}

macro_rules! template {
    ($path:literal, $file:literal) => {
        Template {
            path: $path,
            text: include_str!(concat!("../templates/", $file)),
        }
    };
}

// The templates' manifests are `Cargo.toml.in`: a directory holding a `Cargo.toml` is a
// package of its own, which cargo leaves out of this crate's published package.

/// What both kinds of project hold.
const COMMON: &[Template] = &[
    template!("filters/{{filter}}.est", "filter.est"),
    template!("src/motion.rs", "motion.rs"),
    template!(".gitignore", "gitignore"),
];

const HOST: &[Template] = &[
    template!("Cargo.toml", "host/Cargo.toml.in"),
    template!("build.rs", "host/build.rs"),
    template!("src/main.rs", "host/main.rs"),
    template!("README.md", "host/README.md"),
];

const FIRMWARE: &[Template] = &[
    template!("Cargo.toml", "firmware/Cargo.toml.in"),
    template!("build.rs", "firmware/build.rs"),
    template!("src/main.rs", "firmware/main.rs"),
    template!("README.md", "firmware/README.md"),
    template!("memory.x", "firmware/memory.x"),
    template!(".cargo/config.toml", "firmware/config.toml"),
];

/// Names a project may not take, and why: a package cannot depend on its own name, and a
/// module named like a crate would hide it from the generated code.
const TAKEN: &[(&str, &str)] = &[
    ("std", "a crate of Rust's"),
    ("core", "a crate of Rust's"),
    ("alloc", "a crate of Rust's"),
    ("proc_macro", "a crate of Rust's"),
    ("test", "a crate of Rust's"),
    ("estimator_core", "a dependency of the project"),
    ("estc_build", "a dependency of the project"),
    ("libm", "a dependency of the project"),
    ("cortex_m", "a dependency of the firmware"),
    ("cortex_m_rt", "a dependency of the firmware"),
    ("cortex_m_semihosting", "a dependency of the firmware"),
    ("motion", "the project's simulation module"),
    ("debug", "a module the firmware's main.rs imports"),
];

/// Rust's primitive types: a module of that name would hide the type (`f64::from`).
const PRIMITIVES: &[&str] = &[
    "bool", "char", "str", "f32", "f64", "i8", "i16", "i32", "i64", "i128", "isize", "u8", "u16",
    "u32", "u64", "u128", "usize",
];

/// Rust's keywords (strict and reserved, 2015–2024), which cannot name a crate or module.
const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "static", "struct", "super", "trait", "true", "type", "unsafe",
    "use", "where", "while", "abstract", "become", "box", "do", "final", "macro", "override",
    "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// The longest package name crates.io accepts.
const MAX_NAME_LEN: usize = 64;

/// Why no project was created.
#[derive(Debug)]
pub struct Error(String);

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

fn error(message: impl Into<String>) -> Error {
    Error(message.into())
}

/// The project's names: the crate, and the estimator (its spec and Rust module).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Names {
    pub crate_name: String,
    pub filter: String,
}

impl Names {
    /// Checks `name` as a crate name (lowercase ASCII letters, digits, `-` and `_`,
    /// starting with a letter; not a keyword, a built-in crate or a dependency).
    pub fn new(name: &str) -> Result<Names, Error> {
        let expected = "a crate name is lowercase ASCII letters, digits, `-` and `_`, \
                        starting with a letter";
        let first_is_letter = name.chars().next().is_some_and(|c| c.is_ascii_lowercase());
        let allowed = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || "-_".contains(c);
        if !first_is_letter || !name.chars().all(allowed) {
            return Err(error(format!("invalid project name `{name}`: {expected}")));
        }
        if name.len() > MAX_NAME_LEN {
            return Err(error(format!(
                "invalid project name `{name}`: longer than {MAX_NAME_LEN} characters"
            )));
        }
        let filter = name.replace('-', "_");
        if KEYWORDS.contains(&filter.as_str()) {
            return Err(error(format!(
                "invalid project name `{name}`: `{filter}` is a Rust keyword"
            )));
        }
        if PRIMITIVES.contains(&filter.as_str()) {
            return Err(error(format!(
                "invalid project name `{name}`: `{filter}` is a primitive type"
            )));
        }
        if let Some((_, what)) = TAKEN.iter().find(|(taken, _)| *taken == filter) {
            return Err(error(format!(
                "invalid project name `{name}`: `{filter}` is {what}"
            )));
        }
        Ok(Names {
            crate_name: name.to_owned(),
            filter,
        })
    }
}

/// The files of a project, relative to its directory, with the placeholders filled in.
///
/// `repo` is written as the `path` of the `estimator-core` and `estc-build` dependencies.
/// The spec is checked: a name the spec language refuses is an error here, not at the
/// project's first build.
pub fn files(names: &Names, kind: Kind, repo: &str) -> Result<Vec<(PathBuf, String)>, Error> {
    let specific = match kind {
        Kind::Host => HOST,
        Kind::Firmware => FIRMWARE,
    };
    let repo = toml_escape(repo);
    let fill = |text: &str| {
        text.replace("{{name}}", &names.crate_name)
            .replace("{{filter}}", &names.filter)
            .replace("{{repo}}", &repo)
    };
    let files: Vec<(PathBuf, String)> = COMMON
        .iter()
        .chain(specific)
        .map(|t| (PathBuf::from(fill(t.path)), fill(t.text)))
        .collect();
    check_spec(&files)?;
    Ok(files)
}

/// Parses and checks the project's spec.
fn check_spec(files: &[(PathBuf, String)]) -> Result<(), Error> {
    for (path, text) in files.iter().filter(|(p, _)| p.starts_with("filters")) {
        let name = path.display().to_string();
        estimator_spec::parse_str(&name, text).map_err(|diags| {
            error(format!(
                "the project's spec does not check:\n{}",
                diags.render(false)
            ))
        })?;
    }
    Ok(())
}

/// `s` inside a TOML basic string (`"…"`).
fn toml_escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// The repository this estc was built from (the parent of the `estc` crate).
pub fn default_repo() -> PathBuf {
    let estc = Path::new(env!("CARGO_MANIFEST_DIR"));
    estc.parent().unwrap_or(estc).to_path_buf()
}

/// Creates the project in `dir` (which must not exist, or be empty); returns its names.
///
/// `repo` (default: [`default_repo`]) is written into `Cargo.toml` as given; a relative
/// path is relative to `dir`, as cargo reads it.
pub fn create(dir: &Path, kind: Kind, repo: Option<&Path>) -> Result<Names, Error> {
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| error(format!("`{}` does not name a directory", dir.display())))?;
    let names = Names::new(name)?;
    let replaces_empty_dir = check_target(dir)?;
    let parent = existing_parent(dir)?;
    let repo = repo.map_or_else(default_repo, Path::to_path_buf);
    check_repo(dir, &repo)?;
    let repo_text = repo
        .to_str()
        .ok_or_else(|| error(format!("`{}` is not valid UTF-8", repo.display())))?;
    let files = files(&names, kind, repo_text)?;

    let staging = staging_builder().tempdir_in(parent).map_err(|e| {
        error(format!(
            "cannot create a directory in `{}`: {e}",
            parent.display()
        ))
    })?;
    for (path, text) in &files {
        write_file(&staging.path().join(path), text)?;
    }
    if replaces_empty_dir {
        fs::remove_dir(dir)
            .map_err(|e| error(format!("cannot replace `{}`: {e}", dir.display())))?;
    }
    fs::rename(staging.path(), dir)
        .map_err(|e| error(format!("cannot create `{}`: {e}", dir.display())))?;
    // Renamed: nothing left for the guard to remove.
    let _ = staging.keep();
    Ok(names)
}

/// The directory `dir` goes in, which must exist.
fn existing_parent(dir: &Path) -> Result<&Path, Error> {
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if parent.is_dir() {
        Ok(parent)
    } else {
        Err(error(format!(
            "`{}` does not exist: create it first",
            parent.display()
        )))
    }
}

/// A hidden temporary directory with a new directory's usual permissions (tempfile's
/// default, 0700 on Unix, would stay on the project after the rename).
fn staging_builder() -> tempfile::Builder<'static, 'static> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(".estc-new-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Less the umask, as for any directory created.
        builder.permissions(fs::Permissions::from_mode(0o777));
    }
    builder
}

/// Refuses an existing file or non-empty directory; `true` when `dir` is an empty directory.
fn check_target(dir: &Path) -> Result<bool, Error> {
    let shown = dir.display();
    match fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(error(format!("cannot read `{shown}`: {e}"))),
        Ok(meta) if !meta.is_dir() => {
            Err(error(format!("`{shown}` already exists (not a directory)")))
        }
        Ok(_) => {
            let mut entries =
                fs::read_dir(dir).map_err(|e| error(format!("cannot read `{shown}`: {e}")))?;
            if entries.next().is_some() {
                Err(error(format!(
                    "`{shown}` already exists and is not empty: choose another name or remove it"
                )))
            } else {
                Ok(true)
            }
        }
    }
}

/// Checks that `repo` (relative paths from `dir`) holds the crates the project uses.
fn check_repo(dir: &Path, repo: &Path) -> Result<(), Error> {
    let resolved = join_lexically(dir, repo);
    for krate in ["estimator-core", "estc-build"] {
        if !resolved.join(krate).join("Cargo.toml").is_file() {
            let relative = if repo.is_relative() {
                " (a relative --path is taken from the new project's directory)"
            } else {
                ""
            };
            return Err(error(format!(
                "no `{krate}/Cargo.toml` in `{}`{relative}: pass --path with the estimator \
                 compiler's repository",
                repo.display()
            )));
        }
    }
    Ok(())
}

/// `base.join(path)` with each leading `..` of `path` taking off a component of `base`, as
/// cargo resolves it: `base` need not exist yet.
fn join_lexically(base: &Path, path: &Path) -> PathBuf {
    let mut joined = base.to_path_buf();
    for component in path.components() {
        match component {
            Component::ParentDir
                if matches!(joined.components().next_back(), Some(Component::Normal(_))) =>
            {
                joined.pop();
            }
            Component::CurDir => {}
            other => joined.push(other),
        }
    }
    joined
}

fn write_file(path: &Path, text: &str) -> Result<(), Error> {
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent)
            .map_err(|e| error(format!("cannot create `{}`: {e}", parent.display())))?;
    }
    fs::write(path, text).map_err(|e| error(format!("cannot write `{}`: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_crate_name_rules() {
        let names = Names::new("my-filter_2").unwrap();
        assert_eq!(names.crate_name, "my-filter_2");
        assert_eq!(names.filter, "my_filter_2");
        for bad in [
            "",
            "2d",
            "-x",
            "Demo",
            "a b",
            "ü",
            "type",
            "core",
            "estimator-core",
            "motion",
            "debug",
            "f64",
        ] {
            assert!(Names::new(bad).is_err(), "{bad:?} accepted");
        }
        assert!(Names::new(&"a".repeat(MAX_NAME_LEN + 1)).is_err());
    }

    #[test]
    fn every_placeholder_is_filled_and_the_spec_checks() {
        let names = Names::new("demo").unwrap();
        for kind in [Kind::Host, Kind::Firmware] {
            let files = files(&names, kind, "/some/repo").unwrap();
            for (path, text) in &files {
                assert!(
                    !text.contains("{{"),
                    "{}: unfilled placeholder",
                    path.display()
                );
            }
            let spec = files
                .iter()
                .find(|(p, _)| p == Path::new("filters/demo.est"));
            assert!(spec.is_some_and(|(_, t)| t.contains("estimator demo;")));
        }
    }

    /// Every file below `dir` but `target/` and `Cargo.lock`, relative to `dir`.
    fn project_files(dir: &Path) -> Vec<PathBuf> {
        let mut found = Vec::new();
        let mut pending = vec![dir.to_path_buf()];
        while let Some(d) = pending.pop() {
            for entry in fs::read_dir(&d).unwrap() {
                let path = entry.unwrap().path();
                let relative = path.strip_prefix(dir).unwrap().to_path_buf();
                if relative == Path::new("target") || relative == Path::new("Cargo.lock") {
                    continue;
                }
                if path.is_dir() {
                    pending.push(path);
                } else {
                    found.push(relative);
                }
            }
        }
        found.sort();
        found
    }

    /// The checked-in examples are what `estc new examples/NAME [--firmware] --path ../..`
    /// writes, file for file (a Cargo.lock of a build in place aside).
    #[test]
    fn the_examples_are_what_estc_new_writes() {
        for (name, kind, flag) in [
            ("host-tracking", Kind::Host, ""),
            ("firmware-tracking", Kind::Firmware, " --firmware"),
        ] {
            let dir = default_repo().join("examples").join(name);
            let regenerate = format!(
                "regenerate: rm -r examples/{name} && estc new examples/{name}{flag} --path ../.."
            );
            let mut expected = files(&Names::new(name).unwrap(), kind, "../..").unwrap();
            expected.sort();
            let paths: Vec<PathBuf> = expected.iter().map(|(p, _)| p.clone()).collect();
            assert_eq!(project_files(&dir), paths, "examples/{name}: {regenerate}");
            for (path, text) in &expected {
                let actual = fs::read_to_string(dir.join(path)).unwrap();
                assert!(
                    actual == *text,
                    "examples/{name}/{}: {regenerate}",
                    path.display()
                );
            }
        }
    }

    #[test]
    fn a_relative_repository_is_resolved_from_the_project_directory() {
        let join = |b: &str, p: &str| join_lexically(Path::new(b), Path::new(p));
        assert_eq!(join("examples/host", "../.."), Path::new(""));
        assert_eq!(join("/a/b/c", "../x"), Path::new("/a/b/x"));
        assert_eq!(join("c", "../../x"), Path::new("../x"));
        assert_eq!(join("/a/b", "/repo"), Path::new("/repo"));
    }

    #[test]
    fn the_repository_path_is_escaped_for_toml() {
        assert_eq!(toml_escape(r#"C:\x "y""#), r#"C:\\x \"y\""#);
    }

    #[test]
    fn a_name_the_spec_language_refuses_is_an_error() {
        let names = Names {
            crate_name: "x".into(),
            filter: "1x".into(),
        };
        let err = files(&names, Kind::Host, "/r").unwrap_err().to_string();
        assert!(err.contains("does not check"), "{err}");
    }
}
