// Misuse of the macros themselves: no spec, no path, a path that is not a string.

estimator_macros::estimator! {}

estimator_macros::include_estimator!();

estimator_macros::include_estimator!(tracking);

estimator_macros::include_estimator!("a.est", "b.est");

fn main() {}
