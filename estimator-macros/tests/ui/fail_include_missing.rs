// A spec file that does not exist.

estimator_macros::include_estimator!("tests/ui/specs/missing.est");

fn main() {}
