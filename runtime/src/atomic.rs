//! Output files written whole or not at all: [`replace`] writes into a temporary file in
//! the target's directory (`tempfile`) and renames it over the target only once the
//! writer succeeded and the data reached the disk, so a failed or interrupted write
//! leaves the previous file intact and never a fragment. [`refuse_overwriting_inputs`]
//! keeps an output path from naming one of the command's inputs (compared as canonical
//! paths, through the parent directory when the output does not exist yet, and by file
//! identity for hard links).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::log::FileError;

fn file_error(file: &Path, reason: impl std::fmt::Display) -> FileError {
    FileError {
        file: file.to_path_buf(),
        line: 0,
        reason: reason.to_string(),
    }
}

/// The directory a file of path `target` lives in (`.` for a bare file name).
fn parent_dir(target: &Path) -> &Path {
    match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A temporary file next to `target`, named `.<name>.<random><ext>` (the extension kept,
/// so writers that pick a format by extension, like the PNG encoder, still work), with
/// the permissions `File::create` would give (the umask applies).
fn temporary_next_to(target: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let suffix = target
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(&suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(parent_dir(target))
}

/// Writes `target` through `write`, which gets the temporary file's path and an open
/// handle on it; on success the temporary file is flushed to disk and renamed over
/// `target`, on failure it is removed and `target` is left as it was. `write`'s own error
/// is returned as it is; failing to create, sync or rename the file is a [`FileError`]
/// of `target`.
pub fn replace<T, E: From<FileError>>(
    target: &Path,
    write: impl FnOnce(&Path, &mut File) -> Result<T, E>,
) -> Result<T, E> {
    let mut tmp = temporary_next_to(target).map_err(|e| {
        file_error(
            target,
            format!(
                "cannot create a temporary file in {}: {e}",
                parent_dir(target).display()
            ),
        )
    })?;
    let path = tmp.path().to_path_buf();
    let value = write(&path, tmp.as_file_mut())?;
    tmp.as_file()
        .sync_all()
        .map_err(|e| file_error(target, e))?;
    tmp.persist(target).map_err(|e| {
        file_error(
            target,
            format!("cannot rename the written file into place: {}", e.error),
        )
    })?;
    Ok(value)
}

/// Writes `target` through a buffered writer (see [`replace`]).
pub fn write_file(
    target: &Path,
    body: impl FnOnce(&mut BufWriter<&mut File>) -> std::io::Result<()>,
) -> Result<(), FileError> {
    replace(target, |_, file| {
        let mut w = BufWriter::new(file);
        body(&mut w)
            .and_then(|()| w.flush())
            .map_err(|e| file_error(target, e))
    })
}

/// Writes `bytes` to `target` (see [`replace`]).
pub fn write_bytes(target: &Path, bytes: &[u8]) -> Result<(), FileError> {
    write_file(target, |w| w.write_all(bytes))
}

/// The canonical form of `p`, also when `p` does not exist yet (its parent's canonical
/// form joined with its name); `None` when neither resolves.
fn canonical(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let name = p.file_name()?;
    parent_dir(p).canonicalize().ok().map(|d| d.join(name))
}

#[cfg(unix)]
fn same_inode(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_inode(_: &Path, _: &Path) -> bool {
    false
}

/// Whether `a` and `b` name the same file (one may not exist yet).
pub fn same_file(a: &Path, b: &Path) -> bool {
    same_inode(a, b) || matches!((canonical(a), canonical(b)), (Some(x), Some(y)) if x == y)
}

/// Refuses an `output` that is one of `inputs` (`(what, path)`, e.g. `("the log", …)`),
/// before anything is written.
pub fn refuse_overwriting_inputs(output: &Path, inputs: &[(&str, &Path)]) -> Result<(), String> {
    match inputs.iter().find(|(_, p)| same_file(output, p)) {
        Some((what, p)) => Err(format!(
            "{}: the output is {what} ({}); refusing to overwrite an input — choose another output path",
            output.display(),
            p.display()
        )),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("runtime_atomic_{}_{name}", std::process::id()));
        std::fs::create_dir_all(&d).expect("dir");
        d
    }

    #[test]
    fn a_failed_write_leaves_the_previous_file_and_no_fragment() {
        let d = dir("fail");
        let target = d.join("out.csv");
        std::fs::write(&target, "previous").expect("write");
        let r = write_file(&target, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        });
        let e = r.expect_err("fails");
        assert!(e.to_string().contains("disk full"), "{e}");
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "previous");
        let left: Vec<_> = std::fs::read_dir(&d).expect("ls").collect();
        assert_eq!(left.len(), 1, "the temporary file is removed");
        write_bytes(&target, b"new").expect("writes");
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "new");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn outputs_naming_an_input_are_refused_even_before_they_exist() {
        let d = dir("same");
        let input = d.join("log.csv");
        std::fs::write(&input, "t,sensor,x,y,z\n").expect("write");
        let spelled = d.join(".").join("log.csv");
        assert!(refuse_overwriting_inputs(&spelled, &[("the log", &input)]).is_err());
        let missing = d.join("sub/../new.csv");
        assert!(!same_file(&missing, &input));
        assert!(same_file(&d.join("new.csv"), &d.join("./new.csv")));
        #[cfg(unix)]
        {
            let link = d.join("hard.csv");
            let _ = std::fs::remove_file(&link);
            std::fs::hard_link(&input, &link).expect("link");
            assert!(same_file(&link, &input));
        }
        assert!(refuse_overwriting_inputs(&d.join("est.csv"), &[("the log", &input)]).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }
}
