//! Random equivalence cases: a [`RandomCase`] restricted to a filter's covariance pattern,
//! with random noises, period and gates, loaded identically into the reference EKF and
//! into any [`Filter`] (a generated module or the interpreter).

use estimator_core::{Filter, Scalar};
use estimator_spec::model::{Estimator, NoiseKind};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::view;
use crate::{RandomCase, ReferenceEkf, UpdateForm};

/// The stored covariance pattern of a generated filter: slot `k` is entry
/// `(row[k], col[k])`, `row[k] <= col[k]`; every other entry is structurally zero.
#[derive(Clone, Debug)]
pub struct CovPattern {
    pub n: usize,
    pub row: Vec<usize>,
    pub col: Vec<usize>,
    /// `slot[i][j]`: the slot of entry (i, j) (either order), if stored.
    slot: Vec<Vec<Option<usize>>>,
}

impl CovPattern {
    pub fn new(n: usize, row: &[usize], col: &[usize]) -> Result<Self, String> {
        if row.len() != col.len() {
            return Err("COV_ROW and COV_COL differ in length".into());
        }
        let mut slot = vec![vec![None; n]; n];
        for (k, (&i, &j)) in row.iter().zip(col).enumerate() {
            if i > j || j >= n {
                return Err(format!("slot {k}: ({i}, {j}) is not in the upper triangle"));
            }
            if slot[i][j].is_some() {
                return Err(format!("slot {k}: ({i}, {j}) stored twice"));
            }
            slot[i][j] = Some(k);
            slot[j][i] = Some(k);
        }
        // A state without a variance must have no covariance at all (an error-state
        // quaternion's `q_0`).
        let partial = |i: usize| slot[i][i].is_none() && slot[i].iter().any(Option::is_some);
        if let Some(i) = (0..n).find(|&i| partial(i)) {
            return Err(format!("the variance of state {i} is not stored"));
        }
        Ok(CovPattern {
            n,
            row: row.to_vec(),
            col: col.to_vec(),
            slot,
        })
    }

    /// The pattern of a filter, from its `covariance_slot`: every packed slot must hold
    /// exactly one entry of the upper triangle, and (i, j) and (j, i) the same slot.
    pub fn of<F: Filter + ?Sized>(f: &F) -> Result<Self, String> {
        let n = f.state().len();
        let len = f.covariance().len();
        let mut entry: Vec<Option<(usize, usize)>> = vec![None; len];
        for j in 0..n {
            for i in 0..=j {
                let Some(k) = f.covariance_slot(i, j) else {
                    continue;
                };
                if f.covariance_slot(j, i) != Some(k) {
                    return Err(format!("({i}, {j}) in slot {k}, ({j}, {i}) elsewhere"));
                }
                match entry.get_mut(k) {
                    None => return Err(format!("({i}, {j}) in slot {k} of {len}")),
                    Some(Some((a, b))) => {
                        return Err(format!("slot {k} holds ({a}, {b}) and ({i}, {j})"))
                    }
                    Some(e) => *e = Some((i, j)),
                }
            }
        }
        let (row, col): (Vec<usize>, Vec<usize>) = entry
            .iter()
            .enumerate()
            .map(|(k, e)| e.ok_or_else(|| format!("slot {k} holds no entry")))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .unzip();
        Self::new(n, &row, &col)
    }

    /// The states with no covariance at all (an error-state quaternion's `q_0`).
    pub fn absent(&self) -> Vec<usize> {
        (0..self.n).filter(|&i| self.slot(i, i).is_none()).collect()
    }

    pub fn slot(&self, i: usize, j: usize) -> Option<usize> {
        self.slot.get(i).and_then(|r| r.get(j)).copied().flatten()
    }

    pub fn len(&self) -> usize {
        self.row.len()
    }

    pub fn is_empty(&self) -> bool {
        self.row.is_empty()
    }

    /// The stored entries of `p`, slot by slot.
    pub fn pack(&self, p: &DMatrix<f64>) -> Vec<f64> {
        self.row
            .iter()
            .zip(&self.col)
            .map(|(&i, &j)| p[(i, j)])
            .collect()
    }

    /// The symmetric matrix of a packed covariance (structural zeros as zeros).
    pub fn unpack(&self, packed: &[f64]) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.n, self.n);
        for ((&i, &j), &v) in self.row.iter().zip(&self.col).zip(packed) {
            p[(i, j)] = v;
            p[(j, i)] = v;
        }
        p
    }

    /// `p` with every structurally zero entry set to zero.
    pub fn mask(&self, p: &DMatrix<f64>) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |i, j| {
            if self.slot(i, j).is_some() {
                p[(i, j)]
            } else {
                0.0
            }
        })
    }

    /// The structurally zero entries of `p` that are not exactly zero.
    pub fn leaks(&self, p: &DMatrix<f64>) -> Vec<(usize, usize, f64)> {
        let mut out = Vec::new();
        for i in 0..self.n {
            for j in 0..self.n {
                if self.slot(i, j).is_none() && p[(i, j)] != 0.0 {
                    out.push((i, j, p[(i, j)]));
                }
            }
        }
        out
    }
}

/// Scalar row `k` of the generated code: row `row` of measurement `meas`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowRef {
    pub meas: usize,
    pub row: usize,
}

impl RowRef {
    /// Every scalar row in the filter's row order (measurement order, then row order),
    /// checked against the filter's row names.
    pub fn all<F: Filter + ?Sized>(f: &F, model: &Estimator) -> Result<Vec<RowRef>, String> {
        let rows: Vec<RowRef> = model
            .measurements
            .iter()
            .enumerate()
            .flat_map(|(meas, m)| (0..m.rows.len()).map(move |row| RowRef { meas, row }))
            .collect();
        let names: Vec<&str> = (0..f.row_count()).filter_map(|r| f.row_name(r)).collect();
        if names.len() != rows.len() {
            return Err(format!(
                "{} filter rows, the spec has {}",
                names.len(),
                rows.len()
            ));
        }
        for (name, r) in names.iter().zip(&rows) {
            let m = &model.measurements[r.meas];
            // A scalar measurement's one row is named after it (its row name is empty).
            let want = match m.rows[r.row].as_str() {
                "" => m.name.clone(),
                row => format!("{}_{row}", m.name),
            };
            if *name != want {
                return Err(format!("filter row {name} where the spec has {want}"));
            }
        }
        Ok(rows)
    }
}

/// One random filter configuration, shared by the reference and the filter under test.
#[derive(Clone, Debug)]
pub struct EquivCase {
    pub x: DVector<f64>,
    /// SPD, zero wherever the generated pattern is.
    pub p: DMatrix<f64>,
    pub params: Vec<f64>,
    pub inputs: Vec<f64>,
    /// Per state block with process noise: its values (`q_<block>`); `None` without noise.
    pub q: Vec<Option<Vec<f64>>>,
    /// Per measurement: row variances (`r_<measurement>`).
    pub r: Vec<Vec<f64>>,
    /// Per measurement: the gate γ (`None`: no gate, `INFINITY` in the generated code).
    pub gate: Vec<Option<f64>>,
    pub dt: f64,
}

/// A factor in `[lo, hi]`, log-uniform.
fn log_uniform(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..hi.ln())).exp()
}

impl EquivCase {
    /// Deterministic for a given seed: [`RandomCase::new`] for x, P, parameters and inputs,
    /// with P symmetrised and its structurally zero entries removed (and, if that lost positive
    /// definiteness, its diagonal raised until it is SPD again); every noise value scaled
    /// by a log-uniform factor in [1/2, 2] (odd seeds: process noises replaced by values
    /// that add between 1/4 and 1 times the prior variance); half the measurements gated with γ in [4, 25]
    /// (so the measurements of [`Self::measurement`] pass: ν² ≤ r < s); `dt` within a
    /// factor 2 of the nominal period.
    pub fn new(model: &Estimator, pattern: &CovPattern, seed: u64) -> Self {
        let case = RandomCase::new(model, seed);
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed_ca5e);
        // Exactly symmetric (the product D A Aᵀ D is only symmetric up to rounding), so
        // that the stored upper triangle is the whole matrix.
        let sym = (&case.p + case.p.transpose()) * 0.5;
        let mut p = pattern.mask(&sym);
        let diag = pattern.mask(&DMatrix::from_diagonal(&case.p.diagonal()));
        // Rows with no covariance stay zero: SPD on the others.
        let mut absent = DMatrix::zeros(p.nrows(), p.ncols());
        for i in pattern.absent() {
            absent[(i, i)] = 1.0;
        }
        while (&p + &absent).cholesky().is_none() {
            p += &diag * 0.5;
        }
        let dt = model.period.default * log_uniform(&mut rng, 0.5, 2.0);
        // Odd seeds: discrete noises of the size of the variances they add to (a spec's
        // noise can be far below its initial variance, and then a wrong noise element would
        // not show in one prediction).
        let comparable = seed % 2 == 1;
        let q = model
            .states
            .iter()
            .map(|b| {
                b.noise.as_ref().map(|n| {
                    let per = match n.kind {
                        NoiseKind::Density => dt,
                        NoiseKind::Variance => 1.0,
                    };
                    n.values
                        .iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let factor = log_uniform(&mut rng, 0.5, 2.0);
                            match p.get((b.offset + i, b.offset + i)) {
                                Some(pii) if comparable => pii / per * factor / 2.0,
                                _ => v * factor,
                            }
                        })
                        .collect()
                })
            })
            .collect();
        let r = model
            .measurements
            .iter()
            .map(|m| {
                m.variance
                    .iter()
                    .map(|v| v * log_uniform(&mut rng, 0.5, 2.0))
                    .collect()
            })
            .collect();
        let gate = model
            .measurements
            .iter()
            .map(|_| rng.random_bool(0.5).then(|| rng.random_range(4.0..25.0)))
            .collect();
        EquivCase {
            x: case.x,
            p,
            params: case.params,
            inputs: case.inputs,
            q,
            r,
            gate,
            dt,
        }
    }

    /// The case with every value rounded to `S`, so that the reference (in f64) starts
    /// from exactly what a filter in `S` holds.
    pub fn rounded<S: Scalar>(&self) -> Self {
        let round = view::round::<S>;
        let round_v = |v: &[f64]| v.iter().map(|&a| round(a)).collect::<Vec<f64>>();
        EquivCase {
            x: self.x.map(round),
            p: self.p.map(round),
            params: round_v(&self.params),
            inputs: round_v(&self.inputs),
            q: self.q.iter().map(|q| q.as_deref().map(round_v)).collect(),
            r: self.r.iter().map(|r| round_v(r)).collect(),
            gate: self.gate.iter().map(|g| g.map(round)).collect(),
            dt: round(self.dt),
        }
    }

    /// The reference EKF in this configuration (plain covariance update `P − K H P`, the
    /// form the generated code implements).
    pub fn reference(&self, model: &Estimator) -> ReferenceEkf {
        let mut m = model.clone();
        for (block, q) in m.states.iter_mut().zip(&self.q) {
            if let (Some(noise), Some(q)) = (block.noise.as_mut(), q) {
                noise.values.clone_from(q);
            }
        }
        for ((meas, r), g) in m.measurements.iter_mut().zip(&self.r).zip(&self.gate) {
            meas.variance.clone_from(r);
            meas.gate = *g;
        }
        let mut ekf = ReferenceEkf::new(m);
        ekf.x.clone_from(&self.x);
        ekf.p.clone_from(&self.p);
        ekf.params.clone_from(&self.params);
        ekf.inputs.clone_from(&self.inputs);
        ekf.form = UpdateForm::Plain;
        ekf
    }

    /// A copy of `fresh` (a filter of `model` with pattern `pattern`) in this
    /// configuration.
    pub fn load<F: Filter + Clone>(
        &self,
        fresh: &F,
        model: &Estimator,
        pattern: &CovPattern,
    ) -> Result<F, String> {
        let mut f = fresh.clone();
        view::set_x(&mut f, self.x.as_slice())?;
        view::set_p(&mut f, &pattern.pack(&self.p))?;
        view::set_model_params(&mut f, model, &self.params)?;
        for (block, q) in model.states.iter().zip(&self.q) {
            if let Some(q) = q {
                view::set_param(&mut f, &format!("q_{}", block.name), q)?;
            }
        }
        for ((meas, r), gate) in model.measurements.iter().zip(&self.r).zip(&self.gate) {
            view::set_param(&mut f, &format!("r_{}", meas.name), r)?;
            let gate = [gate.unwrap_or(f64::INFINITY)];
            view::set_param(&mut f, &format!("gate_{}", meas.name), &gate)?;
            // The reference has no plausibility bound: the outliers these cases inject
            // must reach the gate (the bound's own tests are `tests/interpreter.rs` and
            // the runtime's).
            view::set_param(&mut f, &format!("bound_{}", meas.name), &[f64::INFINITY])?;
        }
        Ok(f)
    }
}

/// A frozen set: one whole state block chosen by the seed, plus each other state with
/// probability 1/4, never everything.
pub fn frozen_states(model: &Estimator, rng: &mut StdRng) -> Vec<usize> {
    let n = model.state_len();
    let block = &model.states[rng.random_range(0..model.states.len())];
    let mut frozen: Vec<usize> = (block.offset..block.offset + block.len()).collect();
    for i in 0..n {
        if !frozen.contains(&i) && rng.random_range(0..4) == 0 {
            frozen.push(i);
        }
    }
    frozen.sort_unstable();
    if frozen.len() == n {
        frozen.pop();
    }
    frozen
}

pub fn measurement(
    ekf: &ReferenceEkf,
    row: RowRef,
    r: f64,
    rng: &mut StdRng,
) -> Result<f64, String> {
    let lin = ekf
        .linearize_measurement(row.meas)
        .map_err(|e| e.to_string())?;
    let h = lin
        .value
        .get(row.row)
        .copied()
        .ok_or_else(|| format!("no row {row:?}"))?;
    Ok(h + r.max(0.0).sqrt() * rng.random_range(-1.0..1.0))
}

/// The checked spec `name` with the pattern and rows of `f`, a filter of it, after
/// checking that the filter's name and sizes are the spec's.
pub fn spec_for<F: Filter + ?Sized>(
    name: &str,
    f: &F,
) -> Result<(Estimator, CovPattern, Vec<RowRef>), String> {
    let model = spec_named(name)?;
    if f.name() != model.name {
        return Err(format!("filter {} for spec {}", f.name(), model.name));
    }
    check_sizes(f, &model)?;
    let pattern = CovPattern::of(f)?;
    let rows = RowRef::all(f, &model)?;
    Ok((model, pattern, rows))
}

/// The filter has the spec's states and inputs, and every spec parameter by name with the
/// spec's number of elements.
fn check_sizes<F: Filter + ?Sized>(f: &F, model: &Estimator) -> Result<(), String> {
    let name = &model.name;
    let sizes = [
        ("states", f.state().len(), model.state_len()),
        ("inputs", f.input_len(), model.input_len()),
    ];
    for (what, got, want) in sizes {
        if got != want {
            return Err(format!("{name}: {got} filter {what}, the spec has {want}"));
        }
    }
    for p in &model.params {
        let got = f.param(&p.name).map(<[F::Scalar]>::len);
        if got != Some(p.ty.len()) {
            return Err(format!(
                "{name}: parameter `{}`: {got:?} values, the spec has {}",
                p.name,
                p.ty.len()
            ));
        }
    }
    Ok(())
}

/// Every spec file of `estimator-spec/specs/`, sorted by path (the order of the generated
/// crate's build script).
pub fn spec_files() -> Result<Vec<std::path::PathBuf>, String> {
    let dir = crate::specs::spec_path("x")
        .parent()
        .map(std::path::Path::to_path_buf)
        .ok_or("no specs directory")?;
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "est"))
        .collect();
    files.sort();
    Ok(files)
}

/// The checked spec whose `estimator` name is `name` (file names need not match).
pub fn spec_named(name: &str) -> Result<Estimator, String> {
    for path in spec_files()? {
        if let Ok(model) = estimator_spec::load_file(&path) {
            if model.name == name {
                return Ok(model);
            }
        }
    }
    Err(format!("no spec declares `estimator {name};`"))
}
