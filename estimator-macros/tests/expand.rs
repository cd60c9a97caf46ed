//! The expansions compile and run in a crate that uses them as any user's crate does
//! (depending on `estimator-macros` and `estimator-core`): a predict and a measurement
//! update through each macro's module, and the spec file recorded in the test's dep-info,
//! so cargo rebuilds the crate when the file changes.
//!
//! (A normal test rather than a trybuild `pass` case: one `pass` case makes trybuild
//! `cargo build` its whole project instead of `cargo check`ing it, which nearly doubles
//! the cold cost of the UI tests for no more coverage than this.)

estimator_macros::estimator! {
    //! A tank's level, measured by a gauge.
    estimator level;
    period dt = 1.0;
    state h: scalar { init = 2.0; noise variance = 1e-4; } // a random walk
    /// The gauge reads the level plus an offset.
    param offset: scalar = 0.1;
    measurement gauge: scalar { model = h + offset; variance = 0.04; gate = 9; }
}

estimator_macros::include_estimator!("tests/ui/specs/cart.est");

#[test]
fn the_inline_module_predicts_and_updates() {
    let mut tank = level::Filter::new();
    tank.predict(1.0, &level::Inputs::default());
    let innovation = tank
        .update_gauge(2.3)
        .expect("a plausible reading is fused");
    assert!((innovation.nu - 0.2).abs() < 1e-12);
    assert!(tank.state.h() > 2.0 && tank.state.h() < 2.2);
    assert_eq!(
        tank.update_gauge(f64::NAN),
        Err(level::Reject::NonFiniteMeasurement)
    );
}

#[test]
fn the_included_module_predicts_and_updates() {
    let mut cart = cart::Filter::new();
    cart.predict(0.1, &cart::Inputs::default());
    assert!(cart.update_pos(0.5).is_ok());
    assert!(cart.state.p() > 0.0);
    // Through the trait every module implements.
    let by_name: &dyn estimator_core::Filter<Scalar = f64> = &cart;
    assert_eq!(by_name.name(), "cart");
    assert_eq!(by_name.state_index("v"), Some(1));
}

#[test]
fn the_spec_file_is_a_dependency_of_the_crate() {
    // rustc writes the dep-info beside the test binary (`target/…/deps/expand-<hash>.d`).
    let exe = std::env::current_exe().expect("the test binary's path");
    let dep_info = exe.with_extension("d");
    let text = std::fs::read_to_string(&dep_info)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dep_info.display()));
    let spec = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ui/specs/cart.est");
    assert!(
        text.contains(&*spec.to_string_lossy()),
        "{} does not list {}",
        dep_info.display(),
        spec.display()
    );
}
