//! Scenario files (`configs/scenarios/*.toml`): initial state (in the air or at rest on the
//! gear), an optional runway, wind, sensors, trajectory, duration and seed. Read by the simulator (initial state, wind, noise) and by the daemon
//! (trajectory, duration), so both sides of a run agree on one file.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Errors loading or checking a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    #[error("scenario {path} is not valid TOML for a scenario: {cause}")]
    Parse {
        path: PathBuf,
        cause: toml::de::Error,
    },
    #[error("scenario field `{field}` is invalid: {rule}")]
    Invalid {
        field: &'static str,
        rule: &'static str,
    },
}

/// One scenario.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name.
    pub name: String,
    /// Airframe file. [`Scenario::load`] resolves a relative path against the scenario file's
    /// directory (see [`crate::paths`]); [`Scenario::parse`] keeps it as written.
    pub airframe: PathBuf,
    /// Run length [s].
    pub duration_s: f64,
    /// Seed for turbulence and sensor noise.
    #[serde(default)]
    pub seed: u64,
    /// Where local NED (0, 0, 0) sits on the Earth (default PX4 SITL's home).
    #[serde(default)]
    pub origin: Origin,
    /// The runway, if any (absent = no runway, an air-start scenario). The ground is the plane
    /// NED down = 0 everywhere, with or without a runway; `[origin] alt_m` is the field
    /// elevation.
    #[serde(default)]
    pub runway: Option<Runway>,
    /// Initial state.
    pub initial: Initial,
    /// Wind and turbulence.
    #[serde(default)]
    pub wind: Wind,
    /// Sensor noise, output rates and latency of the simulator's MAVLink shell.
    #[serde(default)]
    pub sensors: Sensors,
    /// The reference trajectory the daemon flies (OFFBOARD with the built-in trajectory).
    pub trajectory: Trajectory,
    /// The simulator's integration steps (default: [`crate::simulator::DEFAULT_STEP_S`]).
    #[serde(default)]
    pub physics: Physics,
}

/// `[physics]`: the simulator's integration steps. docs/SIMULATOR.md has the accuracy study
/// (`cargo run --release --example step_study`) the default comes from.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Physics {
    /// RK4 step [s], in (0, 0.1]; a control period longer than it is split into equal steps
    /// of at most this length.
    pub step_s: f64,
    /// Step of the Dryden turbulence filters [s] (default: the RK4 step, one gust sample per
    /// step). Set, the gust is sampled on this fixed time grid and held between samples
    /// whatever the RK4 step, so runs at different steps with one seed see the same gust.
    pub turbulence_step_s: Option<f64>,
    /// Largest RK4 step while some gear point is within reach of the ground or a wheel
    /// touches it [s] (default [`crate::simulator::DEFAULT_GROUND_STEP_S`]; no effect when
    /// the RK4 step is shorter): the gear's springs and friction sub-stepped.
    pub ground_step_s: Option<f64>,
}

impl Default for Physics {
    fn default() -> Self {
        Self {
            step_s: crate::simulator::DEFAULT_STEP_S,
            turbulence_step_s: None,
            ground_step_s: Some(crate::simulator::DEFAULT_GROUND_STEP_S),
        }
    }
}

/// `[origin]`: the geodetic point of local NED (0, 0, 0). The simulator publishes
/// GLOBAL_POSITION_INT around it and the daemon's local frame uses it.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    /// Latitude [deg].
    pub lat_deg: f64,
    /// Longitude [deg].
    pub lon_deg: f64,
    /// Altitude above mean sea level [m].
    pub alt_m: f64,
}

impl Default for Origin {
    /// PX4 SITL's default home (PX4_HOME_LAT/LON/ALT: 47.397742 N, 8.545594 E, 488 m).
    fn default() -> Self {
        Self {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_m: 488.0,
        }
    }
}

/// `[runway]`: a rectangle on the ground plane (NED down = 0).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Runway {
    /// The runway's start (the landing threshold) in local NED [m].
    pub threshold_ned_m: [f64; 3],
    /// True course along the runway from the threshold, clockwise from north [deg].
    pub heading_deg: f64,
    /// Length from the threshold [m].
    pub length_m: f64,
    /// Width, centred on the centre line [m].
    pub width_m: f64,
    /// The intended touchdown point in local NED [m], which the headless touchdown figures
    /// measure from when the mission has no NAV_LAND (default: the threshold).
    #[serde(default)]
    pub land_point_ned_m: Option<[f64; 3]>,
}

/// Initial state. In the air (the default): the simulator trims the aircraft for straight
/// flight at `airspeed_mps` on `heading_rad` and `flight_path_rad`, then places it at
/// `pos_ned_m`. With `on_ground = true`: at rest on the landing gear at `pos_ned_m`'s north and
/// east, facing `heading_rad`, height and pitch from the gear's static equilibrium;
/// `airspeed_mps`, `flight_path_rad` and `pos_ned_m`'s down are ignored.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Position NED [m] (down is negative altitude).
    pub pos_ned_m: [f64; 3],
    /// Airspeed [m/s] (required in the air; ignored on the ground, default 0).
    #[serde(default)]
    pub airspeed_mps: f64,
    /// Heading, clockwise from north [rad].
    #[serde(default)]
    pub heading_rad: f64,
    /// Flight-path angle, climb positive [rad].
    #[serde(default)]
    pub flight_path_rad: f64,
    /// Start at rest on the landing gear (default false: in the air).
    #[serde(default)]
    pub on_ground: bool,
}

/// Turbulence intensity (MIL-F-8785C low altitude).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Turbulence {
    #[default]
    None,
    Light,
    Moderate,
}

/// Wind: steady part plus Dryden turbulence.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wind {
    /// Steady wind NED, the direction the air moves [m/s].
    #[serde(default)]
    pub steady_ned_mps: [f64; 3],
    /// Dryden turbulence intensity.
    #[serde(default)]
    pub turbulence: Turbulence,
}

/// Sensor model of the MAVLink shell (the physics never sees it).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Sensors {
    /// Standard deviation of position noise [m]; 0 = exact state.
    pub pos_noise_m: f64,
    /// Standard deviation of velocity noise [m/s].
    pub vel_noise_mps: f64,
    /// Standard deviation of attitude noise [rad].
    pub att_noise_rad: f64,
    /// Standard deviation of gyro noise [rad/s].
    pub gyro_noise_radps: f64,
    /// Standard deviation of accelerometer noise [m/s^2].
    pub accel_noise_mps2: f64,
    /// Extra state latency [s] (realtime mode) / in control periods rounded (lockstep).
    pub latency_s: f64,
    /// State message rate in realtime mode [Hz]; in lockstep one state per actuator message.
    pub state_rate_hz: f64,
}

impl Default for Sensors {
    fn default() -> Self {
        Self {
            pos_noise_m: 0.0,
            vel_noise_mps: 0.0,
            att_noise_rad: 0.0,
            gyro_noise_radps: 0.0,
            accel_noise_mps2: 0.0,
            latency_s: 0.0,
            state_rate_hz: 250.0,
        }
    }
}

/// Reference trajectories known to scenarios.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Trajectory {
    /// The paper's helix (section 4): `p_d(t) = [c_n + R cos(w t + phase), c_e + R sin(w t +
    /// phase), -(h0 + climb t)]` NED.
    Helix {
        /// Radius [m] (paper: 1000).
        radius_m: f64,
        /// Angular rate [rad/s] (paper: 0.05; positive = clockwise seen from above in NED).
        omega_radps: f64,
        /// Climb rate [m/s] (paper: 1000 * 0.001).
        climb_mps: f64,
        /// Altitude at t = 0 [m].
        h0_m: f64,
        /// Centre north, east [m].
        #[serde(default)]
        center_ne_m: [f64; 2],
        /// Phase at t = 0 [rad].
        #[serde(default)]
        phase_rad: f64,
    },
    /// A loiter circle at constant altitude.
    Loiter {
        /// Centre north, east [m].
        center_ne_m: [f64; 2],
        /// Radius [m].
        radius_m: f64,
        /// Altitude [m].
        alt_m: f64,
        /// Ground speed along the circle [m/s]; sign gives the direction (positive clockwise).
        speed_mps: f64,
    },
}

impl Scenario {
    /// Reads and checks a scenario file; a relative `airframe` is resolved against the file's
    /// directory.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|cause| ScenarioError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        let mut s = Self::parse(&text).map_err(|e| match e {
            ScenarioError::Parse { cause, .. } => ScenarioError::Parse {
                path: path.to_path_buf(),
                cause,
            },
            other => other,
        })?;
        s.airframe = crate::paths::resolve_input(path, &s.airframe);
        Ok(s)
    }

    /// Parses and checks scenario text.
    pub fn parse(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|cause| ScenarioError::Parse {
            path: PathBuf::new(),
            cause,
        })?;
        s.validate()?;
        Ok(s)
    }

    fn validate(&self) -> Result<(), ScenarioError> {
        let bad = |field, rule| Err(ScenarioError::Invalid { field, rule });
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return bad("duration_s", "must be finite and > 0");
        }
        let o = &self.origin;
        if !(o.lat_deg.is_finite() && (-89.0..=89.0).contains(&o.lat_deg)) {
            return bad(
                "origin.lat_deg",
                "must be in [-89, 89] (the local tangent frame degenerates at the poles)",
            );
        }
        if !(o.lon_deg.is_finite() && (-180.0..=180.0).contains(&o.lon_deg)) {
            return bad("origin.lon_deg", "must be in [-180, 180]");
        }
        if !o.alt_m.is_finite() {
            return bad("origin.alt_m", "must be finite");
        }
        let i = &self.initial;
        let airspeed_ok = i.airspeed_mps.is_finite() && i.airspeed_mps > 0.0;
        if !(i.on_ground || airspeed_ok) {
            return bad("initial.airspeed_mps", "must be finite and > 0");
        }
        if i.pos_ned_m.iter().any(|x| !x.is_finite()) {
            return bad("initial.pos_ned_m", "must be finite");
        }
        if !i.on_ground && i.pos_ned_m[2] >= 0.0 {
            return bad("initial.pos_ned_m", "down must be < 0 (above the ground)");
        }
        if !i.heading_rad.is_finite() {
            return bad("initial.heading_rad", "must be finite");
        }
        if let Some(r) = &self.runway {
            if r.threshold_ned_m.iter().any(|x| !x.is_finite()) {
                return bad("runway.threshold_ned_m", "must be finite");
            }
            if !r.heading_deg.is_finite() {
                return bad("runway.heading_deg", "must be finite");
            }
            if !(r.length_m.is_finite() && r.length_m > 0.0) {
                return bad("runway.length_m", "must be finite and > 0");
            }
            if !(r.width_m.is_finite() && r.width_m > 0.0) {
                return bad("runway.width_m", "must be finite and > 0");
            }
            if r.land_point_ned_m
                .is_some_and(|p| p.iter().any(|x| !x.is_finite()))
            {
                return bad("runway.land_point_ned_m", "must be finite");
            }
        }
        if self.wind.steady_ned_mps.iter().any(|x| !x.is_finite()) {
            return bad("wind.steady_ned_mps", "must be finite");
        }
        let s = &self.sensors;
        for (field, v) in [
            ("sensors.pos_noise_m", s.pos_noise_m),
            ("sensors.vel_noise_mps", s.vel_noise_mps),
            ("sensors.att_noise_rad", s.att_noise_rad),
            ("sensors.gyro_noise_radps", s.gyro_noise_radps),
            ("sensors.accel_noise_mps2", s.accel_noise_mps2),
            ("sensors.latency_s", s.latency_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, "must be finite and >= 0");
            }
        }
        if !(s.state_rate_hz.is_finite() && s.state_rate_hz > 0.0) {
            return bad("sensors.state_rate_hz", "must be finite and > 0");
        }
        self.validate_physics()?;
        match self.trajectory {
            Trajectory::Helix { radius_m, h0_m, .. } => {
                if !(radius_m.is_finite() && radius_m > 0.0) {
                    return bad("trajectory.radius_m", "must be finite and > 0");
                }
                if !(h0_m.is_finite() && h0_m > 0.0) {
                    return bad("trajectory.h0_m", "must be finite and > 0");
                }
            }
            Trajectory::Loiter {
                radius_m, alt_m, ..
            } => {
                if !(radius_m.is_finite() && radius_m > 0.0) {
                    return bad("trajectory.radius_m", "must be finite and > 0");
                }
                if !(alt_m.is_finite() && alt_m > 0.0) {
                    return bad("trajectory.alt_m", "must be finite and > 0");
                }
            }
        }
        Ok(())
    }

    /// Checks `[physics]` (a caller that changes it after loading checks again).
    pub fn validate_physics(&self) -> Result<(), ScenarioError> {
        let bad = |field, rule| Err(ScenarioError::Invalid { field, rule });
        let step_ok = |h: f64| h.is_finite() && h > 0.0 && h <= 0.1;
        let ph = &self.physics;
        if !step_ok(ph.step_s) {
            return bad("physics.step_s", "must be finite and in (0, 0.1] s");
        }
        if !ph.turbulence_step_s.is_none_or(step_ok) {
            return bad(
                "physics.turbulence_step_s",
                "must be finite and in (0, 0.1] s",
            );
        }
        if !ph.ground_step_s.is_none_or(step_ok) {
            return bad("physics.ground_step_s", "must be finite and in (0, 0.1] s");
        }
        Ok(())
    }

    /// The airframe path, a relative one against `base` (after [`Scenario::load`] it is already
    /// resolved against the scenario file's directory).
    pub fn airframe_path(&self, base: &Path) -> PathBuf {
        if self.airframe.is_absolute() {
            self.airframe.clone()
        } else {
            base.join(&self.airframe)
        }
    }
}

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod tests {
    use super::*;

    const HELIX: &str = include_str!("../../configs/scenarios/helix.toml");
    const AIRFIELD: &str = include_str!("../../configs/scenarios/airfield.toml");

    #[test]
    fn bundled_airfield_parses_with_its_runway() {
        let s = Scenario::parse(AIRFIELD).unwrap();
        assert!(s.initial.on_ground);
        let r = s.runway.unwrap();
        assert_eq!(r.heading_deg, 90.0);
        assert!(r.length_m >= 1200.0 && r.width_m == 30.0);
        // On the centre line, past the threshold, facing along the runway.
        assert_eq!(s.initial.pos_ned_m[0], r.threshold_ned_m[0]);
        assert!(s.initial.pos_ned_m[1] > r.threshold_ned_m[1]);
        assert!((s.initial.heading_rad - r.heading_deg.to_radians()).abs() < 1e-9);
        // No runway, no on_ground: the helix as before.
        let h = Scenario::parse(HELIX).unwrap();
        assert!(h.runway.is_none() && !h.initial.on_ground);
    }

    #[test]
    fn rejects_a_bad_runway_with_field_name() {
        let err = Scenario::parse(&AIRFIELD.replace("width_m = 30.0", "width_m = -1.0"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("runway.width_m"), "{err}");
        // In the air an airspeed is required.
        let err = Scenario::parse(&AIRFIELD.replace("on_ground = true", "on_ground = false"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("initial."), "{err}");
    }

    #[test]
    fn bundled_helix_parses() {
        let s = Scenario::parse(HELIX).unwrap();
        assert!(matches!(s.trajectory, Trajectory::Helix { .. }));
        assert!(s.duration_s >= 300.0);
    }

    #[test]
    fn rejects_underground_start_with_field_name() {
        let text = HELIX.replace(
            "pos_ned_m = [940.0, -20.0, -75.0]",
            "pos_ned_m = [0.0, 0.0, 5.0]",
        );
        let err = Scenario::parse(&text).unwrap_err().to_string();
        assert!(err.contains("initial.pos_ned_m"), "{err}");
    }

    #[test]
    fn origin_defaults_to_px4_sitl_home_and_is_checked() {
        let s = Scenario::parse(HELIX).unwrap();
        assert_eq!(s.origin, Origin::default());
        let table = "[origin]\nlat_deg = 47.397742\nlon_deg = 8.545594\nalt_m = 488.0\n";
        assert!(HELIX.contains(table));
        let without = Scenario::parse(&HELIX.replace(table, "")).unwrap();
        assert_eq!(without.origin, Origin::default());
        let with = |t: &str| HELIX.replace(table, t);
        let err = Scenario::parse(&with(
            "[origin]\nlat_deg = 90.0\nlon_deg = 0.0\nalt_m = 0.0\n",
        ))
        .unwrap_err()
        .to_string();
        assert!(err.contains("origin.lat_deg"), "{err}");
        let s = Scenario::parse(&with(
            "[origin]\nlat_deg = -35.36\nlon_deg = 149.16\nalt_m = 584.0\n",
        ))
        .unwrap();
        assert_eq!(s.origin.lon_deg, 149.16);
    }

    #[test]
    fn load_resolves_the_airframe_beside_the_scenario() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let s = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
        assert!(s.airframe.is_absolute(), "{}", s.airframe.display());
        assert!(s.airframe.ends_with("configs/airframes/cessna182.toml"));
        assert!(s.airframe.exists());
    }

    #[test]
    fn physics_steps_default_to_the_simulator_step_and_are_checked() {
        let s = Scenario::parse(HELIX).unwrap();
        assert_eq!(s.physics, Physics::default());
        assert_eq!(s.physics.step_s, crate::simulator::DEFAULT_STEP_S);
        let with = |t: &str| Scenario::parse(&format!("{HELIX}\n[physics]\n{t}\n"));
        let p = with("step_s = 0.004\nturbulence_step_s = 0.004\nground_step_s = 0.001")
            .unwrap()
            .physics;
        assert_eq!(p.step_s, 0.004);
        assert_eq!(p.turbulence_step_s, Some(0.004));
        assert_eq!(p.ground_step_s, Some(0.001));
        for (text, field) in [
            ("step_s = 0.0", "physics.step_s"),
            ("step_s = 0.5", "physics.step_s"),
            ("turbulence_step_s = -1.0", "physics.turbulence_step_s"),
            ("ground_step_s = nan", "physics.ground_step_s"),
        ] {
            let err = with(text).unwrap_err().to_string();
            assert!(err.contains(field), "{text}: {err}");
        }
    }

    #[test]
    fn rejects_unknown_field() {
        let text = format!("{HELIX}\nbogus = 1\n");
        assert!(matches!(
            Scenario::parse(&text),
            Err(ScenarioError::Parse { .. })
        ));
    }
}
