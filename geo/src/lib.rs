//! The constants and the geodesy the daemon, its simulator and the MAVLink links share, declared
//! once: standard gravity, the WGS-84 ellipsoid, and [`GeoOrigin`], the geodetic position of a
//! local NED frame's origin with the conversions between the two on the tangent plane there.
//!
//! Pure: no I/O, no clock, no globals beyond the constants.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `lib.rs` | [`G0_MPS2`], [`WGS84_A_M`], [`WGS84_E2`] and [`GeoOrigin`] with its NED <-> geodetic conversions |

use nalgebra::Vector3;

/// Standard gravity g0 [m/s^2]: the conventional value of the 3rd CGPM (1901), exact by
/// definition, also in ISO 80000-3. The ISA's hydrostatic equation and MAVLink's mG units use
/// it.
pub const G0_MPS2: f64 = 9.80665;

/// WGS-84 semi-major axis a [m] (NIMA TR8350.2, defining parameter).
pub const WGS84_A_M: f64 = 6_378_137.0;

/// WGS-84 first eccentricity squared e^2 [-] (NIMA TR8350.2, derived from a and 1/f).
pub const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// Where local NED (0, 0, 0) sits on the Earth (the simulator's home, the daemon's origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoOrigin {
    /// Latitude [deg].
    pub lat_deg: f64,
    /// Longitude [deg].
    pub lon_deg: f64,
    /// Altitude above mean sea level [m] (NED down = 0 there).
    pub alt_m: f64,
}

impl Default for GeoOrigin {
    /// PX4 SITL's default home (PX4_HOME_LAT/LON/ALT: Zurich, 47.397742 N, 8.545594 E, 488 m).
    fn default() -> Self {
        Self {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_m: 488.0,
        }
    }
}

impl GeoOrigin {
    /// Meridian and prime-vertical radii of curvature at the origin's latitude [m]
    /// (`M = a (1 - e^2) / W^3`, `N = a / W`, `W = sqrt(1 - e^2 sin^2 lat)`).
    pub fn radii_m(&self) -> (f64, f64) {
        let s2 = self.lat_deg.to_radians().sin().powi(2);
        let w = (1.0 - WGS84_E2 * s2).sqrt();
        (WGS84_A_M * (1.0 - WGS84_E2) / (w * w * w), WGS84_A_M / w)
    }

    /// Latitude, longitude [deg] and altitude MSL [m] to local NED [m], on the tangent plane at
    /// the origin with the WGS-84 radii of curvature there (good to centimetres within a few
    /// kilometres of the origin, the scale of a mission around PX4 SITL's home).
    pub fn to_ned(&self, lat_deg: f64, lon_deg: f64, alt_msl_m: f64) -> Vector3<f64> {
        let (r_m, r_n) = self.radii_m();
        let cos_lat0 = self.lat_deg.to_radians().cos();
        Vector3::new(
            (lat_deg - self.lat_deg).to_radians() * r_m,
            (lon_deg - self.lon_deg).to_radians() * r_n * cos_lat0,
            self.alt_m - alt_msl_m,
        )
    }

    /// Local NED [m] to latitude, longitude [deg] and altitude MSL [m]: the inverse of
    /// [`to_ned`](Self::to_ned) (to rounding).
    pub fn to_geodetic(&self, pos_ned_m: &Vector3<f64>) -> (f64, f64, f64) {
        let (r_m, r_n) = self.radii_m();
        let cos_lat0 = self.lat_deg.to_radians().cos();
        (
            self.lat_deg + (pos_ned_m.x / r_m).to_degrees(),
            self.lon_deg + (pos_ned_m.y / (r_n * cos_lat0)).to_degrees(),
            self.alt_m - pos_ned_m.z,
        )
    }

    /// MAVLink's integer form (degrees * 1e7) and altitude MSL [m] to local NED [m].
    pub fn e7_to_ned(&self, lat_e7: i32, lon_e7: i32, alt_msl_m: f64) -> Vector3<f64> {
        self.to_ned(lat_e7 as f64 * 1e-7, lon_e7 as f64 * 1e-7, alt_msl_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_km_at_45_degrees_uses_the_tabulated_wgs84_radii() {
        // WGS-84 radii of curvature at 45 deg (tabulated): meridian M = 6 367 381.8 m,
        // prime vertical N = 6 388 838.3 m.
        let h = GeoOrigin {
            lat_deg: 45.0,
            lon_deg: 0.0,
            alt_m: 100.0,
        };
        let (lat, lon, alt) = h.to_geodetic(&Vector3::new(1000.0, 1000.0, -50.0));
        let want_lat = 45.0 + (1000.0f64 / 6_367_381.8).to_degrees();
        let want_lon = (1000.0f64 / (6_388_838.3 * 45f64.to_radians().cos())).to_degrees();
        assert!((lat - want_lat).abs() < 1e-9, "{lat} vs {want_lat}");
        assert!((lon - want_lon).abs() < 1e-9, "{lon} vs {want_lon}");
        assert_eq!(alt, 150.0);
    }

    #[test]
    fn to_ned_inverts_to_geodetic() {
        let o = GeoOrigin::default();
        for p in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1000.0, 0.0, -100.0),
            Vector3::new(-2500.0, 3100.0, -420.0),
            Vector3::new(12.5, -7.25, 3.0),
        ] {
            let (lat, lon, alt) = o.to_geodetic(&p);
            let back = o.to_ned(lat, lon, alt);
            assert!((back - p).norm() < 1e-6, "{p} -> {back}");
        }
    }

    #[test]
    fn e7_precision_is_centimetres() {
        let o = GeoOrigin::default();
        let p = Vector3::new(-800.0, 1200.0, -150.0);
        let (lat, lon, alt) = o.to_geodetic(&p);
        let back = o.e7_to_ned((lat * 1e7).round() as i32, (lon * 1e7).round() as i32, alt);
        // 1e-7 deg is 1.1 cm of latitude; half of it is the rounding error.
        assert!((back - p).norm() < 0.01, "{}", (back - p).norm());
        // One degree of latitude at 47.4 N is 111.18 km (WGS-84 meridian arc).
        let d = o.to_ned(o.lat_deg + 1.0, o.lon_deg, o.alt_m).x;
        assert!((d - 111_180.0).abs() < 20.0, "{d}");
    }
}
