//! The simulator facade: one aircraft, its actuators, the atmosphere, the wind and the ground,
//! advanced with RK4 at a fixed physics step (`[physics] step_s`, default [`DEFAULT_STEP_S`]).
//! Pure: no I/O, no clock. Each RK4 stage sees the actuators where they are at its time
//! (two exact half-steps of the actuator model per step); holding them at the step's end
//! position made the whole step first order (docs/SIMULATOR.md, "Choosing the physics step").
//!
//! The ground (NED down = 0 everywhere): an airframe with a `[ground]` section rolls on its
//! gear ([`crate::ground`]: forces in the RK4 derivative, friction anchors and crash criteria
//! after each step); one without crashes when its CG reaches the ground. The gear's stiffest
//! mode (JSBSim's C182 struts and the tyre friction elements) has eigenvalues below about
//! 60 1/s, inside RK4's stability region (|lambda h| < 2.78) at any step up to 40 ms; for
//! accuracy (the friction anchors move once per step) a step longer than
//! `[physics] ground_step_s` (default [`DEFAULT_GROUND_STEP_S`]) is split into steps of at most
//! that length while some gear point is within reach of the ground. With the CG higher above
//! the ground than the farthest contact point, the ground costs one comparison per step.
use nalgebra::Vector3;

use crate::actuators::{ActuatorModel, ActuatorState};
use crate::aero::AirData;
use crate::atmosphere;
use crate::ground::{self, CrashReason, GroundInputs, GroundParams, GroundState};
use crate::integrator::{rk4_staged, Stage};
use crate::model;
use crate::rigid_body::{self, Inertia, StateVec};
use crate::trim::{self, TrimRequest, TrimResult};
use crate::wind::Dryden;
use crate::{ActuatorCommand, Airframe, Scenario, SimState};

/// Default physics step [s] (250 Hz, the daemon's control period): the step study
/// (docs/SIMULATOR.md, "Choosing the physics step") finds it within 0.3 mm and 0.003 deg of a
/// 0.1 ms reference on the helix, and the ground sub-stepped at [`DEFAULT_GROUND_STEP_S`].
pub const DEFAULT_STEP_S: f64 = 4e-3;

/// Default largest step near the ground [s] (`[physics] ground_step_s`).
pub const DEFAULT_GROUND_STEP_S: f64 = 1e-3;

/// Errors building or running a simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("airframe: {0}")]
    Airframe(String),
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("trim: {0}")]
    Trim(String),
    #[error("physics step: {0}")]
    Step(String),
    #[error("on-ground start: {0}")]
    OnGround(String),
}

/// The gear model of an airframe with a `[ground]` section.
#[derive(Clone, Debug)]
struct Gear {
    params: GroundParams,
    state: GroundState,
    /// [`GroundParams::reach_m`] [m].
    reach_m: f64,
}

impl Gear {
    fn new(af: &Airframe) -> Option<Self> {
        af.ground.as_ref().map(|p| Self {
            state: GroundState::new(p),
            reach_m: p.reach_m(),
            params: p.clone(),
        })
    }

    /// Some point may touch at state `x` (CG no higher than the reach).
    fn near(&self, x: &StateVec) -> bool {
        -x[2] <= self.reach_m
    }
}

/// One simulated aircraft.
#[derive(Clone, Debug)]
pub struct Simulator {
    af: Airframe,
    inertia: Inertia,
    x: StateVec,
    act: ActuatorState,
    act_model: ActuatorModel,
    steady_wind_ned: Vector3<f64>,
    dryden: Dryden,
    gust_body: Vector3<f64>,
    h_s: f64,
    /// The turbulence's own time grid [s] (None: one gust sample per RK4 step).
    gust_h_s: Option<f64>,
    /// Gust samples drawn on that grid.
    gust_samples: u64,
    /// Largest RK4 step near the ground [s] (None: the RK4 step).
    ground_h_s: Option<f64>,
    time_s: f64,
    crashed: bool,
    crash_reason: Option<CrashReason>,
    gear: Option<Gear>,
    /// Ground inputs of the last step (steering from the rudder, brake from the command).
    ground_in: GroundInputs,
    trim: TrimResult,
    trim_cmd: ActuatorCommand,
    state: SimState,
    /// The last ISA density computed and the altitude it is for ([m], [kg/m^3]; NaN before the
    /// first): the outputs after a step and the next step's start read the same altitude, so
    /// one `powf` serves both.
    density_memo: (f64, f64),
    /// The aerodynamic plus propulsive force and moment the outputs computed, with their
    /// inputs: the next step's first RK4 stage asks for them at the same state, actuators and
    /// wind when the gust does not change (no turbulence), and then takes them from here.
    forces_memo: Option<ForcesMemo>,
}

/// [`model::forces_moments`]'s inputs (air-relative body velocity [m/s], body rates [rad/s],
/// density [kg/m^3], surfaces [rad], throttle) and its force [N] and moment [N m].
#[derive(Clone, Copy, Debug)]
struct ForcesMemo {
    v_air_body_mps: Vector3<f64>,
    omega_body_radps: Vector3<f64>,
    rho_kgpm3: f64,
    surfaces: crate::SurfaceDeflections,
    throttle: f64,
    force_n: Vector3<f64>,
    moment_nm: Vector3<f64>,
}

impl ForcesMemo {
    /// The remembered force and moment if the inputs are these, bit for bit.
    fn get(
        &self,
        v_air_body_mps: &Vector3<f64>,
        omega_body_radps: &Vector3<f64>,
        rho_kgpm3: f64,
        act: &ActuatorState,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        let s = &act.surfaces;
        let hit = (0..3).all(|i| {
            same(self.v_air_body_mps[i], v_air_body_mps[i])
                && same(self.omega_body_radps[i], omega_body_radps[i])
        }) && same(self.rho_kgpm3, rho_kgpm3)
            && same(self.surfaces.aileron_rad, s.aileron_rad)
            && same(self.surfaces.elevator_rad, s.elevator_rad)
            && same(self.surfaces.rudder_rad, s.rudder_rad)
            && same(self.throttle, act.throttle);
        hit.then_some((self.force_n, self.moment_nm))
    }
}

impl Simulator {
    /// Builds a simulator for `airframe`, trimmed (exact equilibrium, bank free, no sideslip)
    /// for straight flight at the scenario's initial airspeed, heading and flight path in the
    /// ISA density at the initial altitude, relative to the scenario's steady wind, and placed
    /// at its initial position. The actuators start at the trim positions.
    pub fn new(airframe: Airframe, scenario: &Scenario) -> Result<Self, SimError> {
        Self::new_turning(airframe, scenario, None)
    }

    /// As [`Simulator::new`], trimmed for a steady turn of radius `radius_m` [m] (positive =
    /// right turn) at the scenario's airspeed and flight path, or straight flight for `None`.
    pub fn new_turning(
        airframe: Airframe,
        scenario: &Scenario,
        radius_m: Option<f64>,
    ) -> Result<Self, SimError> {
        scenario.validate_physics()?;
        let i = &scenario.initial;
        if i.on_ground {
            return Self::new_on_ground(airframe, scenario);
        }
        let alt = -i.pos_ned_m[2];
        let rho = atmosphere::density_kgpm3(alt);
        let req = TrimRequest {
            airspeed_mps: i.airspeed_mps,
            gamma_rad: i.flight_path_rad,
            radius_m,
            rho_kgpm3: rho,
            wings_level: false,
        };
        let t = trim::trim(&airframe, &req)?;
        let mut body = t.body_state(i.airspeed_mps, i.heading_rad, trim::turn_rate_radps(&req));
        body.pos_ned_m = Vector3::from(i.pos_ned_m);
        let steady_wind_ned = Vector3::from(scenario.wind.steady_ned_mps);
        // Inertial velocity = air-relative velocity + wind (both in body axes).
        body.vel_body_mps += body.q_nb.inverse() * steady_wind_ned;
        let act = ActuatorState {
            surfaces: t.surfaces(),
            throttle: t.throttle,
        };
        let trim_cmd = model::command_from_surfaces(&airframe, &t.surfaces(), t.throttle);
        let mut sim = Self::assemble(airframe, scenario, &body, act, steady_wind_ned, t, trim_cmd);
        sim.update_outputs();
        Ok(sim)
    }

    /// At rest on the gear at the scenario's north/east, facing its heading, wings level, CG
    /// height and pitch from the gear's static equilibrium under the weight (no aero at rest,
    /// no thrust at idle), engine idle, surfaces neutral, brakes released. The "trim" is that
    /// attitude with all commands zero.
    fn new_on_ground(airframe: Airframe, scenario: &Scenario) -> Result<Self, SimError> {
        let i = &scenario.initial;
        let Some(gp) = airframe.ground.as_ref() else {
            return Err(SimError::OnGround(format!(
                "airframe `{}` has no [ground] section (air start only)",
                airframe.name
            )));
        };
        let weight = airframe.mass.mass_kg * airframe.gravity_mps2;
        let (pd, theta) = ground::static_equilibrium(gp, weight)
            .ok_or_else(|| SimError::OnGround("no static equilibrium on the gear".into()))?;
        let body = crate::RigidBodyState {
            pos_ned_m: Vector3::new(i.pos_ned_m[0], i.pos_ned_m[1], pd),
            vel_body_mps: Vector3::zeros(),
            q_nb: nalgebra::UnitQuaternion::from_euler_angles(0.0, theta, i.heading_rad),
            omega_body_radps: Vector3::zeros(),
        };
        let t = TrimResult {
            alpha: 0.0,
            beta: 0.0,
            theta,
            phi: 0.0,
            elevator: 0.0,
            aileron: 0.0,
            rudder: 0.0,
            throttle: 0.0,
            residual: 0.0,
        };
        let idle = ActuatorState {
            surfaces: Default::default(),
            throttle: 0.0,
        };
        let steady_wind_ned = Vector3::from(scenario.wind.steady_ned_mps);
        let mut sim = Self::assemble(
            airframe,
            scenario,
            &body,
            idle,
            steady_wind_ned,
            t,
            ActuatorCommand::default(),
        );
        if let Some(g) = sim.gear.as_mut() {
            let r_nb = rigid_body::rotation_nb(&sim.x);
            g.state.settle(&g.params, &sim.x, &r_nb);
        }
        sim.update_outputs();
        Ok(sim)
    }

    /// The simulator at t = 0 in `body`'s state with the actuators at `act`: what the air start
    /// and the ground start share (the scenario's steps, turbulence and seed; the airframe's
    /// inertia, actuator model and gear). Outputs are not yet computed.
    fn assemble(
        airframe: Airframe,
        scenario: &Scenario,
        body: &crate::RigidBodyState,
        act: ActuatorState,
        steady_wind_ned: Vector3<f64>,
        trim: TrimResult,
        trim_cmd: ActuatorCommand,
    ) -> Self {
        Self {
            inertia: model::inertia(&airframe),
            act_model: ActuatorModel::new(&airframe, scenario.physics.step_s),
            gear: Gear::new(&airframe),
            af: airframe,
            x: rigid_body::pack(body),
            act,
            steady_wind_ned,
            dryden: Dryden::new(scenario.wind.turbulence, scenario.seed),
            gust_body: Vector3::zeros(),
            h_s: scenario.physics.step_s,
            gust_h_s: scenario.physics.turbulence_step_s,
            gust_samples: 0,
            ground_h_s: scenario.physics.ground_step_s,
            time_s: 0.0,
            crashed: false,
            crash_reason: None,
            ground_in: GroundInputs::default(),
            trim,
            trim_cmd,
            state: placeholder_state(),
            density_memo: (f64::NAN, f64::NAN),
            forces_memo: None,
        }
    }

    /// The same simulator with physics step `h_s` [s] (finite, in (0, 0.1]).
    pub fn with_step(mut self, h_s: f64) -> Result<Self, SimError> {
        self.set_physics_step(h_s)?;
        Ok(self)
    }

    /// Sets the physics step [s] (finite, in (0, 0.1]).
    pub fn set_physics_step(&mut self, h_s: f64) -> Result<(), SimError> {
        if !(h_s.is_finite() && h_s > 0.0 && h_s <= 0.1) {
            return Err(SimError::Step(format!(
                "must be finite and in (0, 0.1] s, got {h_s}"
            )));
        }
        self.h_s = h_s;
        Ok(())
    }

    /// The physics step [s].
    pub fn physics_step_s(&self) -> f64 {
        self.h_s
    }

    /// Some gear point within reach of the ground, or a wheel on it (never without a gear).
    fn near_ground(&self) -> bool {
        self.gear
            .as_ref()
            .is_some_and(|g| g.near(&self.x) || g.state.on_ground())
    }

    /// Advances by `dt_s` [s] holding `cmd` (sanitised: clamped, non-finite channels neutral),
    /// in RK4 sub-steps of at most the physics step. Once crashed, nothing moves. A non-finite
    /// or non-positive `dt_s` does nothing.
    pub fn step(&mut self, cmd: &ActuatorCommand, dt_s: f64) {
        if self.crashed || !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let cmd = cmd.sanitized();
        let n = substeps(dt_s, self.h_s);
        let h = dt_s / n as f64;
        for _ in 0..n {
            match self.ground_h_s {
                // Near the ground the gear's springs and friction get their own, shorter step.
                Some(hg) if hg < h && self.near_ground() => {
                    let m = substeps(h, hg);
                    for _ in 0..m {
                        self.physics_step(&cmd, h / m as f64);
                        if self.crashed {
                            break;
                        }
                    }
                }
                _ => self.physics_step(&cmd, h),
            }
            if self.crashed {
                break;
            }
        }
        self.update_outputs();
    }

    /// One RK4 step of `h` [s]: actuators, wind, then the rigid body, each RK4 stage with the
    /// actuators where they are at its time (start, middle, end of the step: two exact
    /// half-steps of the actuator model), the wind held.
    pub fn physics_step(&mut self, cmd: &ActuatorCommand, h: f64) {
        if self.crashed {
            return;
        }
        let act_start = self.act;
        self.act_model.step(&self.af, &mut self.act, cmd, 0.5 * h);
        let act_mid = self.act;
        self.act_model.step(&self.af, &mut self.act, cmd, 0.5 * h);
        if let Some(g) = &self.gear {
            // Nose-wheel steering is linked to the rudder (after its actuator): positive yaw
            // command = trailing edge left = nose right = steer right.
            let yaw = -self.act.surfaces.rudder_rad / self.af.actuators.rudder_max_rad;
            self.ground_in = GroundInputs {
                steer_rad: g.params.max_steer_rad * yaw.clamp(-1.0, 1.0),
                brake: cmd.brake,
            };
        }
        let alt = -self.x[2];
        // Density once per step: altitude changes by decimetres in 4 ms.
        let rho = self.density_kgpm3(alt);
        match self.gust_h_s {
            None => {
                let g = self.dryden.step(h, alt, self.state.airspeed_mps);
                self.gust_body = Vector3::new(g[0], g[1], g[2]);
            }
            Some(gh) => {
                // Every grid point t_k = k gh inside this step's [t, t + h) (to half a step:
                // the time is a sum of steps), the last one's gust held through the step.
                while (self.gust_samples as f64) * gh < self.time_s + 0.5 * h {
                    let g = self.dryden.step(gh, alt, self.state.airspeed_mps);
                    self.gust_body = Vector3::new(g[0], g[1], g[2]);
                    self.gust_samples += 1;
                }
            }
        }
        let (af, inertia, act_end, wind_ned, gust, gear, g_in, memo) = (
            &self.af,
            &self.inertia,
            &self.act,
            self.steady_wind_ned,
            self.gust_body,
            &self.gear,
            self.ground_in,
            self.forces_memo.take(),
        );
        let next = rk4_staged(&self.x, h, |stage, x| {
            let act = match stage {
                Stage::Start => &act_start,
                Stage::Middle => &act_mid,
                Stage::End => act_end,
            };
            let r_nb = rigid_body::rotation_nb(x);
            let wind_body = r_nb.transpose() * wind_ned + gust;
            // model::state_derivative_rotated, the force and moment from the memo if they are
            // in it (the first stage only: the others are at new states).
            let v_air = Vector3::new(x[3], x[4], x[5]) - wind_body;
            let w = Vector3::new(x[10], x[11], x[12]);
            let remembered = match (stage, &memo) {
                (Stage::Start, Some(mm)) => mm.get(&v_air, &w, rho, act),
                _ => None,
            };
            let (f, m) = remembered.unwrap_or_else(|| {
                model::forces_moments(af, rho, &v_air, &w, &act.surfaces, act.throttle)
            });
            let mut d = model::state_derivative_from_forces(af, inertia, x, &r_nb, &f, &m);
            if let Some(g) = gear.as_ref().filter(|g| g.near(x)) {
                // The rigid-body equations are linear in force and moment: add the ground's.
                let (f, m) = g.state.forces(&g.params, x, &r_nb, &g_in);
                let dv = f / inertia.mass_kg;
                let dw = inertia.j_inv * m;
                for k in 0..3 {
                    d[3 + k] += dv[k];
                    d[10 + k] += dw[k];
                }
            }
            d
        });
        self.time_s += h;
        if next.iter().any(|v| !v.is_finite()) {
            // Numerical blow-up: final, like a crash, with the last good state kept.
            self.crashed = true;
            self.crash_reason = Some(CrashReason::NumericalBlowUp);
            return;
        }
        self.x = next;
        rigid_body::normalize_quaternion(&mut self.x);
        if let Some(g) = self.gear.as_mut() {
            if g.near(&self.x) || g.state.on_ground() {
                let r_nb = rigid_body::rotation_nb(&self.x);
                if let Some(why) = g.state.update(&g.params, &self.x, &r_nb, &self.ground_in) {
                    self.crashed = true;
                    self.crash_reason = Some(why);
                    return;
                }
            }
        }
        if self.x[2] >= 0.0 {
            // The CG at the ground (ground at NED down = 0): a crash, final for the run.
            self.x[2] = 0.0;
            self.crashed = true;
            self.crash_reason = Some(CrashReason::GroundContact);
        }
    }

    /// `atmosphere::density_kgpm3(alt_m)`, remembered for the last altitude asked.
    fn density_kgpm3(&mut self, alt_m: f64) -> f64 {
        let (alt, rho) = self.density_memo;
        if alt.to_bits() == alt_m.to_bits() {
            return rho;
        }
        let rho = atmosphere::density_kgpm3(alt_m);
        self.density_memo = (alt_m, rho);
        rho
    }

    fn update_outputs(&mut self) {
        let body = rigid_body::unpack(&self.x);
        let r_nb = rigid_body::rotation_nb(&self.x);
        let wind_body = r_nb.transpose() * self.steady_wind_ned + self.gust_body;
        let v_air = body.vel_body_mps - wind_body;
        let ad = AirData::from_body(&v_air);
        let rho = self.density_kgpm3(-self.x[2]);
        let (mut f, m) = model::forces_moments_air(
            &self.af,
            rho,
            &ad,
            &body.omega_body_radps,
            &self.act.surfaces,
            self.act.throttle,
        );
        self.forces_memo = Some(ForcesMemo {
            v_air_body_mps: v_air,
            omega_body_radps: body.omega_body_radps,
            rho_kgpm3: rho,
            surfaces: self.act.surfaces,
            throttle: self.act.throttle,
            force_n: f,
            moment_nm: m,
        });
        let mut on_ground = false;
        if let Some(g) = self.gear.as_ref().filter(|g| g.near(&self.x)) {
            // The ground's reaction is a non-gravitational force: the accelerometer feels it.
            f += g.state.forces(&g.params, &self.x, &r_nb, &self.ground_in).0;
            on_ground = g.state.on_ground();
        }
        self.state = SimState {
            time_s: self.time_s,
            body,
            vel_ned_mps: r_nb * body.vel_body_mps,
            // Accelerometer: non-gravitational force (aero, thrust, gear) per unit mass (after
            // a crash, the last such force; the impact itself is not modelled).
            specific_force_body_mps2: f / self.inertia.mass_kg,
            airspeed_mps: ad.airspeed_mps,
            alpha_rad: ad.alpha_rad,
            beta_rad: ad.beta_rad,
            wind_ned_mps: self.steady_wind_ned + r_nb * self.gust_body,
            air_density_kgpm3: rho,
            surfaces: self.act.surfaces,
            throttle: self.act.throttle,
            on_ground,
            crashed: self.crashed,
        };
    }

    /// The current state.
    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// Why the run ended, once crashed.
    pub fn crash_reason(&self) -> Option<&CrashReason> {
        self.crash_reason.as_ref()
    }

    /// Some main wheel touches the ground (for touchdown detection: `SimState::on_ground` is
    /// any wheel).
    pub fn mains_on_ground(&self) -> bool {
        self.gear
            .as_ref()
            .is_some_and(|g| g.state.mains_on_ground())
    }

    /// Each wheel's name and normal force [N] now (empty without a `[ground]` section).
    pub fn wheel_loads_n(&self) -> Vec<(String, f64)> {
        let Some(g) = &self.gear else {
            return Vec::new();
        };
        let r_nb = rigid_body::rotation_nb(&self.x);
        let loads = g.state.normal_loads(&g.params, &self.x, &r_nb);
        g.params
            .gear
            .iter()
            .map(|w| w.name.clone())
            .zip(loads)
            .collect()
    }

    /// Puts the rigid body at `body` (tests and tools: a drop, a roll at speed), friction
    /// anchors at the wheels that touch there; the actuators, wind and time are kept.
    pub fn place(&mut self, body: &crate::RigidBodyState) {
        self.x = rigid_body::pack(body);
        if let Some(g) = self.gear.as_mut() {
            let r_nb = rigid_body::rotation_nb(&self.x);
            g.state.settle(&g.params, &self.x, &r_nb);
        }
        self.update_outputs();
    }

    /// The airframe flown.
    pub fn airframe(&self) -> &Airframe {
        &self.af
    }

    /// The initial trim solution.
    pub fn trim(&self) -> &TrimResult {
        &self.trim
    }

    /// The normalised command that holds the initial trim.
    pub fn trim_command(&self) -> ActuatorCommand {
        self.trim_cmd
    }
}

/// Equal steps of at most `h_max` [s] that make up `dt` [s] (at least one).
fn substeps(dt: f64, h_max: f64) -> u64 {
    ((dt / h_max) - 1e-9).ceil().max(1.0) as u64
}

fn placeholder_state() -> SimState {
    SimState {
        time_s: 0.0,
        body: rigid_body::unpack(&[
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ]),
        vel_ned_mps: Vector3::zeros(),
        specific_force_body_mps2: Vector3::zeros(),
        airspeed_mps: 0.0,
        alpha_rad: 0.0,
        beta_rad: 0.0,
        wind_ned_mps: Vector3::zeros(),
        air_density_kgpm3: atmosphere::RHO0_KGPM3,
        surfaces: Default::default(),
        throttle: 0.0,
        on_ground: false,
        crashed: false,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn helix() -> (Airframe, Scenario) {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let sc = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
        let af = Airframe::load(&root.join("configs/airframes/cessna182.toml")).unwrap();
        (af, sc)
    }

    #[test]
    fn the_remembered_forces_fly_the_same_bits_as_computing_them() {
        // The first RK4 stage takes the outputs' force and moment when its inputs are the
        // same bits: a simulator that forgets them before every step must fly identically,
        // with the memo hit on every step (no turbulence, so the wind is unchanged).
        let (af, sc) = helix();
        let mut a = Simulator::new(af.clone(), &sc).unwrap();
        let mut b = Simulator::new(af, &sc).unwrap();
        for k in 0..2000 {
            let t = k as f64 * 0.004;
            let cmd = ActuatorCommand {
                roll: 0.3 * (0.7 * t).sin(),
                pitch: 0.1 * (1.3 * t).cos(),
                yaw: 0.05,
                throttle: 0.5 + 0.2 * (0.5 * t).sin(),
                brake: 0.0,
            };
            // What the first stage will ask for, computed as the stage computes it.
            let r_nb = rigid_body::rotation_nb(&a.x);
            let wind_body = r_nb.transpose() * a.steady_wind_ned + a.gust_body;
            let v_air = Vector3::new(a.x[3], a.x[4], a.x[5]) - wind_body;
            let w = Vector3::new(a.x[10], a.x[11], a.x[12]);
            let rho = atmosphere::density_kgpm3(-a.x[2]);
            if k > 0 {
                let hit = a.forces_memo.as_ref().unwrap().get(&v_air, &w, rho, &a.act);
                assert!(hit.is_some(), "tick {k}: memo missed");
            }
            b.forces_memo = None;
            a.step(&cmd, 0.004);
            b.step(&cmd, 0.004);
            assert_eq!(a.x, b.x, "tick {k}");
            assert_eq!(a.state(), b.state(), "tick {k}");
        }
        // A different input is a miss, not a stale answer.
        let mut act = a.act;
        act.throttle = f64::from_bits(act.throttle.to_bits() ^ 1);
        let mm = a.forces_memo.as_ref().unwrap();
        assert!(mm
            .get(&mm.v_air_body_mps, &mm.omega_body_radps, mm.rho_kgpm3, &act)
            .is_none());
    }
}
