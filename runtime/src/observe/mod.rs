//! `estc observe`: local observability of a spec's chosen measurement rows along a
//! trajectory (the method: `docs/observability.md`). The spec is linearised at every tick
//! of the trajectory ([`linear`]), in coordinates where a quaternion is three rotation
//! angles and every coordinate is scaled by its prior σ ([`coords`]); over windows of the
//! trajectory the observability Gramian `W = Σ Φᵀ Hᵀ R⁻¹ H Φ` of the rows' samples (at the
//! log's own times) is accumulated, `Φ` the state transition from the window's start.
//! Its eigen-decomposition gives the rank, the unobservable directions and the weakly
//! observable ones ([`verdict`]); [`text`] prints them.

pub mod coords;
pub mod linear;
pub mod source;
pub mod text;
pub mod verdict;

use estimator_spec::model::Estimator;
use nalgebra::{DMatrix, RowDVector, SymmetricEigen};

use crate::log::{SensorLog, Table};
use coords::Coords;
use linear::Linear;

/// What to analyse.
#[derive(Clone, Debug)]
pub struct Options {
    /// Rows or whole measurements (`accel_y`, `mag`); empty: every row.
    pub rows: Vec<String>,
    /// Window length [s].
    pub window: f64,
    /// Singular values at or below this are "weak" (1: the window knows the direction
    /// no better than the prior).
    pub weak: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rows: Vec::new(),
            window: 5.0,
            weak: 1.0,
        }
    }
}

/// One window's Gramian, decomposed.
#[derive(Clone, Debug)]
pub struct Window {
    pub from: f64,
    pub to: f64,
    /// Row samples fused in the window.
    pub samples: usize,
    /// Singular values (√ of the Gramian's eigenvalues), ascending.
    pub sigma: Vec<f64>,
    /// The matching directions, one column each, in scaled coordinates.
    pub directions: DMatrix<f64>,
}

/// The analysis of a trajectory.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub spec: String,
    pub coords: Vec<String>,
    /// Quaternion blocks whose norm was projected out.
    pub quaternions: Vec<String>,
    pub rows: Vec<String>,
    /// Chosen measurements with no sample in the log.
    pub silent: Vec<String>,
    pub whole: Window,
    pub windows: Vec<Window>,
    pub options: Options,
}

/// A measurement row: its measurement, its row and its name (`accel_y`).
#[derive(Clone, Debug)]
struct Row {
    measurement: usize,
    row: usize,
    name: String,
    variance: f64,
}

fn all_rows(spec: &Estimator) -> Vec<Row> {
    let mut rows = Vec::new();
    for (m, meas) in spec.measurements.iter().enumerate() {
        for (r, suffix) in meas.rows.iter().enumerate() {
            let name = if suffix.is_empty() {
                meas.name.clone()
            } else {
                format!("{}_{suffix}", meas.name)
            };
            let variance = meas.variance[r];
            rows.push(Row {
                measurement: m,
                row: r,
                name,
                variance,
            });
        }
    }
    rows
}

/// The rows `wanted` names (rows or whole measurements), in the spec's order.
fn choose_rows(spec: &Estimator, wanted: &[String]) -> Result<Vec<Row>, String> {
    let all = all_rows(spec);
    if wanted.is_empty() {
        return Ok(all);
    }
    for w in wanted {
        let known =
            all.iter().any(|r| &r.name == w) || spec.measurements.iter().any(|m| &m.name == w);
        if !known {
            let names: Vec<&str> = all.iter().map(|r| r.name.as_str()).collect();
            let meas: Vec<&str> = spec.measurements.iter().map(|m| m.name.as_str()).collect();
            return Err(format!(
                "--rows: `{w}` is no row of `{}`: its rows are {} (or whole measurements: {})",
                spec.name,
                names.join(", "),
                meas.join(", ")
            ));
        }
    }
    let chosen = |r: &Row| {
        wanted
            .iter()
            .any(|w| *w == r.name || *w == spec.measurements[r.measurement].name)
    };
    Ok(all.into_iter().filter(chosen).collect())
}

/// The state at every tick of `traj` (a truth or an estimate table): each element from
/// its column, the spec's initial value where the table has none; quaternions normalised.
fn states(spec: &Estimator, traj: &Table, coords: &Coords) -> Vec<Vec<f64>> {
    let mut cols = Vec::new();
    for s in &spec.states {
        for i in 0..s.len() {
            cols.push((traj.column(&s.element_name(i)), s.init[i]));
        }
    }
    traj.rows
        .iter()
        .map(|row| {
            let mut x: Vec<f64> = cols
                .iter()
                .map(|&(c, init)| c.and_then(|c| row.get(c).copied()).unwrap_or(init))
                .collect();
            coords.normalised(&mut x);
            x
        })
        .collect()
}

/// A Gramian being accumulated from `from`.
struct Acc {
    from: f64,
    phi: DMatrix<f64>,
    gram: DMatrix<f64>,
    samples: usize,
}

impl Acc {
    fn new(from: f64, m: usize) -> Self {
        Acc {
            from,
            phi: DMatrix::identity(m, m),
            gram: DMatrix::zeros(m, m),
            samples: 0,
        }
    }

    fn fuse(&mut self, h: &RowDVector<f64>, variance: f64) {
        let g = h * &self.phi;
        self.gram += g.transpose() * &g / variance;
        self.samples += 1;
    }

    fn finish(self, to: f64) -> Window {
        let eig = SymmetricEigen::new(self.gram);
        let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let sigma = order
            .iter()
            .map(|&i| eig.eigenvalues[i].max(0.0).sqrt())
            .collect();
        let directions = eig.eigenvectors.select_columns(&order);
        Window {
            from: self.from,
            to,
            samples: self.samples,
            sigma,
            directions,
        }
    }
}

/// Analyses the rows of `opts` of `spec` along the trajectory `traj` (one row per tick),
/// with the row samples of `log` (its sensors named as the spec's measurements; the
/// spec's inputs from the log's sensors of their names, 0 before their first sample).
pub fn analyse(
    spec: &Estimator,
    traj: &Table,
    log: &SensorLog,
    opts: &Options,
) -> Result<Analysis, String> {
    if !(opts.window > 0.0 && opts.window.is_finite()) {
        return Err(format!(
            "--window: {} is not a positive duration",
            opts.window
        ));
    }
    let rows = choose_rows(spec, &opts.rows)?;
    if traj.t.len() < 2 {
        return Err("the trajectory has fewer than two ticks".into());
    }
    let coords = Coords::new(spec);
    let linear = Linear::new(spec);
    let xs = states(spec, traj, &coords);
    let sensor_of: Vec<Option<usize>> = log
        .sensors
        .iter()
        .map(|s| spec.measurements.iter().position(|m| &m.name == s))
        .collect();
    let input_of: Vec<Option<usize>> = log
        .sensors
        .iter()
        .map(|s| {
            let k = spec.inputs.iter().position(|u| &u.name == s)?;
            Some(spec.input_offsets()[k])
        })
        .collect();
    let n_inputs: usize = spec.inputs.iter().map(|u| u.ty.len()).sum();
    let mut u = vec![0.0; n_inputs];
    let m = coords.len();
    let mut whole = Acc::new(traj.t[0], m);
    let mut win = Acc::new(traj.t[0], m);
    let mut windows = Vec::new();
    let mut used = vec![false; spec.measurements.len()];
    let mut next = 0;
    let samples = &log.samples;
    for (k, x) in xs.iter().enumerate() {
        let t = traj.t[k];
        if t >= win.from + opts.window - 1e-9 && k + 1 < xs.len() {
            let done = std::mem::replace(&mut win, Acc::new(t, m));
            windows.push(done.finish(t));
        }
        let dt = traj.t.get(k + 1).map_or(spec.period.default, |t1| t1 - t);
        let (f, h) = linear.at(x, &u, dt);
        let tangent = coords.tangent(x);
        while next < samples.len() && samples[next].t <= t + 1e-9 {
            let s = &samples[next];
            next += 1;
            if let Some(off) = input_of[s.sensor] {
                let len = u.len().saturating_sub(off).min(3);
                u[off..off + len].copy_from_slice(&s.v[..len]);
            }
            let Some(meas) = sensor_of[s.sensor] else {
                continue;
            };
            for r in rows.iter().filter(|r| r.measurement == meas) {
                if !s.v.get(r.row).is_some_and(|v| v.is_finite()) {
                    continue;
                }
                used[meas] = true;
                let hr = h[meas][r.row].transpose() * &tangent;
                whole.fuse(&hr, r.variance);
                win.fuse(&hr, r.variance);
            }
        }
        if k + 1 < xs.len() {
            // The step's end in the model's own frame: the quaternion `f(x)` reaches, not
            // the trajectory's next one (a truth the Euler model does not follow exactly
            // would otherwise leak a little information into directions no row sees).
            let mut x1 = linear.next(x, &u, dt);
            coords.normalised(&mut x1);
            let step = coords.cotangent(&x1) * f * &tangent;
            whole.phi = &step * &whole.phi;
            win.phi = &step * &win.phi;
        }
    }
    let end = traj.t[traj.t.len() - 1];
    windows.push(win.finish(end));
    let mut silent: Vec<String> = Vec::new();
    for r in &rows {
        let name = &spec.measurements[r.measurement].name;
        if !used[r.measurement] && !silent.contains(name) {
            silent.push(name.clone());
        }
    }
    Ok(Analysis {
        spec: spec.name.clone(),
        coords: coords.names.clone(),
        quaternions: coords.quaternions.clone(),
        rows: rows.into_iter().map(|r| r.name).collect(),
        silent,
        whole: whole.finish(end),
        windows,
        options: opts.clone(),
    })
}

#[cfg(test)]
mod tests;
