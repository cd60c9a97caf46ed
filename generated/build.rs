//! Compiles every spec of `estimator-spec/specs/` into `OUT_DIR` (filled in by the lowering issue).

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
}
