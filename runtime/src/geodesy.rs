//! GPS fixes to the navigation frame (the report's §2.1.5.1, MODEL.md): geodetic
//! latitude, longitude and height on the WGS-84 ellipsoid to Earth-centred Earth-fixed
//! (ECEF) coordinates, then to local NED about a fixed origin (the first fix):
//! `r_ned = C_ecef→ned (r_ecef − r0_ecef)`, with the rotation of the origin's latitude and
//! longitude held constant. Exact for any distance (no flat-Earth approximation); the
//! down axis is the origin's ellipsoid normal (the rotation takes the geodetic latitude,
//! not the geocentric one: the report's "geoid effect", angles that are not the
//! geocentric latitude and longitude of the take-off point), so a point 1 km away on the
//! ellipsoid is about 8 cm "down" (the Earth's curvature).

use crate::math::V3;

/// WGS-84 semi-major axis [m].
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// First eccentricity squared, `e² = f (2 − f)`.
pub fn wgs84_e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// A geodetic position: latitude and longitude [rad], height above the ellipsoid [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geodetic {
    pub lat: f64,
    pub lon: f64,
    pub h: f64,
}

impl Geodetic {
    /// From degrees and metres.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, h: f64) -> Self {
        Geodetic {
            lat: lat_deg.to_radians(),
            lon: lon_deg.to_radians(),
            h,
        }
    }

    /// Whether the latitude is within ±90°, the longitude within ±180° and everything
    /// finite (a receiver without a fix logs zeros or garbage).
    pub fn is_plausible(&self) -> bool {
        let half_pi = std::f64::consts::FRAC_PI_2 + 1e-12;
        let pi = std::f64::consts::PI + 1e-12;
        self.lat.abs() <= half_pi
            && self.lon.abs() <= pi
            && self.h.is_finite()
            && self.h.abs() < 1e6
    }
}

/// ECEF coordinates [m] of a geodetic position: with the prime-vertical radius
/// `N = a / √(1 − e² sin²φ)`, `x = (N + h) cos φ cos λ`, `y = (N + h) cos φ sin λ`,
/// `z = (N (1 − e²) + h) sin φ`.
pub fn to_ecef(p: Geodetic) -> V3 {
    let e2 = wgs84_e2();
    let (sl, cl) = p.lat.sin_cos();
    let (so, co) = p.lon.sin_cos();
    let n = WGS84_A / (1.0 - e2 * sl * sl).sqrt();
    [
        (n + p.h) * cl * co,
        (n + p.h) * cl * so,
        (n * (1.0 - e2) + p.h) * sl,
    ]
}

/// Local NED about a fixed origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalNed {
    origin: V3,
    /// Rows: the north, east and down unit vectors in ECEF.
    rot: [V3; 3],
}

impl LocalNed {
    /// The frame whose origin is `origin` (its north, east and down axes there).
    pub fn new(origin: Geodetic) -> Self {
        let (sl, cl) = origin.lat.sin_cos();
        let (so, co) = origin.lon.sin_cos();
        LocalNed {
            origin: to_ecef(origin),
            rot: [
                [-sl * co, -sl * so, cl],
                [-so, co, 0.0],
                [-cl * co, -cl * so, -sl],
            ],
        }
    }

    /// The NED coordinates [m] of an ECEF point.
    pub fn from_ecef(&self, p: V3) -> V3 {
        let d = [
            p[0] - self.origin[0],
            p[1] - self.origin[1],
            p[2] - self.origin[2],
        ];
        self.rot
            .map(|axis| axis[0] * d[0] + axis[1] * d[1] + axis[2] * d[2])
    }

    /// The NED coordinates [m] of a geodetic position.
    pub fn from_geodetic(&self, p: Geodetic) -> V3 {
        self.from_ecef(to_ecef(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: V3, b: V3, tol: f64) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn ecef_of_hand_checked_points() {
        let b = WGS84_A * (1.0 - WGS84_F); // semi-minor axis, 6 356 752.314 m
                                           // (point, ECEF, tolerance): the equator and the pole follow from the ellipse;
                                           // 45°N 45°E on the ellipsoid by hand: N = a/√(1 − e²/2) = 6 388 838.29 m,
                                           // x = y = N/2, z = N (1 − e²)/√2.
        let cases: &[(Geodetic, V3, f64)] = &[
            (
                Geodetic::from_degrees(0.0, 0.0, 0.0),
                [WGS84_A, 0.0, 0.0],
                1e-6,
            ),
            (
                Geodetic::from_degrees(0.0, 90.0, 10.0),
                [0.0, WGS84_A + 10.0, 0.0],
                1e-6,
            ),
            (Geodetic::from_degrees(90.0, 0.0, 0.0), [0.0, 0.0, b], 1e-6),
            (
                Geodetic::from_degrees(-90.0, 0.0, 100.0),
                [0.0, 0.0, -b - 100.0],
                1e-6,
            ),
            (
                Geodetic::from_degrees(45.0, 45.0, 0.0),
                [3_194_419.145, 3_194_419.145, 4_487_348.409],
                1e-3,
            ),
        ];
        for (p, want, tol) in cases {
            let got = to_ecef(*p);
            assert!(close(got, *want, *tol), "{p:?}: {got:?}, expected {want:?}");
        }
    }

    #[test]
    fn ned_about_an_origin_matches_the_radii_of_curvature() {
        // At Toulouse (the report's site), on the ellipsoid: 1 km along the meridian is Δφ = 1000/M with the
        // meridian radius M = a(1 − e²)/(1 − e² sin²φ)^{3/2}; 1 km along the parallel is
        // Δλ = 1000/(N cos φ). Either lands 1000 m north (east) and, the Earth curving
        // away, s²/(2R) ≈ 8 cm down; the parallel, a small circle of radius N cos φ,
        // also bends s²/(2 N cos φ) towards the Earth's axis, of which sin φ is north:
        // s² tan φ/(2N) ≈ 7.5 cm. 100 m up is −100 m down exactly.
        let o = Geodetic::from_degrees(43.6045, 1.4440, 0.0);
        let e2 = wgs84_e2();
        let s2 = (1.0 - e2 * o.lat.sin().powi(2)).sqrt();
        let m = WGS84_A * (1.0 - e2) / s2.powi(3);
        let n = WGS84_A / s2;
        let ned = LocalNed::new(o);
        let north = Geodetic {
            lat: o.lat + 1000.0 / m,
            ..o
        };
        let east = Geodetic {
            lon: o.lon + 1000.0 / (n * o.lat.cos()),
            ..o
        };
        let up = Geodetic {
            h: o.h + 100.0,
            ..o
        };
        // (point, NED, tolerance): the second-order terms of an arc of 1 km are below
        // 1 mm horizontally; the drop s²/(2R) is within 1 mm of the exact chord's.
        let cases: &[(Geodetic, V3, f64)] = &[
            (o, [0.0, 0.0, 0.0], 1e-6),
            (north, [1000.0, 0.0, 1e6 / (2.0 * m)], 2e-3),
            (
                east,
                [1e6 * o.lat.tan() / (2.0 * n), 1000.0, 1e6 / (2.0 * n)],
                2e-3,
            ),
            (up, [0.0, 0.0, -100.0], 1e-6),
        ];
        for (p, want, tol) in cases {
            let got = ned.from_geodetic(*p);
            assert!(close(got, *want, *tol), "{p:?}: {got:?}, expected {want:?}");
        }
    }

    #[test]
    fn implausible_fixes_are_recognised() {
        assert!(Geodetic::from_degrees(47.4, 8.5, 488.0).is_plausible());
        for p in [
            Geodetic::from_degrees(91.0, 0.0, 0.0),
            Geodetic::from_degrees(0.0, 181.0, 0.0),
            Geodetic::from_degrees(f64::NAN, 0.0, 0.0),
            Geodetic::from_degrees(0.0, 0.0, f64::INFINITY),
            Geodetic::from_degrees(0.0, 0.0, 2e6),
        ] {
            assert!(!p.is_plausible(), "{p:?}");
        }
    }
}
