//! `estc gen FILE --lang c -o DIR`: the C99 header and source of a spec, written to
//! `DIR/<name>.h` and `DIR/<name>.c` (the directory created when missing), each file whole
//! or not at all (`estimator_runtime::atomic`), never over the spec itself.

use std::path::Path;
use std::process::ExitCode;

use codegen::emit::{emit_c, COptions};
use codegen::ir::FilterIr;
use codegen::lower::LoweredFilter;
use estimator_spec::model::Precision;

/// Prints the C files of `lowered`/`ir` into `dir` and says where they went.
pub(crate) fn write(
    spec_file: &Path,
    lowered: &LoweredFilter,
    ir: &FilterIr,
    precision: Precision,
    source_name: String,
    dir: Option<&Path>,
) -> Result<(), ExitCode> {
    use estimator_runtime::atomic::{refuse_overwriting_inputs, write_bytes};
    let Some(dir) = dir else {
        eprintln!(
            "error: `--lang c` writes a header and a source file: name their directory with -o DIR"
        );
        return Err(ExitCode::from(2));
    };
    let options = COptions {
        precision,
        source_name,
        prefix: None,
    };
    let files = emit_c(lowered, ir, &options).map_err(|e| {
        eprintln!("error: {}: {e}", spec_file.display());
        ExitCode::from(2)
    })?;
    let fail = |e: String| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    };
    std::fs::create_dir_all(dir).map_err(|e| fail(format!("{}: {e}", dir.display())))?;
    let outputs = [
        (dir.join(files.header_name()), &files.header),
        (dir.join(files.source_name()), &files.source),
    ];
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
