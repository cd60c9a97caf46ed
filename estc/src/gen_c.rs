//! `estc gen FILE --lang c -o DIR`: the C99 header and source of a spec, written to
//! `DIR/<name>.h` and `DIR/<name>.c` (the directory created when missing), each file whole
//! or not at all (`estimator_runtime::atomic`), never over the spec itself; with
//! `--check`, nothing is written: both files are compared with what the spec generates.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use codegen::emit::CFiles;

fn fail(e: String) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// The two files of `files` in `dir`, header first.
fn outputs<'a>(dir: &Path, files: &'a CFiles) -> [(PathBuf, &'a String); 2] {
    [
        (dir.join(files.header_name()), &files.header),
        (dir.join(files.source_name()), &files.source),
    ]
}

/// Writes `files` into `dir` (or, with `check`, compares them) and says where they went.
pub(crate) fn write(
    spec_file: &Path,
    files: &CFiles,
    dir: Option<&Path>,
    check: bool,
) -> Result<(), ExitCode> {
    use estimator_runtime::atomic::{refuse_overwriting_inputs, write_bytes};
    let Some(dir) = dir else {
        eprintln!(
            "error: `--lang c` writes a header and a source file: name their directory with -o DIR"
        );
        return Err(ExitCode::from(2));
    };
    let outputs = outputs(dir, files);
    if check {
        return check_outputs(&outputs);
    }
    std::fs::create_dir_all(dir).map_err(|e| fail(format!("{}: {e}", dir.display())))?;
    for (path, _) in &outputs {
        refuse_overwriting_inputs(path, &[("the spec", spec_file)]).map_err(fail)?;
    }
    for (path, text) in &outputs {
        write_bytes(path, text.as_bytes()).map_err(|e| fail(e.to_string()))?;
    }
    eprintln!(
        "wrote {} and {}",
        outputs[0].0.display(),
        outputs[1].0.display()
    );
    Ok(())
}

/// `--check`: exit 1 with every stale or missing file's summary, writing nothing.
fn check_outputs(outputs: &[(PathBuf, &String)]) -> Result<(), ExitCode> {
    let stale: Vec<String> = outputs
        .iter()
        .filter_map(|(path, text)| codegen::emit::check_file(path, text).err())
        .collect();
    if stale.is_empty() {
        return Ok(());
    }
    for summary in stale {
        eprintln!("error: {summary}");
    }
    Err(ExitCode::from(1))
}
