//! Operation counts of emitted programs.
//!
//! Each [`crate::sym::cse::Instr`] is exactly one operation, so a program's count is the
//! tally of its instructions by kind; an emitter that writes one statement per
//! instruction writes exactly these operations.

use std::fmt;
use std::ops::{Add, AddAssign};

/// Operation counts by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct OpCount {
    /// Additions and subtractions.
    pub add: usize,
    pub mul: usize,
    pub div: usize,
    pub neg: usize,
    pub sqrt: usize,
    /// `sin`, `cos`, `tan`.
    pub trig: usize,
    /// `exp`, `ln`.
    pub explog: usize,
}

impl OpCount {
    /// All operations together.
    pub fn total(&self) -> usize {
        self.add + self.mul + self.div + self.neg + self.sqrt + self.trig + self.explog
    }
}

impl Add for OpCount {
    type Output = OpCount;

    fn add(mut self, rhs: OpCount) -> OpCount {
        self += rhs;
        self
    }
}

impl AddAssign for OpCount {
    fn add_assign(&mut self, rhs: OpCount) {
        self.add += rhs.add;
        self.mul += rhs.mul;
        self.div += rhs.div;
        self.neg += rhs.neg;
        self.sqrt += rhs.sqrt;
        self.trig += rhs.trig;
        self.explog += rhs.explog;
    }
}

impl fmt::Display for OpCount {
    /// `"12 mul, 14 add, 1 div"`: non-zero kinds in the order mul, add, div, neg, sqrt,
    /// trig, explog; `"0 ops"` when there are none.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = [
            (self.mul, "mul"),
            (self.add, "add"),
            (self.div, "div"),
            (self.neg, "neg"),
            (self.sqrt, "sqrt"),
            (self.trig, "trig"),
            (self.explog, "explog"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, name)| format!("{n} {name}"))
        .collect();
        if parts.is_empty() {
            f.write_str("0 ops")
        } else {
            f.write_str(&parts.join(", "))
        }
    }
}
