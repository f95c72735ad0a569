//! The shell's sensor model: the scenario's white noise on the truth, seeded and reproducible
//! (pure: the random stream is the only state).
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use nalgebra::{UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::telemetry::Measured;
use crate::scenario::Sensors;
use crate::SimState;

/// Mixed into the scenario seed so the sensor stream differs from the turbulence stream that
/// the physics draws from the same seed.
const SENSOR_STREAM: u64 = 0x5EA5_0125_0000_0001;

/// White Gaussian noise on position, velocity, attitude, gyro and accelerometer.
pub struct SensorModel {
    cfg: Sensors,
    rng: StdRng,
}

impl SensorModel {
    /// A model with the scenario's standard deviations and seed.
    pub fn new(cfg: &Sensors, seed: u64) -> Self {
        Self {
            cfg: cfg.clone(),
            rng: StdRng::seed_from_u64(seed ^ SENSOR_STREAM),
        }
    }

    fn vec(&mut self, sigma: f64) -> Vector3<f64> {
        if sigma == 0.0 {
            return Vector3::zeros();
        }
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        Vector3::new(n(), n(), n()) * sigma
    }

    /// One measured sample of `s` at `time_us`. With every sigma zero this is the truth.
    pub fn measure(&mut self, s: &SimState, time_us: u64) -> Measured {
        let c = self.cfg.clone();
        let dpos = self.vec(c.pos_noise_m);
        let dvel = self.vec(c.vel_noise_mps);
        let datt = self.vec(c.att_noise_rad);
        let dgyro = self.vec(c.gyro_noise_radps);
        let dacc = self.vec(c.accel_noise_mps2);
        Measured {
            time_us,
            pos_ned_m: s.body.pos_ned_m + dpos,
            vel_ned_mps: s.vel_ned_mps + dvel,
            // A small body-axis rotation error.
            q_nb: s.body.q_nb * UnitQuaternion::from_scaled_axis(datt),
            omega_body_radps: s.body.omega_body_radps + dgyro,
            specific_force_body_mps2: s.specific_force_body_mps2 + dacc,
            airspeed_mps: s.airspeed_mps,
            wind_ned_mps: s.wind_ned_mps,
            air_density_kgpm3: s.air_density_kgpm3,
        }
    }
}
