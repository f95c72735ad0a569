//! The data that flows in and out of the simulator: one typed struct per flow.
//!
//! Frames: inertial NED, body FRD, attitude quaternion `q_nb` (body to NED, Hamilton, scalar
//! first), as in the daemon's control laws. These types are the contract between the physics,
//! the simulator's MAVLink shell and the daemon's batch mode; MAVLink types never appear here.

use nalgebra::{UnitQuaternion, Vector3};

/// Rigid-body state of the paper's eq. (1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBodyState {
    /// Position of the centre of gravity in NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Inertial velocity expressed in body FRD axes [m/s] (`v^b` of eq. 1).
    pub vel_body_mps: Vector3<f64>,
    /// Attitude, body to NED (`q_nb` of eq. 1), kept unit.
    pub q_nb: UnitQuaternion<f64>,
    /// Body rates p, q, r about FRD axes [rad/s] (`w^b` of eq. 1).
    pub omega_body_radps: Vector3<f64>,
}

impl RigidBodyState {
    /// Inertial velocity in NED [m/s].
    pub fn vel_ned_mps(&self) -> Vector3<f64> {
        self.q_nb * self.vel_body_mps
    }
}

/// Normalised actuator command, PX4's HIL_ACTUATOR_CONTROLS convention
/// (controls[0..3] = roll, pitch, yaw, throttle; controls[4] = wheel brake).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorCommand {
    /// Roll command [-1, 1]; positive rolls right wing down.
    pub roll: f64,
    /// Pitch command [-1, 1]; positive pitches nose up.
    pub pitch: f64,
    /// Yaw command [-1, 1]; positive yaws nose right. Drives the rudder and, on the ground,
    /// the nose-wheel steering (positive = nose right).
    pub yaw: f64,
    /// Throttle [0, 1].
    pub throttle: f64,
    /// Wheel brake [0, 1] (0 = released, 1 = full braking friction on the main wheels).
    pub brake: f64,
}

impl ActuatorCommand {
    /// The command with every channel clamped to its range; non-finite channels become neutral
    /// (0, or 0 throttle, 0 brake). The simulator applies this to whatever arrives.
    pub fn sanitized(&self) -> Self {
        let c = |x: f64, lo: f64, hi: f64| if x.is_finite() { x.clamp(lo, hi) } else { 0.0 };
        Self {
            roll: c(self.roll, -1.0, 1.0),
            pitch: c(self.pitch, -1.0, 1.0),
            yaw: c(self.yaw, -1.0, 1.0),
            throttle: c(self.throttle, 0.0, 1.0),
            brake: c(self.brake, 0.0, 1.0),
        }
    }

    /// True when every channel is finite and inside its range.
    pub fn in_range(&self) -> bool {
        let ok = |x: f64, lo: f64, hi: f64| x.is_finite() && x >= lo && x <= hi;
        ok(self.roll, -1.0, 1.0)
            && ok(self.pitch, -1.0, 1.0)
            && ok(self.yaw, -1.0, 1.0)
            && ok(self.throttle, 0.0, 1.0)
            && ok(self.brake, 0.0, 1.0)
    }
}

/// Control-surface deflections in the aerodynamic model's own sign convention
/// (Beard & McLain: positive `delta_e` is trailing edge down, nose down) [rad].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceDeflections {
    /// Aileron [rad].
    pub aileron_rad: f64,
    /// Elevator [rad].
    pub elevator_rad: f64,
    /// Rudder [rad].
    pub rudder_rad: f64,
}

/// Everything the simulator knows at one instant (truth, before sensor noise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimState {
    /// Simulated time since the start of the run [s].
    pub time_s: f64,
    /// The rigid body.
    pub body: RigidBodyState,
    /// Inertial velocity in NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
    /// Specific force in body axes, what an accelerometer reads [m/s^2].
    pub specific_force_body_mps2: Vector3<f64>,
    /// Airspeed [m/s].
    pub airspeed_mps: f64,
    /// Angle of attack [rad].
    pub alpha_rad: f64,
    /// Sideslip [rad].
    pub beta_rad: f64,
    /// Wind (steady + turbulence) at the aircraft, NED [m/s].
    pub wind_ned_mps: Vector3<f64>,
    /// Air density at the aircraft [kg/m^3].
    pub air_density_kgpm3: f64,
    /// Surface positions after actuator dynamics [rad].
    pub surfaces: SurfaceDeflections,
    /// Throttle after actuator dynamics [0, 1].
    pub throttle: f64,
    /// Any wheel (landing-gear contact point) touches the ground (truth; the vehicle never
    /// reads it, its land detector infers landing from the state it gets).
    pub on_ground: bool,
    /// The aircraft crashed (final for the run): ground contact without landing gear, a strike
    /// of a non-gear point, a strut beyond its compression limit, or a rollover.
    pub crashed: bool,
}
