// A spec file with errors: each is reported at the path, with its place in the file.

estimator_macros::include_estimator!("tests/ui/specs/broken.est");

fn main() {}
