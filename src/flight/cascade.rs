//! The whole cascade (the UAV cascade of section 4): position loop -> mapping -> thrust loop and
//! attitude loop -> allocation, as one pure struct with `step`.

use nalgebra::Vector3;

use crate::control::LawKind;
use crate::guidance::Reference;

use super::actuators::{ActuatorSetpoint, SurfaceDeflections};
use super::allocation::allocate;
use super::attitude::AttitudeLoop;
use super::config::{CascadeConfig, ConfigError};
use super::mapping::{AttitudeSetpoint, Mapping};
use super::model::AircraftModel;
use super::position::PositionLoop;
use super::position_filter::PositionFilter;
use super::state::VehicleState;
use super::thrust::ThrustLoop;

/// Gain of the complementary position filter ahead of the position loop [1/s] (ours, not the
/// paper's; src/flight/position_filter.rs). Transparent with exact state (the helix figures are
/// identical to 3 decimals with and without it); with the shell's white position noise it keeps
/// `Phihat_1'` from turning each GNSS-like jump into an acceleration command (docs/CASCADE.md).
pub const POSITION_FILTER_GAIN_PER_S: f64 = 1.0;

/// Everything one step computed, for logging and telemetry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeInternals {
    /// Desired inertial acceleration from the position loop, NED [m/s^2].
    pub u_n_mps2: Vector3<f64>,
    /// Position error `p - p_d`, NED [m].
    pub pos_error_m: Vector3<f64>,
    /// Velocity error `v - p_d'`, NED [m/s].
    pub vel_error_mps: Vector3<f64>,
    /// Position-loop `s` per NED axis.
    pub s_pos: Vector3<f64>,
    /// The position loop's climb/descent guard changed the vertical command.
    pub climb_limited: bool,
    /// Position-loop errors `z_1 = p - p_d`, `z_2 = v - Phi_1` (eq. 4), NED.
    pub z_pos: [Vector3<f64>; 2],
    /// Attitude-loop errors `z_1 = e`, `z_2 = w - Phi_1` (eq. 4), body axes.
    pub z_att: [Vector3<f64>; 2],
    /// Attitude error [rad].
    pub att_error_rad: Vector3<f64>,
    /// Desired body rate [rad/s].
    pub omega_des_radps: Vector3<f64>,
    /// Attitude-loop `s` per body axis.
    pub s_att: Vector3<f64>,
    /// The mapping's output.
    pub setpoint: AttitudeSetpoint,
    /// Torque asked of the surfaces [N m].
    pub torque_nm: Vector3<f64>,
    /// Commanded thrust [N].
    pub thrust_n: f64,
    /// Surface deflections commanded [rad].
    pub surfaces: SurfaceDeflections,
    /// Aileron, elevator, rudder, throttle at their limits.
    pub saturated: [bool; 4],
    /// Position-loop filter error rate peak this step (Assumption 1, against eta).
    pub pos_eps_rate_max: f64,
    /// Attitude-loop filter error rate peak this step.
    pub att_eps_rate_max: f64,
    /// Assumption 1 broken this step (`max |eps'| > eta`) in the position / attitude loop.
    pub eta_exceeded: [bool; 2],
    /// The state was not finite: the last command was held.
    pub held: bool,
}

/// The cascade.
pub struct Cascade<M: AircraftModel> {
    model: M,
    position: PositionLoop,
    mapping: Mapping,
    thrust: ThrustLoop,
    attitude: AttitudeLoop,
    pos_filter: PositionFilter,
    last_cmd: ActuatorSetpoint,
    last_internals: Option<CascadeInternals>,
    /// The attitude law fixed by the configuration (`attitude_law`), kept across a
    /// [`reconfigure`](Self::reconfigure) whose configuration names none (the parameters
    /// carry no attitude law).
    attitude_law: Option<LawKind>,
}

impl<M: AircraftModel> Cascade<M> {
    /// Builds the cascade from a validated configuration and the nominal airframe model.
    pub fn new(config: &CascadeConfig, model: M) -> Result<Self, ConfigError> {
        Self::with_overrides(config, model, None, None)
    }

    /// As [`new`](Self::new), with the law and/or the position loop's filter `tau` overridden
    /// (the command line's `--controller`, `--tau`).
    pub fn with_overrides(
        config: &CascadeConfig,
        model: M,
        law: Option<LawKind>,
        tau_s: Option<f64>,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        let kind = match law {
            Some(k) => k,
            None => config.law_kind()?,
        };
        let attitude_law = config.attitude_law_kind()?;
        let pos = config.position.to_law_params("position", tau_s)?;
        let att = config.attitude.to_law_params("attitude", None)?;
        let limits = model.flight_limits();
        check_envelope(&pos.u_max, &limits)?;
        Ok(Self {
            position: PositionLoop::new(kind, pos, limits).map_err(|cause| ConfigError::Law {
                section: "position",
                cause,
            })?,
            attitude: AttitudeLoop::new(attitude_law.unwrap_or(kind), att, model.inertia_kgm2())
                .map_err(|cause| ConfigError::Law {
                    section: "attitude",
                    cause,
                })?,
            mapping: Mapping::new(config.mapping, config.mapping_rate_tau_s),
            thrust: ThrustLoop::new(config.thrust.k_accel, config.thrust.accel_tau_s),
            pos_filter: PositionFilter::new(POSITION_FILTER_GAIN_PER_S),
            last_cmd: ActuatorSetpoint::default(),
            last_internals: None,
            attitude_law,
            model,
        })
    }

    /// Applies a new configuration in flight (a parameter set from the ground takes effect on
    /// the next tick) without an engage: every stage is rebuilt from `config` and `model` (the
    /// nominal model carries the flight limits), then takes over the old stage's integrals and
    /// filter states where the law is unchanged. A refused configuration leaves the cascade as
    /// it was. Changing the law itself restarts that loop, as engaging it would.
    pub fn reconfigure(&mut self, config: &CascadeConfig, model: M) -> Result<(), ConfigError> {
        let mut fresh = match (&config.attitude_law, self.attitude_law) {
            (None, Some(kept)) => {
                let mut c = config.clone();
                c.attitude_law = Some(kept.to_string());
                Self::new(&c, model)?
            }
            _ => Self::new(config, model)?,
        };
        fresh.position.carry_state_from(&self.position);
        fresh.attitude.carry_state_from(&self.attitude);
        fresh.mapping.carry_state_from(&self.mapping);
        fresh.thrust.carry_state_from(&self.thrust);
        fresh.pos_filter = self.pos_filter;
        fresh.last_cmd = self.last_cmd;
        fresh.last_internals = self.last_internals;
        *self = fresh;
        Ok(())
    }

    /// The laws flown by the position and the attitude loop.
    pub fn law_kinds(&self) -> (LawKind, LawKind) {
        (self.position.law_kind(), self.attitude.law_kind())
    }

    /// The nominal model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// Engage: every law, filter and integral restarts.
    pub fn reset(&mut self) {
        self.position.reset();
        self.attitude.reset();
        self.mapping.reset();
        self.thrust.reset();
        self.pos_filter.reset();
        self.last_internals = None;
    }

    /// One control tick of `dt_s` seconds. Non-finite state holds the last command.
    pub fn step(
        &mut self,
        state: &VehicleState,
        reference: &Reference,
        dt_s: f64,
    ) -> (ActuatorSetpoint, CascadeInternals) {
        if !(state.is_finite() && dt_s.is_finite() && dt_s > 0.0) {
            let mut inn = self
                .last_internals
                .unwrap_or_else(|| empty_internals(state));
            inn.held = true;
            return (self.last_cmd, inn);
        }
        let p = self
            .pos_filter
            .step(&state.pos_ned_m, &state.vel_ned_mps, dt_s);
        let pos = self.position.step(&p, &state.vel_ned_mps, reference, dt_s);
        // The air velocity in body axes, for the mapping and the moment model alike.
        let v_air_b = state.air_velocity_body_mps();
        let sp = self
            .mapping
            .map_air(&self.model, state, &v_air_b, &pos.u_n_mps2, dt_s);
        let v_hat = {
            let v = state.vel_ned_mps;
            let n = v.norm();
            if n > 1e-6 {
                v / n
            } else {
                state.q_nb * Vector3::x()
            }
        };
        let thr = self.thrust.step(
            &self.model,
            state,
            sp.thrust_n,
            pos.u_n_mps2.dot(&v_hat),
            dt_s,
        );
        let mm = self.model.moment_model_air(state, &v_air_b, thr.throttle);
        let att = self.attitude.step(&mm.m0_nm, state, &sp, dt_s);
        let alloc = allocate(&mm.b, &att.torque_nm, &self.model.surface_limits_rad());
        let [roll, pitch, yaw] = self.model.command_from_surfaces(&alloc.surfaces);
        let cmd = ActuatorSetpoint {
            roll,
            pitch,
            yaw,
            throttle: thr.throttle,
            brake: 0.0,
        }
        .sanitized();
        let inn = CascadeInternals {
            u_n_mps2: pos.u_n_mps2,
            pos_error_m: pos.pos_error_m,
            vel_error_mps: pos.vel_error_mps,
            s_pos: pos.s,
            climb_limited: pos.climb_limited,
            z_pos: self.position.internals().z,
            z_att: self.attitude.internals().z,
            att_error_rad: att.error_rad,
            omega_des_radps: att.omega_des_body_radps,
            s_att: att.s,
            setpoint: sp,
            torque_nm: att.torque_nm,
            thrust_n: thr.thrust_n,
            surfaces: alloc.surfaces,
            saturated: [
                alloc.saturated[0],
                alloc.saturated[1],
                alloc.saturated[2],
                thr.saturated,
            ],
            pos_eps_rate_max: self.position.internals().eps_rate_max,
            att_eps_rate_max: self.attitude.internals().eps_rate_max,
            eta_exceeded: [
                self.position.internals().eta_exceeded,
                self.attitude.internals().eta_exceeded,
            ],
            held: false,
        };
        self.last_cmd = cmd;
        self.last_internals = Some(inn);
        (cmd, inn)
    }
}

/// The position loop's anti-windup acts on its own per-axis `u_max` only, so the box `u_max`
/// must lie inside the envelope the mapping enforces: at the box's corner the bank
/// `atan(|u_h| / (g - u_d,max))` (a downward acceleration lowers the lift and steepens the bank
/// for the same turn) and the load factor `sqrt(|u_h|^2 + (g + u_d,max)^2) / g` stay within the
/// limits. Otherwise the mapping would cut commands the law believes delivered (windup).
fn check_envelope(u_max: &[f64], lim: &super::model::FlightLimits) -> Result<(), ConfigError> {
    let g = ndsc_geo::G0_MPS2;
    let (n, e, d) = match *u_max {
        [a] => (a, a, a),
        [a, b, c] => (a, b, c),
        _ => return Ok(()), // the law refuses other lengths itself
    };
    let horiz = n.hypot(e);
    let bank = if d < g {
        horiz.atan2(g - d)
    } else {
        std::f64::consts::FRAC_PI_2
    };
    let load = horiz.hypot(g + d) / g;
    if bank > lim.max_bank_rad || load > lim.max_load_factor {
        return Err(ConfigError::Range {
            field: "position.u_max",
            value: horiz.max(d),
            rule: "must stay inside the bank and load-factor limits of [controller.limits] \
                   (the law's anti-windup acts on u_max only)",
        });
    }
    Ok(())
}

fn empty_internals(state: &VehicleState) -> CascadeInternals {
    CascadeInternals {
        u_n_mps2: Vector3::zeros(),
        pos_error_m: Vector3::zeros(),
        vel_error_mps: Vector3::zeros(),
        s_pos: Vector3::zeros(),
        climb_limited: false,
        z_pos: [Vector3::zeros(); 2],
        z_att: [Vector3::zeros(); 2],
        att_error_rad: Vector3::zeros(),
        omega_des_radps: Vector3::zeros(),
        s_att: Vector3::zeros(),
        setpoint: AttitudeSetpoint {
            q_nd: state.q_nb,
            omega_d_radps: Vector3::zeros(),
            thrust_n: 0.0,
            specific_force_along_mps2: 0.0,
            alpha_rad: 0.0,
            bank_rad: 0.0,
            lift_n: 0.0,
            limited: false,
            degenerate: true,
        },
        torque_nm: Vector3::zeros(),
        thrust_n: 0.0,
        surfaces: SurfaceDeflections::default(),
        saturated: [false; 4],
        pos_eps_rate_max: 0.0,
        att_eps_rate_max: 0.0,
        eta_exceeded: [false; 2],
        held: true,
    }
}

#[cfg(test)]
mod tests {
    use super::super::model::test_model::TestModel;
    use super::*;
    use crate::flight::MappingKind;
    use nalgebra::UnitQuaternion;

    fn level_state() -> VehicleState {
        VehicleState {
            pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
            vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
            q_nb: UnitQuaternion::from_euler_angles(0.0, 0.03, 0.0),
            omega_body_radps: Vector3::zeros(),
            airspeed_mps: 50.0,
            alpha_rad: 0.03,
            beta_rad: 0.0,
            air_density_kgpm3: 1.225,
        }
    }

    fn reference() -> Reference {
        Reference {
            pos_ned_m: Vector3::new(10.0, 5.0, -105.0),
            vel_ned_mps: Vector3::new(50.0, 0.0, 0.0),
            ..Reference::default()
        }
    }

    #[test]
    fn every_law_and_mapping_commands_toward_the_reference() {
        // The reference is 10 m ahead (north), 5 m right (east) and 5 m above: after 0.4 s on
        // that error every law's u_n must point toward it on every axis (a sign error in a
        // loop, a mapping that feeds back into the position loop, or a held output fails).
        // (The command's range is not checked: sanitized() guarantees it.)
        let e = reference().pos_ned_m - level_state().pos_ned_m;
        for law in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
            for mapping in [MappingKind::Coordinated, MappingKind::Paper] {
                let config = CascadeConfig {
                    mapping,
                    ..CascadeConfig::default()
                };
                let mut c = Cascade::with_overrides(&config, TestModel, Some(law), None).unwrap();
                let mut u = Vector3::zeros();
                for k in 0..100 {
                    // Both fly north at 50 m/s (a state consistent with its velocity: the
                    // position filter integrates it).
                    let dx = Vector3::new(50.0 * 0.004 * k as f64, 0.0, 0.0);
                    let mut s = level_state();
                    s.pos_ned_m += dx;
                    let mut r = reference();
                    r.pos_ned_m += dx;
                    let (_, inn) = c.step(&s, &r, 0.004);
                    assert!(!inn.held);
                    u = inn.u_n_mps2;
                }
                for k in 0..3 {
                    assert!(
                        u[k] * e[k] > 0.0,
                        "{law} {mapping:?}: u_n {u} against error {e}"
                    );
                }
            }
        }
    }

    #[test]
    fn non_finite_state_holds_the_last_command() {
        let mut c = Cascade::new(&CascadeConfig::default(), TestModel).unwrap();
        let (good, _) = c.step(&level_state(), &reference(), 0.004);
        let mut bad = level_state();
        bad.vel_ned_mps.x = f64::NAN;
        let (held, inn) = c.step(&bad, &reference(), 0.004);
        assert_eq!(held, good);
        assert!(inn.held);
        // Zero or negative dt too.
        let (held, inn) = c.step(&level_state(), &reference(), 0.0);
        assert_eq!(held, good);
        assert!(inn.held);
    }

    #[test]
    fn zero_airspeed_is_safe() {
        let mut c = Cascade::new(&CascadeConfig::default(), TestModel).unwrap();
        let mut s = level_state();
        s.vel_ned_mps = Vector3::zeros();
        s.airspeed_mps = 0.0;
        for _ in 0..10 {
            let (cmd, inn) = c.step(&s, &reference(), 0.004);
            assert!(cmd.in_range(), "{cmd:?}");
            assert!(inn.setpoint.degenerate);
        }
    }

    #[test]
    fn reconfigure_with_the_same_config_changes_nothing() {
        // Same gains: the retuned cascade must continue exactly like the untouched one.
        let config = CascadeConfig::default();
        let mut a = Cascade::new(&config, TestModel).unwrap();
        let mut b = Cascade::new(&config, TestModel).unwrap();
        for _ in 0..200 {
            a.step(&level_state(), &reference(), 0.004);
            b.step(&level_state(), &reference(), 0.004);
        }
        b.reconfigure(&config, TestModel).unwrap();
        for _ in 0..50 {
            let (ca, _) = a.step(&level_state(), &reference(), 0.004);
            let (cb, _) = b.step(&level_state(), &reference(), 0.004);
            assert_eq!(ca, cb);
        }
    }

    #[test]
    fn reconfigure_keeps_the_integrals_where_a_rebuild_loses_them() {
        let config = CascadeConfig::default();
        let mut kept = Cascade::new(&config, TestModel).unwrap();
        for _ in 0..500 {
            kept.step(&level_state(), &reference(), 0.004);
        }
        let before = kept.position.internals().integral;
        assert!(before[0].norm() > 0.0, "the test needs a non-zero integral");
        let mut retuned = config.clone();
        retuned.position.gamma *= 1.5;
        kept.reconfigure(&retuned, TestModel).unwrap();
        assert_eq!(kept.position.internals().integral, before);
        // A refused configuration leaves everything as it was.
        let mut bad = retuned.clone();
        bad.position.p = 8;
        assert!(kept.reconfigure(&bad, TestModel).is_err());
        assert_eq!(kept.position.internals().integral, before);
    }

    #[test]
    fn u_max_outside_the_envelope_is_refused() {
        // The defaults: corner bank atan(6.36 / 6.81) = 43 deg < 45, load 1.46 < 2.
        assert!(Cascade::new(&CascadeConfig::default(), TestModel).is_ok());
        let mut config = CascadeConfig::default();
        config.position.u_max = vec![9.0, 9.0, 3.0];
        let err = Cascade::new(&config, TestModel).err().unwrap().to_string();
        assert!(err.contains("position.u_max"), "{err}");
        // Vertical authority beyond the load factor: (g + 12) / g > 2.
        config.position.u_max = vec![1.0, 1.0, 12.0];
        assert!(Cascade::new(&config, TestModel).is_err());
    }

    #[test]
    fn config_errors_name_the_field() {
        let mut config = CascadeConfig::default();
        config.attitude.p = 8;
        let err = Cascade::new(&config, TestModel).err().unwrap().to_string();
        assert!(
            err.contains("controller.attitude") && err.contains("`p`"),
            "{err}"
        );
        let config = CascadeConfig {
            law: "pid".into(),
            ..CascadeConfig::default()
        };
        let err = Cascade::new(&config, TestModel).err().unwrap().to_string();
        assert!(err.contains("controller.law"), "{err}");
    }

    #[test]
    fn the_attitude_law_follows_the_position_law_unless_fixed() {
        let config = CascadeConfig::default();
        let c = Cascade::with_overrides(&config, TestModel, Some(LawKind::Dsc), None).unwrap();
        assert_eq!(c.law_kinds(), (LawKind::Dsc, LawKind::Dsc));
        let fixed = CascadeConfig {
            attitude_law: Some("bsc".into()),
            ..CascadeConfig::default()
        };
        for law in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
            let c = Cascade::with_overrides(&fixed, TestModel, Some(law), None).unwrap();
            assert_eq!(c.law_kinds(), (law, LawKind::Bsc));
        }
        // A parameter set (whose configuration names no attitude law) keeps the fixed one.
        let mut c = Cascade::new(&fixed, TestModel).unwrap();
        let from_params = CascadeConfig {
            law: "dsc".into(),
            ..CascadeConfig::default()
        };
        c.reconfigure(&from_params, TestModel).unwrap();
        assert_eq!(c.law_kinds(), (LawKind::Dsc, LawKind::Bsc));
        let bad = CascadeConfig {
            attitude_law: Some("pid".into()),
            ..CascadeConfig::default()
        };
        let err = Cascade::new(&bad, TestModel).err().unwrap().to_string();
        assert!(err.contains("controller.attitude_law"), "{err}");
    }

    #[test]
    fn a_gains_file_overrides_only_what_it_names() {
        let base = CascadeConfig::default();
        let text = "[controller]\nlaw = \"dsc\"\nattitude_law = \"ndsc\"\n\
                    [controller.position]\nk = [0.1, 6.0]\ntau_s = 0.3\n\
                    [controller.attitude]\ngamma = 0.7\n";
        let c = base.with_gains_toml(text, Some(LawKind::Dsc)).unwrap();
        assert_eq!(c.law, "dsc");
        assert_eq!(c.attitude_law.as_deref(), Some("ndsc"));
        assert_eq!(c.position.k, vec![0.1, 6.0]);
        assert_eq!(c.position.tau_s, 0.3);
        assert_eq!(c.attitude.gamma, 0.7);
        // Everything not named is the base's.
        assert_eq!(c.position.gamma, base.position.gamma);
        assert_eq!(c.attitude.k, base.attitude.k);
        assert_eq!(c.thrust, base.thrust);
        assert_eq!(c.limits, base.limits);
        let c = Cascade::with_overrides(&c, TestModel, Some(LawKind::Dsc), None).unwrap();
        assert_eq!(c.law_kinds(), (LawKind::Dsc, LawKind::Ndsc));
    }

    #[test]
    fn a_bad_gains_file_is_refused_with_the_field_named() {
        let base = CascadeConfig::default();
        let err = |text: &str, law: Option<LawKind>| {
            base.with_gains_toml(text, law).err().unwrap().to_string()
        };
        // A law other than the one flown.
        let e = err("[controller]\nlaw = \"dsc\"\n", Some(LawKind::Ndsc));
        assert!(e.contains("for dsc") && e.contains("ndsc"), "{e}");
        // An unknown field (a typo) and an unknown section.
        let e = err("[controller.position]\ngama = 0.1\n", None);
        assert!(e.contains("gama"), "{e}");
        let e = err("[controller.limit]\nmax_bank_deg = 30.0\n", None);
        assert!(e.contains("limit"), "{e}");
        // A value the law refuses.
        let e = err("[controller.position]\ntau_s = -1.0\n", None);
        assert!(e.contains("controller.position"), "{e}");
        let e = err("[controller]\nattitude_law = \"pid\"\n", None);
        assert!(e.contains("attitude_law"), "{e}");
        // Not TOML, and no [controller] table.
        assert!(err("[controller", None).contains("gains file"));
        assert!(err("x = 1\n", None).contains("gains file"));
    }
}
