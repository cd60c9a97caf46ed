//! The generated fusion schedule and row masks (issue 4, item 2), on the tracking filter:
//! the report's test 9 fuses one accelerometer axis per 40 ms tick, each axis every third
//! tick; `Schedule::due` must say exactly that, and a row switched off in `Filter::rows` is
//! skipped by the vector update as `Disabled` while the others are fused.

use generated::f64::tracking::{Filter, Inputs, Reject, Row, RowMask, Schedule, ALL_ROWS, N_ROWS};

#[test]
fn one_accelerometer_axis_per_tick() {
    let mut schedule = Schedule::default();
    for (k, row) in [Row::AccelX, Row::AccelY, Row::AccelZ]
        .into_iter()
        .enumerate()
    {
        schedule.every[row.index()] = 3;
        schedule.phase[row.index()] = k as u32;
    }
    // (t + phase) % 3 == 0: x at ticks 0, 3, …; z (phase 2) at 1, 4, …; y (phase 1) at 2, 5, ….
    let expected = [
        (0, Row::AccelX),
        (1, Row::AccelZ),
        (2, Row::AccelY),
        (3, Row::AccelX),
        (4, Row::AccelZ),
        (5, Row::AccelY),
    ];
    for (tick, axis) in expected {
        let due = schedule.due(tick);
        for row in [Row::AccelX, Row::AccelY, Row::AccelZ] {
            assert_eq!(due.contains(row), row == axis, "tick {tick}, {row:?}");
        }
        // Every other row keeps the default: due at every tick.
        for row in Row::ALL
            .iter()
            .filter(|r| !matches!(r, Row::AccelX | Row::AccelY | Row::AccelZ))
        {
            assert!(due.contains(*row), "tick {tick}: {row:?} should be due");
        }
    }
}

#[test]
fn never_and_all() {
    let mut schedule = Schedule::default();
    schedule.every[Row::MagZ.index()] = 0;
    for tick in 0..10 {
        assert!(!schedule.due(tick).contains(Row::MagZ));
    }
    let all = ALL_ROWS;
    assert!(Row::ALL.iter().all(|&r| all.contains(r)));
    assert!(Row::ALL.iter().all(|&r| !RowMask::NONE.contains(r)));
    assert_eq!(Row::ALL.len(), N_ROWS);
}

#[test]
fn vector_update_skips_disabled_rows() {
    let mut on = Filter::new();
    on.predict(0.04, &Inputs::default());
    let mut off = on;
    off.rows.remove(Row::GyroY);
    let y = [0.01, -0.02, 0.03];
    let got = off.update_gyro(y);
    assert!(got[0].is_ok() && got[2].is_ok(), "{got:?}");
    assert_eq!(got[1], Err(Reject::Disabled));
    // Equal to fusing x then z alone.
    let mut want = on;
    want.update_gyro_x(y[0]).expect("fused");
    want.update_gyro_z(y[2]).expect("fused");
    assert_eq!(off.state, want.state);
    assert_eq!(off.cov, want.cov);
    // And with every row on, the vector update is the three rows in order.
    let mut rows = on;
    rows.update_gyro_x(y[0]).expect("fused");
    rows.update_gyro_y(y[1]).expect("fused");
    rows.update_gyro_z(y[2]).expect("fused");
    let mut vector = on;
    assert!(vector.update_gyro(y).iter().all(Result::is_ok));
    assert_eq!(vector.state, rows.state);
    assert_eq!(vector.cov, rows.cov);
}
