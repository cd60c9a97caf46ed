//! Absolute plausibility bounds of measurements: a row whose value `y` has `|y|` above its
//! measurement's bound is not offered to the filter and is counted "out of range" (a
//! finite but absurd value such as `1e308` would otherwise pass every check, since the
//! shipped specs' gates are infinite, and turn the state into NaN). The run config's
//! `[bound]` table overrides the defaults (see [`crate::run`]). Kept as one small
//! function so it can move into the generated filter.

/// The default bound of a measurement, by its name, in the shipped specs' SI units:
/// - `gyro` 35 rad/s (2000 °/s, the usual MEMS full scale);
/// - `accel` 160 m/s² (16 g, the usual MEMS full scale);
/// - `mag` 10 (the shipped specs model the calibrated field, of norm 1);
/// - `gps_pos` (and `gps_pos_delayed`) 1e7 m (beyond the Earth's radius from the origin);
/// - `gps_vel` (and `gps_vel_delayed`) 1000 m/s (above a civil receiver's 515 m/s limit);
/// - any other measurement [`OTHER_BOUND`].
pub fn default_bound(measurement: &str) -> f64 {
    match measurement.strip_suffix("_delayed").unwrap_or(measurement) {
        "gyro" => 35.0,
        "accel" => 160.0,
        "mag" => 10.0,
        "gps_pos" => 1e7,
        "gps_vel" => 1e3,
        _ => OTHER_BOUND,
    }
}

/// The bound of a measurement the table above does not know: far above anything an SI
/// sensor reads, and far enough below `f64::MAX` that `y²` stays finite.
pub const OTHER_BOUND: f64 = 1e9;

/// Whether a present (not `NaN`) value is within `bound`.
pub fn plausible(y: f64, bound: f64) -> bool {
    y.abs() <= bound
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absurd_values_are_out_of_range_and_real_ones_are_not() {
        assert!(plausible(-34.9, default_bound("gyro")));
        assert!(!plausible(1e308, default_bound("gyro")));
        assert!(!plausible(-1e154, default_bound("accel")));
        assert!(!plausible(f64::INFINITY, default_bound("mag")));
        assert!(plausible(6.4e6, default_bound("gps_pos_delayed")));
        assert!(plausible(1e8, default_bound("sonar")));
        assert!(!plausible(1e10, default_bound("sonar")));
        assert!(plausible(1e300, f64::INFINITY));
    }
}
