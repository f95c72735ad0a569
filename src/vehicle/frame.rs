//! The local frame (pure): its geodetic origin and home, and the one place where a global
//! position (latitude, longitude, altitude) becomes local NED and back. Ground commands
//! (DO_REPOSITION, NAV_TAKEOFF, DO_SET_HOME, SET_POSITION_TARGET_GLOBAL_INT), mission items and
//! the telemetry out (GLOBAL_POSITION_INT, HOME_POSITION) all convert here.

use nalgebra::{Vector2, Vector3};

use crate::guidance::geo::GeoOrigin;
use crate::vehicle::mission::{AltRef, GlobalPoint};

/// The local NED frame: where it is on the earth and where home is in it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The local NED frame's geodetic origin (the simulator's home: PX4 SITL's default).
    pub origin: GeoOrigin,
    /// Home in local NED [m] (relative altitudes are above it; RTL returns to it).
    pub home_ned_m: Vector3<f64>,
}

impl Default for Frame {
    /// PX4 SITL's default origin, home at it.
    fn default() -> Self {
        Self::at(GeoOrigin::default())
    }
}

impl Frame {
    /// The frame at `origin`, home at the origin.
    pub fn at(origin: GeoOrigin) -> Self {
        Self {
            origin,
            home_ned_m: Vector3::zeros(),
        }
    }

    /// Latitude, longitude [deg] and altitude MSL [m] to local NED [m].
    pub fn ned_of_deg(&self, lat_deg: f64, lon_deg: f64, alt_msl_m: f64) -> Vector3<f64> {
        self.origin.to_ned(lat_deg, lon_deg, alt_msl_m)
    }

    /// MAVLink's integer latitude, longitude (degrees * 1e7) and altitude MSL [m] to local NED
    /// [m].
    pub fn ned_of_e7(&self, lat_e7: i32, lon_e7: i32, alt_msl_m: f64) -> Vector3<f64> {
        self.origin.e7_to_ned(lat_e7, lon_e7, alt_msl_m)
    }

    /// North, east [m] of a latitude, longitude [deg].
    pub fn ne_of_deg(&self, lat_deg: f64, lon_deg: f64) -> Vector2<f64> {
        let n = self.ned_of_deg(lat_deg, lon_deg, self.origin.alt_m);
        Vector2::new(n.x, n.y)
    }

    /// Local NED [m] to latitude, longitude [deg] and altitude MSL [m].
    pub fn geodetic(&self, pos_ned_m: &Vector3<f64>) -> (f64, f64, f64) {
        self.origin.to_geodetic(pos_ned_m)
    }

    /// Home as latitude, longitude [deg] and altitude MSL [m].
    pub fn home_geodetic(&self) -> (f64, f64, f64) {
        self.geodetic(&self.home_ned_m)
    }

    /// An altitude MSL [m] as altitude up in the local frame [m].
    pub fn up_of_msl(&self, alt_msl_m: f64) -> f64 {
        alt_msl_m - self.origin.alt_m
    }

    /// An altitude above home [m] as altitude up in the local frame [m].
    pub fn up_of_rel(&self, alt_rel_m: f64) -> f64 {
        -self.home_ned_m.z + alt_rel_m
    }

    /// An altitude in `r` as altitude up in the local frame [m].
    pub fn alt_up_m(&self, alt_m: f64, r: AltRef) -> f64 {
        match r {
            AltRef::Msl => self.up_of_msl(alt_m),
            AltRef::Home => self.up_of_rel(alt_m),
        }
    }

    /// A mission item's point as north, east [m] and altitude up [m] in the local frame.
    pub fn point(&self, g: &GlobalPoint) -> (Vector2<f64>, f64) {
        let ned = self.ned_of_e7(g.lat_e7, g.lon_e7, self.origin.alt_m);
        (
            Vector2::new(ned.x, ned.y),
            self.alt_up_m(g.alt_m as f64, g.alt_ref),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_altitudes_are_above_home_and_points_round_trip() {
        let f = Frame {
            home_ned_m: Vector3::new(10.0, -20.0, -30.0),
            ..Frame::default()
        };
        assert_eq!(f.up_of_rel(50.0), 80.0);
        assert_eq!(f.up_of_msl(f.origin.alt_m + 5.0), 5.0);
        let p = Vector3::new(-800.0, 1200.0, -150.0);
        let (lat, lon, alt) = f.geodetic(&p);
        assert!((f.ned_of_deg(lat, lon, alt) - p).norm() < 1e-6);
        let (hlat, hlon, halt) = f.home_geodetic();
        assert!((f.ned_of_deg(hlat, hlon, halt) - f.home_ned_m).norm() < 1e-6);
        let ne = f.ne_of_deg(lat, lon);
        assert!((ne - p.xy()).norm() < 1e-6);
    }
}
