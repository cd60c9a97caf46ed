//! Structural analysis of the covariance: which entries of P can ever be non-zero.
//!
//! Starting from the initial covariance (diagonal) and the process noise (diagonal), the
//! pattern is closed under the prediction `P ← F P Fᵀ + Q` and under every scalar update
//! `P ← P − u uᵀ / s` with `u = P Hᵢᵀ`, until it no longer grows. Entries outside the
//! fixed point are identically zero for every run of the filter: they are neither stored
//! nor computed. The connected components of the pattern are independent sub-filters.

use std::collections::BTreeMap;

/// A symmetric boolean pattern over `n` states.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    n: usize,
    bits: Vec<bool>,
}

impl Pattern {
    /// The diagonal pattern.
    pub fn diagonal(n: usize) -> Self {
        let mut p = Pattern {
            n,
            bits: vec![false; n * n],
        };
        for i in 0..n {
            p.set(i, i);
        }
        p
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn get(&self, i: usize, j: usize) -> bool {
        self.bits[i * self.n + j]
    }

    /// Sets (i, j) and (j, i); returns whether it was new.
    pub fn set(&mut self, i: usize, j: usize) -> bool {
        let new = !self.bits[i * self.n + j];
        self.bits[i * self.n + j] = true;
        self.bits[j * self.n + i] = true;
        new
    }

    /// Number of stored entries (upper triangle, diagonal included).
    pub fn stored(&self) -> usize {
        (0..self.n)
            .map(|i| (i..self.n).filter(|&j| self.get(i, j)).count())
            .sum()
    }
}

/// The covariance structure found: the stored entries and the independent blocks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CovarianceStructure {
    pub pattern: Pattern,
    /// Stored entries `(i, j)` with `i <= j`, in packed order (row-major upper triangle).
    pub entries: Vec<(usize, usize)>,
    slots: BTreeMap<(usize, usize), usize>,
    /// Independent sub-filters: sorted state indices of each connected component, ordered
    /// by their first state.
    pub blocks: Vec<Vec<usize>>,
}

impl CovarianceStructure {
    /// Closes the diagonal pattern under the prediction (`f_rows[i]`: the columns where row
    /// i of F is non-zero) and the updates (`h_rows`: the non-zero columns of each Hᵢ).
    pub fn analyse(n: usize, f_rows: &[Vec<usize>], h_rows: &[Vec<usize>]) -> Self {
        Self::analyse_with(n, &[f_rows], h_rows, &[])
    }

    /// [`Self::analyse`] with several prediction-like maps `P ← A P Aᵀ` (`maps`: the
    /// supports of each A's rows — F, and an error-state correction's reset) and indices
    /// with no covariance at all (`absent`: an error-state quaternion's `q_0`; no map or
    /// H may reference them).
    pub fn analyse_with(
        n: usize,
        maps: &[&[Vec<usize>]],
        h_rows: &[Vec<usize>],
        absent: &[usize],
    ) -> Self {
        let mut pattern = Pattern::diagonal(n);
        for &i in absent {
            pattern.bits[i * n + i] = false;
        }
        loop {
            let mut grew = false;
            for f_rows in maps {
                grew |= close_under(&mut pattern, f_rows);
            }
            // Updates: u = P Hᵀ is non-zero where a state meets H's columns in P; the
            // rank-one correction fills nz(u) × nz(u).
            for h in h_rows {
                let support: Vec<usize> = (0..n)
                    .filter(|&a| h.iter().any(|&k| pattern.get(a, k)))
                    .collect();
                for (x, &a) in support.iter().enumerate() {
                    for &b in &support[x..] {
                        grew |= pattern.set(a, b);
                    }
                }
            }
            if !grew {
                break;
            }
        }
        let mut entries = Vec::new();
        let mut slots = BTreeMap::new();
        for i in 0..n {
            for j in i..n {
                if pattern.get(i, j) {
                    slots.insert((i, j), entries.len());
                    entries.push((i, j));
                }
            }
        }
        let mut blocks = components(&pattern);
        blocks.retain(|b| !(b.len() == 1 && absent.contains(&b[0])));
        CovarianceStructure {
            pattern,
            entries,
            slots,
            blocks,
        }
    }

    /// The packed slot of entry (i, j) (either order), or `None` if it is structurally zero.
    pub fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let key = if i <= j { (i, j) } else { (j, i) };
        self.slots.get(&key).copied()
    }

    pub fn stored(&self) -> usize {
        self.entries.len()
    }
}

/// Prediction: `(F S Fᵀ)_ij ≠ 0` iff some `k ∈ F_i`, `l ∈ F_j` with `S_kl`; whether the
/// pattern grew.
fn close_under(pattern: &mut Pattern, f_rows: &[Vec<usize>]) -> bool {
    let n = pattern.len();
    let mut grew = false;
    let snapshot = pattern.clone();
    for i in 0..n {
        for j in i..n {
            if pattern.get(i, j) {
                continue;
            }
            let coupled = f_rows[i]
                .iter()
                .any(|&k| f_rows[j].iter().any(|&l| snapshot.get(k, l)));
            if coupled {
                grew |= pattern.set(i, j);
            }
        }
    }
    grew
}

fn components(p: &Pattern) -> Vec<Vec<usize>> {
    let n = p.len();
    let mut seen = vec![false; n];
    let mut blocks = Vec::new();
    for start in 0..n {
        if seen[start] {
            continue;
        }
        let mut block = vec![start];
        seen[start] = true;
        let mut next = 0;
        while next < block.len() {
            let a = block[next];
            next += 1;
            for (b, seen_b) in seen.iter_mut().enumerate() {
                if !*seen_b && p.get(a, b) {
                    *seen_b = true;
                    block.push(b);
                }
            }
        }
        block.sort_unstable();
        blocks.push(block);
    }
    blocks
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoupled_chains_stay_apart() {
        // Two independent constant-velocity chains (0,1) and (2,3), each measured on its
        // first state: the cross-covariance must never appear.
        let f = vec![vec![0, 1], vec![1], vec![2, 3], vec![3]];
        let h = vec![vec![0], vec![2]];
        let s = CovarianceStructure::analyse(4, &f, &h);
        assert_eq!(s.blocks, vec![vec![0, 1], vec![2, 3]]);
        assert_eq!(
            s.entries,
            vec![(0, 0), (0, 1), (1, 1), (2, 2), (2, 3), (3, 3)]
        );
        assert_eq!(s.slot(1, 0), Some(1));
        assert_eq!(s.slot(0, 2), None);
    }

    #[test]
    fn a_shared_measurement_couples_blocks() {
        let f = vec![vec![0], vec![1], vec![2]];
        let h = vec![vec![0, 1]];
        let s = CovarianceStructure::analyse(3, &f, &h);
        assert_eq!(s.blocks, vec![vec![0, 1], vec![2]]);
        assert_eq!(s.stored(), 4);
    }

    #[test]
    fn unmeasured_constant_states_stay_diagonal() {
        let f = vec![vec![0], vec![1]];
        let s = CovarianceStructure::analyse(2, &f, &[]);
        assert_eq!(s.entries, vec![(0, 0), (1, 1)]);
        assert_eq!(s.blocks.len(), 2);
    }
}
