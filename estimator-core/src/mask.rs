//! Bit sets of states and rows ([`Mask`]) and fusion schedules ([`Schedule`]).

/// A set of indices (bit `i`: index `i`), `W` 64-bit words: the states to inhibit, the
/// rows to fuse. Indices are `usize` or anything that converts to one (a module's `Row`).
///
/// ```
/// use estimator_core::Mask;
///
/// // Freeze a 3-state bias block at states 10..13 of a 19-state filter, then release one.
/// let mut inhibit = Mask::<1>::NONE;
/// inhibit.insert_range(10, 3);
/// inhibit.remove(12_usize);
/// assert!(inhibit.contains(10_usize) && inhibit.contains(11_usize));
/// assert!(!inhibit.contains(12_usize));
/// assert_eq!(Mask::<1>::first(3).bits, [0b111]);
/// inhibit.insert(200_usize); // past 64·W: ignored, never a panic
/// assert_eq!(inhibit.bits, [0b1100_0000_0000]);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Mask<const W: usize> {
    pub bits: [u64; W],
}

impl<const W: usize> Default for Mask<W> {
    fn default() -> Self {
        Self::NONE
    }
}

impl<const W: usize> Mask<W> {
    /// The empty set.
    pub const NONE: Self = Mask { bits: [0; W] };

    /// The set `0..n` (indices past `64·W` are ignored).
    pub const fn first(n: usize) -> Self {
        let mut bits = [0u64; W];
        let mut w = 0;
        while w < W {
            let below = n.saturating_sub(w * 64);
            bits[w] = if below >= 64 {
                u64::MAX
            } else {
                (1u64 << below) - 1
            };
            w += 1;
        }
        Mask { bits }
    }

    pub fn is_empty(&self) -> bool {
        is_empty(&self.bits)
    }

    pub fn contains(&self, i: impl Into<usize>) -> bool {
        bit(&self.bits, i.into())
    }

    /// Adds `i` (ignored when out of range).
    pub fn insert(&mut self, i: impl Into<usize>) {
        let i = i.into();
        if let Some(w) = self.bits.get_mut(i / 64) {
            *w |= 1 << (i % 64);
        }
    }

    /// Removes `i` (ignored when out of range).
    pub fn remove(&mut self, i: impl Into<usize>) {
        let i = i.into();
        if let Some(w) = self.bits.get_mut(i / 64) {
            *w &= !(1 << (i % 64));
        }
    }

    /// Adds or removes `i`.
    pub fn set(&mut self, i: impl Into<usize>, on: bool) {
        if on {
            self.insert(i);
        } else {
            self.remove(i);
        }
    }

    /// Adds `start..start + len` (a whole state block: `idx::B_G`, `idx::B_G_LEN`).
    pub fn insert_range(&mut self, start: usize, len: usize) {
        for i in start..start.saturating_add(len) {
            self.insert(i);
        }
    }
}

/// Whether bit `i` of the words `bits` is set (false past the end).
pub fn bit(bits: &[u64], i: usize) -> bool {
    bits.get(i / 64).is_some_and(|w| (w >> (i % 64)) & 1 == 1)
}

/// Whether no bit of `bits` is set.
pub fn is_empty(bits: &[u64]) -> bool {
    bits.iter().all(|&w| w == 0)
}

/// A fusion schedule over `N` rows (a row mask of `W` words): row `r` is due at tick `t` when
/// `(t + phase[r]) % every[r] == 0` (`every[r] == 0`: never). The report's test 9 fuses
/// one accelerometer axis per 40 ms tick: `every = 3` and phases 0, 1, 2 on its rows.
///
/// ```
/// use estimator_core::Schedule;
///
/// // Three accelerometer rows, one per tick in turn.
/// let schedule = Schedule::<3, 1> { every: [3, 3, 3], phase: [0, 2, 1] };
/// let rows_due: Vec<Vec<usize>> = (0..4)
///     .map(|tick| (0..3).filter(|&r| schedule.due(tick).contains(r)).collect())
///     .collect();
/// assert_eq!(rows_due, [vec![0], vec![1], vec![2], vec![0]]);
/// assert!(!schedule.is_due(7, 0)); // an unknown row is never due
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Schedule<const N: usize, const W: usize> {
    pub every: [u32; N],
    pub phase: [u32; N],
}

impl<const N: usize, const W: usize> Default for Schedule<N, W> {
    fn default() -> Self {
        Schedule {
            every: [1; N],
            phase: [0; N],
        }
    }
}

impl<const N: usize, const W: usize> Schedule<N, W> {
    /// Whether row `row` is due at `tick` (false for an unknown row).
    pub fn is_due(&self, row: usize, tick: u64) -> bool {
        match (self.every.get(row), self.phase.get(row)) {
            (Some(&every), Some(&phase)) => {
                every != 0 && tick.wrapping_add(u64::from(phase)) % u64::from(every) == 0
            }
            _ => false,
        }
    }

    /// The rows due at `tick`.
    pub fn due(&self, tick: u64) -> Mask<W> {
        let mut mask = Mask::NONE;
        for row in 0..N {
            if self.is_due(row, tick) {
                mask.insert(row);
            }
        }
        mask
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_n_sets_exactly_the_first_n_bits_across_words() {
        for n in [0, 1, 63, 64, 65, 127, 128] {
            let m = Mask::<2>::first(n);
            for i in 0..130 {
                assert_eq!(m.contains(i), i < n.min(128), "n = {n}, i = {i}");
            }
        }
    }

    #[test]
    fn out_of_range_indices_change_nothing() {
        let mut m = Mask::<1>::NONE;
        m.insert(64usize);
        m.set(1000usize, true);
        assert!(m.is_empty());
        m.insert_range(62, 5);
        assert_eq!(m.bits, [3 << 62]);
        m.remove(63usize);
        assert_eq!(m.bits, [1 << 62]);
    }

    #[test]
    fn schedules_decimate_with_phases() {
        let s = Schedule::<3, 1> {
            every: [3, 3, 0],
            phase: [0, 1, 0],
        };
        let due: [[bool; 3]; 4] =
            [0, 1, 2, 3].map(|t| [0usize, 1, 2].map(|r| s.due(t).contains(r)));
        // Row 0 at ticks 0 and 3, row 1 where (t + 1) % 3 == 0, row 2 never.
        assert_eq!(
            due,
            [
                [true, false, false],
                [false, false, false],
                [false, true, false],
                [true, false, false]
            ]
        );
        assert!(!s.is_due(7, 0));
    }
}
