//! The dense reference EKF: textbook matrix algebra over nalgebra, with Jacobians taken by
//! dual numbers over the spec's own evaluator, independent of the symbolic derivatives.
