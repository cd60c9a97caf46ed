//! Default absolute plausibility bounds of measurements, for specs that declare none
//! (`bound = …;` in a measurement block): the run gives each measurement its bound through
//! the filter's `bound_<m>` parameter, and the filter rejects a row whose `|y|` is above it
//! (`Reject::OutOfRange`, counted "out of range"; a finite but absurd value such as
//! `1e308` would otherwise pass every check of a filter without gates and turn the state
//! into NaN). The run config's `[bound]` table overrides both (see [`crate::run`]).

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_lets_real_values_through_and_refuses_absurd_ones() {
        for (name, real) in [
            ("gyro", -34.9),
            ("accel", 150.0),
            ("mag", 1.2),
            ("gps_pos_delayed", 6.4e6),
            ("gps_vel", 300.0),
            ("sonar", 1e8),
        ] {
            let b = default_bound(name);
            assert!(real <= b && -real <= b, "{name}: {real} against {b}");
            assert!(1e154 > b, "{name}: {b}");
            assert!((b * b).is_finite(), "{name}: {b}² overflows");
        }
    }
}
