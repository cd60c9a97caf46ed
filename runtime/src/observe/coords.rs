//! The coordinates the observability analysis works in: the spec's state elements, except
//! that a renormalised quaternion block (`quat`) is replaced by three small rotation
//! angles about the navigation frame's axes (north, east, down in the shipped specs),
//! `q ≈ [1, δθ/2] ⊗ q̂`. The fourth direction of the block, its norm, is a constraint
//! (the filter renormalises after every step), not something to observe: projecting it
//! out keeps the analysis from reporting it. Every coordinate is scaled by its prior
//! standard deviation (the spec's `init_var`), so singular values are comparable across
//! units: information relative to the prior's.

use estimator_spec::model::{Estimator, Type};
use nalgebra::DMatrix;

/// A renormalised quaternion block at `offset` (4 elements) whose 3 angles start at
/// coordinate `coord`.
#[derive(Clone, Copy, Debug)]
struct QuatBlock {
    offset: usize,
    coord: usize,
}

/// The map between state elements and analysis coordinates.
pub struct Coords {
    /// Coordinate names (`q_rot_n`, `b_g_2`, …).
    pub names: Vec<String>,
    /// Prior standard deviation of each coordinate.
    pub scale: Vec<f64>,
    /// Quaternion blocks projected to angles (their names, for the report).
    pub quaternions: Vec<String>,
    /// Per state element: its coordinate, `None` inside a quaternion block.
    plain: Vec<Option<usize>>,
    quats: Vec<QuatBlock>,
    n_state: usize,
}

impl Coords {
    pub fn new(spec: &Estimator) -> Self {
        let mut c = Coords {
            names: Vec::new(),
            scale: Vec::new(),
            quaternions: Vec::new(),
            plain: Vec::new(),
            quats: Vec::new(),
            n_state: 0,
        };
        for s in &spec.states {
            if s.ty == Type::Quat && s.renormalize {
                let var = s.init_var.iter().sum::<f64>() / 4.0;
                c.quats.push(QuatBlock {
                    offset: s.offset,
                    coord: c.names.len(),
                });
                for axis in ["n", "e", "d"] {
                    c.names.push(format!("{}_rot_{axis}", s.name));
                    c.scale.push(2.0 * var.sqrt());
                }
                c.plain.extend([None; 4]);
                c.quaternions.push(s.name.clone());
                continue;
            }
            for i in 0..s.len() {
                c.plain.push(Some(c.names.len()));
                c.names.push(s.element_name(i));
                c.scale.push(s.init_var[i].sqrt());
            }
        }
        c.n_state = c.plain.len();
        c
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// `T(x)`: state perturbation per unit scaled coordinate (`n_state × len`).
    pub fn tangent(&self, x: &[f64]) -> DMatrix<f64> {
        let mut t = DMatrix::zeros(self.n_state, self.len());
        for (i, c) in self.plain.iter().enumerate() {
            if let Some(c) = *c {
                t[(i, c)] = self.scale[c];
            }
        }
        for b in &self.quats {
            let e = rotation_columns(&x[b.offset..b.offset + 4]);
            for (k, col) in e.iter().enumerate() {
                for (r, v) in col.iter().enumerate() {
                    t[(b.offset + r, b.coord + k)] = v * self.scale[b.coord + k];
                }
            }
        }
        t
    }

    /// `T⁺(x)`: a left inverse of [`Coords::tangent`] that drops the quaternion's norm
    /// direction (`len × n_state`).
    pub fn cotangent(&self, x: &[f64]) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.len(), self.n_state);
        for (i, c) in self.plain.iter().enumerate() {
            if let Some(c) = *c {
                p[(c, i)] = 1.0 / self.scale[c];
            }
        }
        for b in &self.quats {
            // The columns are orthogonal, each of squared norm 1/4 for a unit quaternion.
            let e = rotation_columns(&x[b.offset..b.offset + 4]);
            for (k, col) in e.iter().enumerate() {
                for (r, v) in col.iter().enumerate() {
                    p[(b.coord + k, b.offset + r)] = 4.0 * v / self.scale[b.coord + k];
                }
            }
        }
        p
    }

    /// `x` with its quaternion blocks normalised (a trajectory read from a file).
    pub fn normalised(&self, x: &mut [f64]) {
        for b in &self.quats {
            let q = &mut x[b.offset..b.offset + 4];
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if n > 0.0 {
                q.iter_mut().for_each(|v| *v /= n);
            }
        }
    }
}

/// `∂q/∂δθ` for `q' = [1, δθ/2] ⊗ q` (scalar first): column `i` is `½ [0, e_i] ⊗ q`.
fn rotation_columns(q: &[f64]) -> [[f64; 4]; 3] {
    let [q0, q1, q2, q3] = [q[0], q[1], q[2], q[3]];
    [
        [-q1, q0, -q3, q2].map(|v| v / 2.0),
        [-q2, q3, q0, -q1].map(|v| v / 2.0),
        [-q3, -q2, q1, q0].map(|v| v / 2.0),
    ]
}

#[cfg(test)]
mod tests {
    use super::rotation_columns;

    /// The columns are `½ [0, e_i] ⊗ q`: checked against a finite rotation about north
    /// applied on the left, and against each other (orthogonal, squared norm ¼).
    #[test]
    fn rotation_columns_are_left_rotations_and_orthogonal() {
        let q = [0.9f64, 0.1, -0.3, 0.2];
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        let q = q.map(|v| v / n);
        let e = rotation_columns(&q);
        let h: f64 = 1e-6;
        // [cos h/2, sin h/2, 0, 0] ⊗ q, Hamilton product written out.
        let (c, s) = ((h / 2.0).cos(), (h / 2.0).sin());
        let turned = [
            c * q[0] - s * q[1],
            c * q[1] + s * q[0],
            c * q[2] - s * q[3],
            c * q[3] + s * q[2],
        ];
        for r in 0..4 {
            assert!(((turned[r] - q[r]) / h - e[0][r]).abs() < 1e-6, "row {r}");
        }
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..4).map(|r| e[i][r] * e[j][r]).sum();
                let want = if i == j { 0.25 } else { 0.0 };
                assert!((dot - want).abs() < 1e-12, "{i} {j}: {dot}");
            }
        }
    }
}
