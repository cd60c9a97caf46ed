//! A window's Gramian read out: its rank, the coordinates that are unobservable on their
//! own ("b_g_2"), the unobservable directions that mix coordinates, and the weakly
//! observable directions with their singular values.

use nalgebra::{DMatrix, DVector};

use super::Window;

/// A singular value at or below this fraction of the largest is zero (unobservable):
/// the eigen-decomposition's round-off is about 1.5e-8 of the largest in σ.
pub const RELATIVE_ZERO: f64 = 1e-6;

/// A direction: its coefficients on the coordinates (unit norm), largest first, those
/// of at least 0.1 in magnitude.
pub type Direction = Vec<(f64, String)>;

/// What a window says.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    pub rank: usize,
    pub dimension: usize,
    /// Coordinates with (almost) all of their axis in the unobservable subspace.
    pub unobservable: Vec<String>,
    /// The rest of the unobservable subspace, as mixed directions.
    pub mixed: Vec<Direction>,
    /// Weakly observable directions: (σ, direction), σ ascending.
    pub weak: Vec<(f64, Direction)>,
    /// Per coordinate, its marginal σ: `1/√(W⁺)ᵢᵢ`, what the window knows of it with
    /// every other coordinate unknown (0 when its axis touches the unobservable subspace).
    pub marginal: Vec<f64>,
}

impl Verdict {
    /// Whether coordinate `name` is unobservable, alone or in a mixed direction.
    pub fn hides(&self, name: &str) -> bool {
        self.unobservable.iter().any(|n| n == name)
            || self.mixed.iter().flatten().any(|(_, n)| n == name)
    }

    /// The smallest singular value of a weak direction that involves `name` (a
    /// coefficient of at least 0.3), if any.
    pub fn weak_sigma(&self, name: &str) -> Option<f64> {
        self.weak
            .iter()
            .find(|(_, d)| d.iter().any(|(c, n)| n == name && c.abs() >= 0.3))
            .map(|(s, _)| *s)
    }
}

fn direction(v: &DVector<f64>, names: &[String]) -> Direction {
    let mut d: Direction = v
        .iter()
        .zip(names)
        .filter(|(c, _)| c.abs() >= 0.1)
        .map(|(c, n)| (*c, n.clone()))
        .collect();
    d.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
    // A direction's sign is arbitrary: make the largest coefficient positive.
    if d.first().is_some_and(|(c, _)| *c < 0.0) {
        d.iter_mut().for_each(|(c, _)| *c = -*c);
    }
    d
}

/// Coordinate `i`'s marginal σ in `w`, whose first `nulls` directions are unobservable.
fn marginal(w: &Window, nulls: usize, i: usize) -> f64 {
    let v = &w.directions;
    let hidden: f64 = (0..nulls).map(|j| v[(i, j)].powi(2)).sum();
    if hidden > 1e-6 {
        return 0.0;
    }
    let inv: f64 = (nulls..w.sigma.len())
        .map(|j| v[(i, j)].powi(2) / w.sigma[j].powi(2))
        .sum();
    1.0 / inv.sqrt()
}

/// Reads `w` with coordinate names `names` and the weak threshold `weak`.
pub fn verdict(w: &Window, names: &[String], weak: f64) -> Verdict {
    let max = w.sigma.last().copied().unwrap_or(0.0);
    let zero = RELATIVE_ZERO * max;
    let nulls = w.sigma.iter().take_while(|&&s| s <= zero).count();
    let null = w.directions.columns(0, nulls).into_owned();
    let alone: Vec<usize> = (0..names.len())
        .filter(|&i| null.row(i).norm_squared() > 0.99)
        .collect();
    // The null space with those coordinates' axes removed, what is left of it.
    let mut rest = null.clone();
    for &i in &alone {
        rest.row_mut(i).fill(0.0);
    }
    let mixed = if nulls > alone.len() {
        let svd = rest.svd(true, false);
        let u = svd.u.unwrap_or_else(|| DMatrix::zeros(names.len(), 0));
        (0..svd.singular_values.len())
            .filter(|&j| svd.singular_values[j] > 0.5)
            .map(|j| direction(&u.column(j).into_owned(), names))
            .collect()
    } else {
        Vec::new()
    };
    let weak = (nulls..w.sigma.len())
        .take_while(|&j| w.sigma[j] <= weak)
        .map(|j| {
            (
                w.sigma[j],
                direction(&w.directions.column(j).into_owned(), names),
            )
        })
        .collect();
    let marginal = (0..names.len()).map(|i| marginal(w, nulls, i)).collect();
    Verdict {
        marginal,
        rank: names.len() - nulls,
        dimension: names.len(),
        unobservable: alone.iter().map(|&i| names[i].clone()).collect(),
        mixed,
        weak,
    }
}
