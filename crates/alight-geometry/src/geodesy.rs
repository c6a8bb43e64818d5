//! The WGS84 ellipsoid: geodetic coordinates, earth-centred earth-fixed (ECEF) coordinates and
//! the local north-east-down frame at a point, as flight simulators and autopilots place an
//! aircraft on the earth.

use nalgebra::{Rotation3, Vector3};

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// First eccentricity squared of WGS84.
fn e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// A point on or above the ellipsoid: geodetic latitude and longitude in radians, height above
/// the ellipsoid in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geodetic {
    /// Latitude, radians (north positive).
    pub lat: f64,
    /// Longitude, radians (east positive).
    pub lon: f64,
    /// Height above the ellipsoid, metres.
    pub height_m: f64,
}

impl Geodetic {
    /// A point from degrees and metres.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, height_m: f64) -> Geodetic {
        Geodetic {
            lat: lat_deg.to_radians(),
            lon: lon_deg.to_radians(),
            height_m,
        }
    }

    /// Its ECEF position, metres.
    pub fn to_ecef(&self) -> Vector3<f64> {
        let (sl, cl) = self.lat.sin_cos();
        let (so, co) = self.lon.sin_cos();
        let n = WGS84_A / (1.0 - e2() * sl * sl).sqrt();
        Vector3::new(
            (n + self.height_m) * cl * co,
            (n + self.height_m) * cl * so,
            (n * (1.0 - e2()) + self.height_m) * sl,
        )
    }

    /// The point at an ECEF position (metres), by fixed-point iteration on the latitude, which
    /// converges to below a micrometre in a few rounds anywhere an aircraft flies.
    pub fn from_ecef(p: &Vector3<f64>) -> Geodetic {
        let lon = p.y.atan2(p.x);
        let r = p.x.hypot(p.y);
        let mut lat = p.z.atan2(r * (1.0 - e2()));
        let mut height_m = 0.0;
        for _ in 0..8 {
            let sl = lat.sin();
            let n = WGS84_A / (1.0 - e2() * sl * sl).sqrt();
            height_m = r / lat.cos() - n;
            lat = p.z.atan2(r * (1.0 - e2() * n / (n + height_m)));
        }
        Geodetic { lat, lon, height_m }
    }

    /// The rotation from this point's local NED frame to ECEF: its columns are north, east and
    /// down in ECEF coordinates.
    pub fn ecef_from_ned(&self) -> Rotation3<f64> {
        let (sl, cl) = self.lat.sin_cos();
        let (so, co) = self.lon.sin_cos();
        let north = Vector3::new(-sl * co, -sl * so, cl);
        let east = Vector3::new(-so, co, 0.0);
        let down = Vector3::new(-cl * co, -cl * so, -sl);
        Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[north, east, down]))
    }
}

/// A local level frame fixed at one point (a runway's threshold, a take-off point): x along a
/// given true bearing, y to its right, z down, the plane tangent to the ellipsoid there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentFrame {
    /// Its origin.
    pub origin: Geodetic,
    /// True bearing of its x axis, radians clockwise from north.
    pub bearing: f64,
    origin_ecef: Vector3<f64>,
    ecef_from_local: Rotation3<f64>,
}

impl TangentFrame {
    /// The frame at `origin` with x along `bearing` (radians from true north).
    pub fn new(origin: Geodetic, bearing: f64) -> TangentFrame {
        let ned_from_local = Rotation3::from_axis_angle(&Vector3::z_axis(), bearing);
        TangentFrame {
            origin,
            bearing,
            origin_ecef: origin.to_ecef(),
            ecef_from_local: origin.ecef_from_ned() * ned_from_local,
        }
    }

    /// The frame at `origin` with x toward `toward` (the bearing of the horizontal part of the
    /// chord between them).
    pub fn toward(origin: Geodetic, toward: &Geodetic) -> TangentFrame {
        let d = origin.ecef_from_ned().inverse() * (toward.to_ecef() - origin.to_ecef());
        TangentFrame::new(origin, d.y.atan2(d.x))
    }

    /// The rotation from this frame to ECEF.
    pub fn ecef_from_local(&self) -> Rotation3<f64> {
        self.ecef_from_local
    }

    /// A point of this frame (metres) in ECEF.
    pub fn to_ecef(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.origin_ecef + self.ecef_from_local * p
    }

    /// An ECEF point in this frame, metres.
    pub fn from_ecef(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.ecef_from_local.inverse() * (p - self.origin_ecef)
    }

    /// The rotation from this frame to the local NED frame at `at` (the two differ by the
    /// bearing and by the earth's curvature between their origins).
    pub fn ned_at_from_local(&self, at: &Geodetic) -> Rotation3<f64> {
        at.ecef_from_ned().inverse() * self.ecef_from_local
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ecef_round_trips_to_a_micrometre() {
        for &(lat, lon, h) in &[
            (21.325, -157.907, 3.3),
            (64.13, -21.94, 1500.0),
            (-33.9, 151.2, -30.0),
            (0.0, 0.0, 0.0),
            (89.0, 10.0, 100.0),
        ] {
            let g = Geodetic::from_degrees(lat, lon, h);
            let back = Geodetic::from_ecef(&g.to_ecef());
            assert!((back.lat - g.lat).abs() < 1e-12, "{lat}");
            assert!((back.lon - g.lon).abs() < 1e-12, "{lon}");
            assert!((back.height_m - g.height_m).abs() < 1e-6, "{h}");
        }
    }

    #[test]
    fn known_ecef_points() {
        // the equator at the prime meridian is one semi-major axis out; a pole is the
        // semi-minor axis b = a (1 - f)
        let p = Geodetic::from_degrees(0.0, 0.0, 0.0).to_ecef();
        assert!((p - Vector3::new(WGS84_A, 0.0, 0.0)).norm() < 1e-9);
        let p = Geodetic::from_degrees(90.0, 0.0, 0.0).to_ecef();
        assert!((p.z - WGS84_A * (1.0 - WGS84_F)).abs() < 1e-6);
        assert!((p.z - 6_356_752.314_245).abs() < 1e-3);
    }

    #[test]
    fn one_minute_of_latitude_is_about_a_nautical_mile_north() {
        // the meridian's radius of curvature at 45 deg, M = a (1 - e2) / (1 - e2 sin^2)^1.5,
        // makes a minute of arc M pi / 10800 long (1852.2 m)
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let m = WGS84_A * (1.0 - e2) / (1.0 - e2 * 0.5).powf(1.5);
        let arc = m * std::f64::consts::PI / 10800.0;
        let o = Geodetic::from_degrees(45.0, 0.0, 0.0);
        let f = TangentFrame::new(o, 0.0);
        let p = f.from_ecef(&Geodetic::from_degrees(45.0 + 1.0 / 60.0, 0.0, 0.0).to_ecef());
        assert!((p.x - arc).abs() < 0.01, "{p} {arc}");
        assert!(p.y.abs() < 1e-6);
        // the ellipsoid falls away below the tangent plane by d^2 / 2M
        assert!((p.z - arc * arc / (2.0 * m)).abs() < 0.001, "{p}");
    }

    #[test]
    fn a_frame_along_a_bearing_points_its_x_axis_there() {
        let o = Geodetic::from_degrees(21.325, -157.907, 3.0);
        let west = TangentFrame::new(o, 270f64.to_radians());
        let g = Geodetic::from_ecef(&west.to_ecef(&Vector3::new(1000.0, 0.0, 0.0)));
        assert!(g.lon < o.lon && (g.lat - o.lat).abs() < 1e-6);
        let back = TangentFrame::toward(o, &g);
        assert!(
            (back.bearing - (-90f64).to_radians()).abs() < 1e-6,
            "{}",
            back.bearing
        );
        // at the origin the frame's level is the NED level turned by the bearing
        let r = west.ned_at_from_local(&o);
        assert!((r * Vector3::x() - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
    }
}
