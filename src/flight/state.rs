//! The controller's view of the aircraft ([`VehicleState`]) and the sample the control loop
//! hands to a controller ([`StateSample`]). Built at the edge (src/sim_adapter.rs) from the
//! simulator's state: its truth in `batch`, what the simulator link decoded from MAVLink in the
//! daemon.

use nalgebra::{UnitQuaternion, Vector3};

/// Vehicle state as the cascade sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleState {
    /// Position NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Inertial velocity NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
    /// Attitude, body FRD to NED, Hamilton, scalar first.
    pub q_nb: UnitQuaternion<f64>,
    /// Body rates p, q, r about FRD axes [rad/s].
    pub omega_body_radps: Vector3<f64>,
    /// True airspeed [m/s].
    pub airspeed_mps: f64,
    /// Angle of attack [rad].
    pub alpha_rad: f64,
    /// Sideslip [rad].
    pub beta_rad: f64,
    /// Air density [kg/m^3].
    pub air_density_kgpm3: f64,
}

impl VehicleState {
    /// True when every field is finite (bad input holds the last good output).
    pub fn is_finite(&self) -> bool {
        self.pos_ned_m.iter().all(|x| x.is_finite())
            && self.vel_ned_mps.iter().all(|x| x.is_finite())
            && self.q_nb.coords.iter().all(|x| x.is_finite())
            && self.omega_body_radps.iter().all(|x| x.is_finite())
            && self.airspeed_mps.is_finite()
            && self.alpha_rad.is_finite()
            && self.beta_rad.is_finite()
            && self.air_density_kgpm3.is_finite()
    }

    /// Dynamic pressure `rho V^2 / 2` [Pa].
    pub fn dynamic_pressure_pa(&self) -> f64 {
        0.5 * self.air_density_kgpm3 * self.airspeed_mps * self.airspeed_mps
    }

    /// Velocity relative to the air, NED [m/s], from airspeed, alpha and beta
    /// (`v_air^b = V [cos a cos b, sin b, sin a cos b]`, Beard & McLain eq. 2.7).
    pub fn air_velocity_ned_mps(&self) -> Vector3<f64> {
        self.q_nb * self.air_velocity_body_mps()
    }

    /// Velocity relative to the air in body axes [m/s]: the `v_air^b` of
    /// [`air_velocity_ned_mps`](Self::air_velocity_ned_mps).
    pub fn air_velocity_body_mps(&self) -> Vector3<f64> {
        let (sa, ca) = self.alpha_rad.sin_cos();
        let (sb, cb) = self.beta_rad.sin_cos();
        self.airspeed_mps * Vector3::new(ca * cb, sb, sa * cb)
    }
}

/// One state sample as a controller receives it: the cascade's [`VehicleState`] and what the
/// loop and the ground telemetry need besides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateSample {
    /// Time of the sample on the plant's clock (simulated time since the run's start) [s].
    pub time_s: f64,
    /// The aircraft.
    pub vehicle: VehicleState,
    /// Wind at the aircraft, NED [m/s] (reported to the ground; the cascade works with the
    /// airspeed, alpha and beta of [`VehicleState`]).
    pub wind_ned_mps: Vector3<f64>,
    /// The aircraft reached the ground (final for the run).
    pub crashed: bool,
}
