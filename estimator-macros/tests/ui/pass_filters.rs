// Both macros' modules compile and run: a predict and a measurement update each.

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

fn main() {
    let mut tank = level::Filter::new();
    tank.predict(1.0, &level::Inputs::default());
    let innovation = tank.update_gauge(2.3).expect("a plausible reading is fused");
    assert!((innovation.nu - 0.2).abs() < 1e-12);
    assert!(tank.state.h() > 2.0 && tank.state.h() < 2.2);
    assert_eq!(tank.update_gauge(f64::NAN), Err(level::Reject::NonFiniteMeasurement));

    let mut cart = cart::Filter::new();
    cart.predict(0.1, &cart::Inputs::default());
    assert!(cart.update_pos(0.5).is_ok());
    assert!(cart.state.p() > 0.0);
    // Through the trait every module implements.
    let by_name: &dyn estimator_core::Filter<Scalar = f64> = &cart;
    assert_eq!(by_name.name(), "cart");
    assert_eq!(by_name.state_index("v"), Some(1));
}
