//! [`Ring`]: the fixed-capacity buffer of a fusion horizon, for measurements that arrive
//! late (a GPS fix 0.2 s old). No allocation, no panicking path, capacity a const generic.
//!
//! A delayed measurement is fused against the state of its own time and the estimate is
//! brought back to the present by re-predicting what came after it: keep the last few
//! filter snapshots and the samples fused since the oldest of them; when a sample of time
//! `t − d` arrives at `t`, restore the newest snapshot not later than `t − d`, fuse again
//! the samples up to `t − d`, the late one, then the rest. The result is exactly the
//! filter that had received every sample at its own time (the run loop of
//! `estimator-runtime` does this; the example below is the same on a microcontroller).
//!
//! **When full**, [`Ring::push`] reuses the oldest entry's slot: the ring keeps the newest
//! `N` entries and forgets the oldest, so the horizon shrinks to what fits. A measurement
//! older than the oldest snapshot can no longer be fused at its time; the caller decides
//! (the runtime counts it `late` and does not fuse it). With `N = 0` nothing is stored.
//!
//! Slots are initialised once ([`Ring::new`] clones a value into each) and reused, so a
//! slot holding buffers (a runtime snapshot's vectors) never reallocates.
//!
//! ```
//! use estimator_core::horizon::Ring;
//!
//! estimator_macros::estimator! {
//!     estimator cart;
//!     period dt = 0.1;
//!     state p: scalar { init_var = 1.0; }
//!     state v: scalar { init_var = 1.0; noise density = 0.1; }
//!     process { p = p + dt * v; }
//!     measurement pos: scalar { model = p; variance = 0.01; }
//! }
//!
//! /// The filter now, and a snapshot of it before each of the last 8 ticks.
//! struct Horizon {
//!     now: cart::Filter,
//!     snaps: Ring<(u32, cart::Filter), 8>,
//! }
//!
//! impl Horizon {
//!     fn tick(&mut self, k: u32) {
//!         if let Some(slot) = self.snaps.push() {
//!             *slot = (k, self.now);
//!         }
//!         self.now.predict(0.1, &cart::Inputs::default());
//!     }
//!
//!     /// A position of tick `k` arriving at tick `now`: back to the snapshot before tick
//!     /// `k`, re-predicted to `now` with the position fused at `k`. `false`: older than
//!     /// the horizon, not fused.
//!     fn late(&mut self, k: u32, y: f64, now: u32) -> bool {
//!         let Some(i) = self.snaps.rposition(|s| s.0 <= k) else { return false };
//!         let Some(&(k0, f)) = self.snaps.get(i) else { return false };
//!         self.now = f;
//!         self.snaps.truncate(i); // re-taken as the ticks are predicted again
//!         for tick in k0..=now {
//!             self.tick(tick);
//!             if tick == k {
//!                 let _ = self.now.update_pos(y);
//!             }
//!         }
//!         true
//!     }
//! }
//!
//! let mut late = Horizon { now: cart::Filter::new(), snaps: Ring::new((0, cart::Filter::new())) };
//! let mut in_time = cart::Filter::new();
//! for k in 0..20 {
//!     late.tick(k);
//!     in_time.predict(0.1, &cart::Inputs::default());
//!     if k == 15 {
//!         let _ = in_time.update_pos(0.5); // measured at tick 15 ...
//!     }
//! }
//! assert!(late.late(15, 0.5, 19)); // ... arrives at tick 19: the same filter
//! assert_eq!(late.now, in_time);
//! assert!(!late.late(3, 0.5, 19)); // tick 3 is beyond the 8 snapshots kept
//! ```

/// The newest `N` entries of a sequence, oldest first (see the module documentation).
#[derive(Clone, Debug)]
pub struct Ring<T, const N: usize> {
    slots: [T; N],
    /// The slot of the oldest entry.
    start: usize,
    len: usize,
}

impl<T: Clone, const N: usize> Ring<T, N> {
    /// An empty ring whose `N` slots are clones of `fill` (reused by [`Ring::push`]).
    pub fn new(fill: T) -> Self {
        Ring {
            slots: core::array::from_fn(|_| fill.clone()),
            start: 0,
            len: 0,
        }
    }
}

impl<T, const N: usize> Ring<T, N> {
    /// `N`.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// The number of entries held.
    pub const fn len(&self) -> usize {
        self.len
    }

    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether the next [`Ring::push`] forgets the oldest entry.
    pub const fn is_full(&self) -> bool {
        self.len == N
    }

    /// The slot of entry `i` (0 the oldest), `None` when `i ≥ len`.
    fn slot(&self, i: usize) -> Option<usize> {
        if i < self.len {
            (self.start + i).checked_rem(N)
        } else {
            None
        }
    }

    /// Appends an entry and returns its slot to fill in: a free slot, or when the ring is
    /// full the oldest entry's (that entry is forgotten; its old value is still in the
    /// slot, to be overwritten or reused). `None` only when `N = 0`.
    pub fn push(&mut self) -> Option<&mut T> {
        let k = if self.len == N {
            let k = self.start;
            self.start = (self.start + 1).checked_rem(N)?;
            k
        } else {
            self.len += 1;
            self.slot(self.len - 1)?
        };
        self.slots.get_mut(k)
    }

    /// Appends `value` (see [`Ring::push`]); `false` when `N = 0` (nothing stored).
    pub fn push_value(&mut self, value: T) -> bool {
        match self.push() {
            Some(slot) => {
                *slot = value;
                true
            }
            None => false,
        }
    }

    /// Entry `i`, 0 the oldest.
    pub fn get(&self, i: usize) -> Option<&T> {
        self.slot(i).and_then(|k| self.slots.get(k))
    }

    /// Entry `i`, 0 the oldest, to change in place.
    pub fn get_mut(&mut self, i: usize) -> Option<&mut T> {
        self.slot(i).and_then(|k| self.slots.get_mut(k))
    }

    /// The newest entry.
    pub fn newest(&self) -> Option<&T> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// The oldest entry.
    pub fn oldest(&self) -> Option<&T> {
        self.get(0)
    }

    /// Keeps the oldest `len` entries (no change when `len ≥ self.len()`); the slots of
    /// the others are reused by later pushes.
    pub fn truncate(&mut self, len: usize) {
        self.len = self.len.min(len);
    }

    /// Forgets the oldest `n` entries (all of them when `n ≥ len`).
    pub fn drop_oldest(&mut self, n: usize) {
        let n = n.min(self.len);
        self.start = (self.start + n).checked_rem(N).unwrap_or(0);
        self.len -= n;
    }

    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.len = 0;
        self.start = 0;
    }

    /// The entries, oldest first.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = &T> + '_ {
        (0..self.len).filter_map(move |i| self.get(i))
    }

    /// The index (0 the oldest) of the newest entry for which `pred` holds.
    pub fn rposition(&self, mut pred: impl FnMut(&T) -> bool) -> Option<usize> {
        (0..self.len)
            .rev()
            .find(|&i| self.get(i).is_some_and(&mut pred))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The entries of a ring of integers, oldest first.
    fn entries<const N: usize>(r: &Ring<u32, N>) -> ([u32; 8], usize) {
        let mut out = [0; 8];
        for (o, v) in out.iter_mut().zip(r.iter()) {
            *o = *v;
        }
        (out, r.len())
    }

    #[test]
    fn push_keeps_the_newest_n_and_forgets_the_oldest() {
        let mut r: Ring<u32, 3> = Ring::new(0);
        assert!(r.is_empty() && r.capacity() == 3 && r.newest().is_none());
        for v in 1..=5 {
            assert!(r.push_value(v));
        }
        assert!(r.is_full());
        assert_eq!(entries(&r), ([3, 4, 5, 0, 0, 0, 0, 0], 3));
        assert_eq!(
            (r.oldest(), r.newest(), r.get(3)),
            (Some(&3), Some(&5), None)
        );
        // A full ring's push hands back the oldest slot, its old value still there.
        assert_eq!(r.push().copied(), Some(3));
    }

    #[test]
    fn truncate_drop_and_search_work_across_the_wrap() {
        let mut r: Ring<u32, 4> = Ring::new(0);
        for v in 10..16 {
            r.push_value(v);
        }
        assert_eq!(entries(&r).0[..4], [12, 13, 14, 15]);
        assert_eq!(r.rposition(|&v| v <= 13), Some(1));
        assert_eq!(r.rposition(|&v| v > 100), None);
        r.truncate(2);
        r.push_value(20);
        assert_eq!(entries(&r), ([12, 13, 20, 0, 0, 0, 0, 0], 3));
        r.drop_oldest(1);
        assert_eq!(entries(&r), ([13, 20, 0, 0, 0, 0, 0, 0], 2));
        if let Some(v) = r.get_mut(1) {
            *v = 21;
        }
        assert_eq!(r.iter().rev().copied().next(), Some(21));
        r.drop_oldest(10);
        assert!(r.is_empty());
        r.push_value(1);
        r.clear();
        assert_eq!(entries(&r).1, 0);
    }

    #[test]
    fn a_ring_of_capacity_zero_stores_nothing_and_never_panics() {
        let mut r: Ring<u32, 0> = Ring::new(0);
        assert!(!r.push_value(1));
        assert!(r.push().is_none());
        assert!(r.get(0).is_none() && r.newest().is_none() && r.is_full());
        r.drop_oldest(3);
        r.truncate(1);
        assert_eq!(r.iter().count(), 0);
    }
}
