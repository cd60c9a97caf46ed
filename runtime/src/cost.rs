//! The arithmetic a run cost: the generated functions' op counts (`codegen::ir::ops`,
//! what each printed function's `Ops:` comment says) times how often the run called
//! them, per second of log — the report's test 9 "computation reduced", measured.

use codegen::lower::program::{self, RankOneStyle};
use codegen::lower::LoweredFilter;

use crate::run::RunResult;

/// Floating-point operations per second of the built-in filter `filter` in `result`:
/// `predict` per call (`RunResult::predictions`), each row per accepted sample (filter arithmetic,
/// renormalisation and checks), over `seconds` of log.
pub fn ops_per_second(filter: &str, result: &RunResult, seconds: f64) -> Result<f64, String> {
    let source = crate::filter::builtin_source(filter)
        .ok_or_else(|| format!("no built-in filter `{filter}`"))?;
    let spec =
        estimator_spec::parse_str(&format!("{filter}.est"), source).map_err(|d| d.render(false))?;
    let lowered = LoweredFilter::new(&spec);
    let ir = program::build(&lowered, RankOneStyle::DEFAULT);
    let total = |f: &codegen::ir::Function| {
        let o = ir.ops(f);
        (o.core.total() + o.renormalize.total() + o.checks.total()) as f64
    };
    let mut ops = result.predictions as f64 * total(&ir.predict);
    for row in &result.rows {
        let name = format!("update_{}", row.name);
        let f = ir
            .rows
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| format!("`{filter}` has no function `{name}`"))?;
        ops += row.accepted as f64 * total(f);
    }
    Ok(ops / seconds)
}
