//! The macros' error messages, pinned (trybuild): each `tests/ui/fail_*.rs` must fail to
//! compile with exactly its `.stderr`. (Expansions that compile and run: `tests/expand.rs`;
//! with no `pass` case, trybuild only `cargo check`s its project.)
//! Re-pin after an intended wording change with `TRYBUILD=overwrite cargo test -p
//! estimator-macros --test ui`, then read the new `.stderr` files.

#[test]
fn ui() {
    // trybuild builds the cases as a crate of its own under `target/`: the spec paths of
    // `include_estimator!` are relative to this crate's root all the same.
    std::env::set_var("ESTIMATOR_MACROS_BASE_DIR", env!("CARGO_MANIFEST_DIR"));
    let cases = trybuild::TestCases::new();
    cases.compile_fail("tests/ui/fail_*.rs");
}
