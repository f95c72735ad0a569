//! Ground contact on the flat ground NED down = 0: landing-gear wheels as spring-dampers with
//! rolling, braking and side friction, nose-wheel steering, and strike points (tail, wing
//! tips, propeller tip) whose touching is a crash. Pure: the airframe's `[ground]` section in,
//! forces and moments about the centre of gravity out.
//!
//! Per wheel (a body-fixed contact point at the tyre's bottom with the strut extended):
//! - normal force `F_n = max(0, k d + c d')` along NED up, `d` the point's depth below the
//!   ground (its NED down coordinate) and `d'` its rate; no suction;
//! - tangential force in the wheel's ground axes (heading of the wheel's rolling direction,
//!   steered for the nose wheel, and its right): an elasto-plastic friction element
//!   ("bristle") per axis, `F = clamp(-k_t s - c_t v, -mu F_n, mu F_n)`, `s` the contact
//!   point's offset from an anchor on the ground and `v` its velocity. Below the friction limit
//!   the wheel sticks (a parked, braked aircraft does not creep); at the limit it slides with
//!   Coulomb friction. `mu` is along the wheel `mu_rolling + brake (mu_brake - mu_rolling)`
//!   (brakes on the main wheels only), across it `mu_side`. The anchors are the only state
//!   outside the rigid body: held during an RK4 step, moved after it ([`GroundState::update`])
//!   so that the offset never exceeds the friction limit (the plastic part).
//!
//! Crash criteria ([`GroundState::update`] reports the first): a strike point below the
//! ground; a strut compressed beyond its limit; a rollover (body z axis above the horizon with
//! a wheel on the ground); a touchdown (first wheel contact after none) sinking faster than
//! `sink_rate_max_mps`.
// Untrusted bytes (files) arrive here through the airframe loader: never panic.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Deserialize;

use crate::rigid_body::StateVec;

/// Which wheel: the nose wheel steers, the main wheels brake.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum GearRole {
    /// Steerable nose wheel (no brake).
    Nose,
    /// Braked main wheel (not steered).
    Main,
}

/// One landing-gear wheel (`[[ground.gear]]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gear {
    /// Name (for crash reports).
    pub name: String,
    /// Nose (steered) or main (braked).
    pub role: GearRole,
    /// Contact point (tyre bottom, strut extended) in body FRD from the CG [m].
    pub pos_body_m: [f64; 3],
    /// Strut spring [N/m].
    pub spring_npm: f64,
    /// Strut damping [N s/m].
    pub damping_nspm: f64,
    /// Compression beyond which the strut fails [m].
    pub compression_max_m: f64,
}

/// A non-gear point whose contact with the ground is a strike (`[[ground.strike]]`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StrikePoint {
    /// Name (for crash reports).
    pub name: String,
    /// Position in body FRD from the CG [m].
    pub pos_body_m: [f64; 3],
}

/// The airframe's `[ground]` section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GroundParams {
    /// Rolling friction coefficient of a free wheel [-].
    pub mu_rolling: f64,
    /// Friction coefficient along a main wheel at full brake [-].
    pub mu_brake: f64,
    /// Side friction coefficient across a wheel [-].
    pub mu_side: f64,
    /// Nose-wheel steering angle at full yaw command [rad].
    pub max_steer_rad: f64,
    /// Tangential stiffness of a wheel's friction element [N/m].
    pub tangential_spring_npm: f64,
    /// Tangential damping of a wheel's friction element [N s/m].
    pub tangential_damping_nspm: f64,
    /// Largest sink rate at touchdown the gear survives [m/s].
    pub sink_rate_max_mps: f64,
    /// The wheels.
    pub gear: Vec<Gear>,
    /// The strike points.
    #[serde(default)]
    pub strike: Vec<StrikePoint>,
}

impl GroundParams {
    /// Checks the section; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("`ground.{name}` must be finite and > 0, got {v}"))
            }
        };
        pos("mu_rolling", self.mu_rolling)?;
        pos("mu_brake", self.mu_brake)?;
        pos("mu_side", self.mu_side)?;
        pos("max_steer_rad", self.max_steer_rad)?;
        pos("tangential_spring_npm", self.tangential_spring_npm)?;
        pos("tangential_damping_nspm", self.tangential_damping_nspm)?;
        pos("sink_rate_max_mps", self.sink_rate_max_mps)?;
        if self.mu_brake < self.mu_rolling {
            return Err("`ground.mu_brake` must be >= `ground.mu_rolling`".into());
        }
        if self.gear.len() < 3 {
            return Err("`ground.gear` needs at least three wheels".into());
        }
        for g in &self.gear {
            pos("gear.spring_npm", g.spring_npm)?;
            pos("gear.damping_nspm", g.damping_nspm)?;
            pos("gear.compression_max_m", g.compression_max_m)?;
            if g.pos_body_m.iter().any(|v| !v.is_finite()) {
                return Err(format!(
                    "`ground.gear` {}: pos_body_m must be finite",
                    g.name
                ));
            }
        }
        if self
            .strike
            .iter()
            .any(|s| s.pos_body_m.iter().any(|v| !v.is_finite()))
        {
            return Err("`ground.strike`: pos_body_m must be finite".into());
        }
        Ok(())
    }

    /// Distance of the farthest contact or strike point from the CG [m]: with the CG higher
    /// than this above the ground nothing can touch.
    pub fn reach_m(&self) -> f64 {
        self.gear
            .iter()
            .map(|g| g.pos_body_m)
            .chain(self.strike.iter().map(|s| s.pos_body_m))
            .map(|p| Vector3::from(p).norm())
            .fold(0.0, f64::max)
    }
}

/// Why the ground ended the run.
#[derive(Clone, Debug, PartialEq)]
pub enum CrashReason {
    /// The centre of gravity reached the ground (the only criterion without a `[ground]`).
    GroundContact,
    /// A non-gear point touched (tail, wing tip, propeller).
    Strike(String),
    /// A strut compressed beyond its limit [m].
    StrutBottomed(String, f64),
    /// Upside down with a wheel on the ground.
    Rollover,
    /// Touchdown sink rate beyond the limit [m/s].
    HardLanding(f64),
    /// The integration produced non-finite numbers.
    NumericalBlowUp,
}

impl std::fmt::Display for CrashReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::GroundContact => write!(f, "ground contact"),
            Self::Strike(n) => write!(f, "{n} strike"),
            Self::StrutBottomed(n, d) => write!(f, "{n} strut bottomed ({d:.3} m)"),
            Self::Rollover => write!(f, "rollover"),
            Self::HardLanding(v) => write!(f, "hard landing (sink {v:.2} m/s)"),
            Self::NumericalBlowUp => write!(f, "numerical blow-up"),
        }
    }
}

/// The ground's inputs held over one physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GroundInputs {
    /// Nose-wheel steering angle, positive nose right [rad].
    pub steer_rad: f64,
    /// Brake [0, 1].
    pub brake: f64,
}

/// The state of the ground model besides the rigid body: one friction anchor per wheel.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundState {
    /// Anchor north/east of each wheel on the ground [m], `None` while the wheel is airborne.
    anchors: Vec<Option<Vector2<f64>>>,
    /// Some wheel touched at the end of the last step.
    on_ground: bool,
    /// Some main wheel touched at the end of the last step.
    mains_on_ground: bool,
}

/// Depth below the ground [m] and velocity NED [m/s] of body point `r_b`.
fn point_kinematics(
    x: &StateVec,
    r_nb: &Matrix3<f64>,
    r_b: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let pos = Vector3::new(x[0], x[1], x[2]) + r_nb * r_b;
    let v = Vector3::new(x[3], x[4], x[5]);
    let w = Vector3::new(x[10], x[11], x[12]);
    (pos, r_nb * (v + w.cross(r_b)))
}

/// The wheel's rolling direction and its right in the ground plane (unit, NE).
fn wheel_axes(r_nb: &Matrix3<f64>, steer_rad: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (s, c) = steer_rad.sin_cos();
    let h3 = r_nb * Vector3::new(c, s, 0.0);
    let h = Vector2::new(h3.x, h3.y);
    let n = h.norm();
    // Nose straight up or down: any horizontal direction will do (the aircraft is crashing).
    let h = if n > 1e-9 {
        h / n
    } else {
        Vector2::new(1.0, 0.0)
    };
    (h, Vector2::new(-h.y, h.x))
}

impl GroundState {
    /// No wheel on the ground.
    pub fn new(p: &GroundParams) -> Self {
        Self {
            anchors: vec![None; p.gear.len()],
            on_ground: false,
            mains_on_ground: false,
        }
    }

    /// Some wheel touches.
    pub fn on_ground(&self) -> bool {
        self.on_ground
    }

    /// Some main wheel touches.
    pub fn mains_on_ground(&self) -> bool {
        self.mains_on_ground
    }

    /// Ground force and moment about the CG in body axes [N], [N m] at state `x` with the
    /// anchors held (the function the RK4 derivative adds).
    pub fn forces(
        &self,
        p: &GroundParams,
        x: &StateVec,
        r_nb: &Matrix3<f64>,
        u: &GroundInputs,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let mut f_b = Vector3::zeros();
        let mut m_b = Vector3::zeros();
        for (g, anchor) in p.gear.iter().zip(&self.anchors) {
            let r_b = Vector3::from(g.pos_body_m);
            let (pos, vel) = point_kinematics(x, r_nb, &r_b);
            if pos.z <= 0.0 {
                continue;
            }
            let f_n = (g.spring_npm * pos.z + g.damping_nspm * vel.z).max(0.0);
            let (steer, brake) = match g.role {
                GearRole::Nose => (u.steer_rad, 0.0),
                GearRole::Main => (0.0, u.brake),
            };
            let (h, l) = wheel_axes(r_nb, steer);
            let ne = Vector2::new(pos.x, pos.y);
            let s = anchor.map_or_else(Vector2::zeros, |a| ne - a);
            let v = Vector2::new(vel.x, vel.y);
            let mu_long = p.mu_rolling + brake * (p.mu_brake - p.mu_rolling);
            let axis = |dir: &Vector2<f64>, mu: f64| {
                let lim = mu * f_n;
                (-p.tangential_spring_npm * s.dot(dir) - p.tangential_damping_nspm * v.dot(dir))
                    .clamp(-lim, lim)
            };
            let t = h * axis(&h, mu_long) + l * axis(&l, p.mu_side);
            let f_ned = Vector3::new(t.x, t.y, -f_n);
            let f = r_nb.transpose() * f_ned;
            f_b += f;
            m_b += r_b.cross(&f);
        }
        (f_b, m_b)
    }

    /// After a physics step to state `x`: moves the anchors (plastic slip, new contacts,
    /// lift-offs) and checks the crash criteria (the touchdown sink rate is the CG's).
    pub fn update(
        &mut self,
        p: &GroundParams,
        x: &StateVec,
        r_nb: &Matrix3<f64>,
        u: &GroundInputs,
    ) -> Option<CrashReason> {
        let was_on_ground = self.on_ground;
        self.on_ground = false;
        self.mains_on_ground = false;
        let mut crash = None;
        for (g, anchor) in p.gear.iter().zip(self.anchors.iter_mut()) {
            let r_b = Vector3::from(g.pos_body_m);
            let (pos, vel) = point_kinematics(x, r_nb, &r_b);
            if pos.z <= 0.0 {
                *anchor = None;
                continue;
            }
            self.on_ground = true;
            self.mains_on_ground |= g.role == GearRole::Main;
            if pos.z > g.compression_max_m && crash.is_none() {
                crash = Some(CrashReason::StrutBottomed(g.name.clone(), pos.z));
            }
            let ne = Vector2::new(pos.x, pos.y);
            let Some(a) = anchor.as_mut() else {
                *anchor = Some(ne);
                continue;
            };
            let f_n = (g.spring_npm * pos.z + g.damping_nspm * vel.z).max(0.0);
            let (steer, brake) = match g.role {
                GearRole::Nose => (u.steer_rad, 0.0),
                GearRole::Main => (0.0, u.brake),
            };
            let (h, l) = wheel_axes(r_nb, steer);
            let mu_long = p.mu_rolling + brake * (p.mu_brake - p.mu_rolling);
            let s = ne - *a;
            let lim = |mu: f64| mu * f_n / p.tangential_spring_npm;
            let s_h = s.dot(&h).clamp(-lim(mu_long), lim(mu_long));
            let s_l = s.dot(&l).clamp(-lim(p.mu_side), lim(p.mu_side));
            *a = ne - (h * s_h + l * s_l);
        }
        for sp in &p.strike {
            let (pos, _) = point_kinematics(x, r_nb, &Vector3::from(sp.pos_body_m));
            if pos.z > 0.0 && crash.is_none() {
                crash = Some(CrashReason::Strike(sp.name.clone()));
            }
        }
        // R_nb[(2, 2)]: the body z axis' NED down component; negative = upside down.
        if self.on_ground && r_nb[(2, 2)] < 0.0 && crash.is_none() {
            crash = Some(CrashReason::Rollover);
        }
        let v = Vector3::new(x[3], x[4], x[5]);
        let sink = (r_nb * v).z;
        if self.on_ground && !was_on_ground && sink > p.sink_rate_max_mps && crash.is_none() {
            crash = Some(CrashReason::HardLanding(sink));
        }
        crash
    }

    /// Each wheel's normal force [N] at state `x` (0 when airborne), in `p.gear`'s order.
    pub fn normal_loads(&self, p: &GroundParams, x: &StateVec, r_nb: &Matrix3<f64>) -> Vec<f64> {
        p.gear
            .iter()
            .map(|g| {
                let (pos, vel) = point_kinematics(x, r_nb, &Vector3::from(g.pos_body_m));
                if pos.z <= 0.0 {
                    0.0
                } else {
                    (g.spring_npm * pos.z + g.damping_nspm * vel.z).max(0.0)
                }
            })
            .collect()
    }

    /// Sets the anchors at the wheels' current contact points (a start at rest).
    pub fn settle(&mut self, p: &GroundParams, x: &StateVec, r_nb: &Matrix3<f64>) {
        self.on_ground = false;
        self.mains_on_ground = false;
        for (g, anchor) in p.gear.iter().zip(self.anchors.iter_mut()) {
            let (pos, _) = point_kinematics(x, r_nb, &Vector3::from(g.pos_body_m));
            *anchor = (pos.z > 0.0).then(|| Vector2::new(pos.x, pos.y));
            self.on_ground |= pos.z > 0.0;
            self.mains_on_ground |= pos.z > 0.0 && g.role == GearRole::Main;
        }
    }
}

/// Static equilibrium on the gear (springs only, no aero, no thrust): the CG's NED down
/// coordinate [m] and pitch [rad] at which the wheels carry `weight_n` [N] with no pitching
/// moment, for wings level (the gear is assumed symmetric about the body x-z plane). Newton's
/// method on the two residuals from the strut-extended touch point; `None` if it does not
/// converge (e.g. fewer than two wheels along x).
pub fn static_equilibrium(p: &GroundParams, weight_n: f64) -> Option<(f64, f64)> {
    let residual = |pd: f64, theta: f64| {
        let (st, ct) = theta.sin_cos();
        let mut fz = -weight_n;
        let mut my = 0.0;
        for g in &p.gear {
            let [xb, _, zb] = g.pos_body_m;
            // Depth of the wheel: pd + (-sin(theta) x + cos(theta) z) for roll 0.
            let depth = pd - st * xb + ct * zb;
            if depth > 0.0 {
                let f = g.spring_npm * depth;
                fz += f;
                // Vertical force up (NED -f) at the wheel; pitch moment about the CG in body
                // y: r x F with F_b = R^T (0, 0, -f) = (f sin(theta), 0, -f cos(theta)).
                let fb = Vector3::new(f * st, 0.0, -f * ct);
                my += Vector3::new(xb, 0.0, zb).cross(&fb).y;
            }
        }
        Vector2::new(fz, my)
    };
    // Start with every wheel 5 cm or more into its strut (all in contact: a smooth residual).
    let zmin = p
        .gear
        .iter()
        .map(|g| g.pos_body_m[2])
        .fold(f64::MAX, f64::min);
    let mut z = Vector2::new(-zmin + 0.05, 0.0);
    for _ in 0..100 {
        let r = residual(z.x, z.y);
        if r.x.abs() < 1e-6 * weight_n && r.y.abs() < 1e-6 * weight_n {
            return Some((z.x, z.y));
        }
        let e = 1e-7;
        let j = nalgebra::Matrix2::from_columns(&[
            (residual(z.x + e, z.y) - r) / e,
            (residual(z.x, z.y + e) - r) / e,
        ]);
        let dz = j.lu().solve(&(-r))?;
        z += dz.map(|d| d.clamp(-0.05, 0.05));
    }
    None
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;
    use crate::rigid_body::{self, pack};
    use crate::RigidBodyState;
    use nalgebra::UnitQuaternion;

    fn params() -> GroundParams {
        let gear = |name: &str, role, pos| Gear {
            name: name.into(),
            role,
            pos_body_m: pos,
            spring_npm: 50_000.0,
            damping_nspm: 5_000.0,
            compression_max_m: 0.2,
        };
        GroundParams {
            mu_rolling: 0.02,
            mu_brake: 0.5,
            mu_side: 0.8,
            max_steer_rad: 0.17,
            tangential_spring_npm: 1e5,
            tangential_damping_nspm: 1e4,
            sink_rate_max_mps: 3.0,
            gear: vec![
                gear("nose", GearRole::Nose, [1.5, 0.0, 1.0]),
                gear("left", GearRole::Main, [-0.5, -1.0, 1.0]),
                gear("right", GearRole::Main, [-0.5, 1.0, 1.0]),
            ],
            strike: vec![StrikePoint {
                name: "tail".into(),
                pos_body_m: [-4.0, 0.0, 0.5],
            }],
        }
    }

    fn state(pd: f64, theta: f64, vel_body: Vector3<f64>) -> StateVec {
        pack(&RigidBodyState {
            pos_ned_m: Vector3::new(0.0, 0.0, pd),
            vel_body_mps: vel_body,
            q_nb: UnitQuaternion::from_euler_angles(0.0, theta, 0.0),
            omega_body_radps: Vector3::zeros(),
        })
    }

    #[test]
    fn nothing_touches_far_above_and_reach_bounds_the_points() {
        let p = params();
        let x = state(-10.0, 0.0, Vector3::zeros());
        let gs = GroundState::new(&p);
        let (f, m) = gs.forces(
            &p,
            &x,
            &rigid_body::rotation_nb(&x),
            &GroundInputs::default(),
        );
        assert_eq!((f, m), (Vector3::zeros(), Vector3::zeros()));
        let tail: f64 = Vector3::new(-4.0, 0.0, 0.5).norm();
        assert!((p.reach_m() - tail).abs() < 1e-12);
    }

    #[test]
    fn equilibrium_carries_the_weight_with_moment_balance() {
        let p = params();
        let w = 10_000.0;
        let (pd, theta) = static_equilibrium(&p, w).unwrap();
        let x = state(pd, theta, Vector3::zeros());
        let r = rigid_body::rotation_nb(&x);
        let mut gs = GroundState::new(&p);
        gs.settle(&p, &x, &r);
        let (f, m) = gs.forces(&p, &x, &r, &GroundInputs::default());
        // The ground's force in NED: straight up, the weight.
        let f_ned = r * f;
        assert!((f_ned.z + w).abs() < 1e-3 * w, "{f_ned}");
        assert!(f_ned.xy().norm() < 1e-6 * w);
        assert!(m.norm() < 1e-3 * w, "{m}");
        assert!(gs.on_ground() && gs.mains_on_ground());
        // Lever rule about the CG with the wheels' horizontal distances at this pitch (body
        // point (x, z) lies x cos(theta) + z sin(theta) ahead of the CG): nose 1.5 m and
        // mains 0.5 m behind at theta = 0.
        let (st, ct) = theta.sin_cos();
        let (a_nose, a_main) = (1.5 * ct + st, -0.5 * ct + st);
        let expected = -a_main / (a_nose - a_main);
        let nose = 50_000.0 * (pd - st * 1.5 + ct * 1.0);
        assert!(
            (nose / w - expected).abs() < 1e-5,
            "nose share {} vs {expected}",
            nose / w
        );
        assert!(
            theta > 0.0 && expected < 0.25,
            "the stiffer-loaded mains sit lower"
        );
    }

    #[test]
    fn strike_bottoming_rollover_and_hard_landing_are_reported() {
        let p = params();
        let u = GroundInputs::default();
        let check = |x: StateVec, was: bool| {
            let mut gs = GroundState::new(&p);
            gs.on_ground = was;
            gs.update(&p, &x, &rigid_body::rotation_nb(&x), &u)
        };
        // Tail down 30 deg nose up, CG 1 m up: the tail (4 m aft) is 1.5 m below ground.
        assert!(matches!(
            check(state(-1.0, 0.5, Vector3::zeros()), true),
            Some(CrashReason::Strike(n)) if n == "tail"
        ));
        // Level, 0.25 m into the ground: the struts (limit 0.2 m) bottom.
        assert!(matches!(
            check(state(-0.75, 0.0, Vector3::zeros()), true),
            Some(CrashReason::StrutBottomed(..))
        ));
        // Touchdown sinking 4 m/s (limit 3): hard landing; already rolling: nothing.
        let sinking = state(-0.95, 0.0, Vector3::new(0.0, 0.0, 4.0));
        assert!(matches!(check(sinking, false), Some(CrashReason::HardLanding(v)) if v > 3.9));
        assert_eq!(check(sinking, true), None);
        // Upside down with a wheel touching: rollover. A wheel above the CG in body axes
        // (z = -1 m) is 0.1 m deep when the aircraft is inverted with its CG 0.9 m up.
        let mut p3 = p.clone();
        p3.strike.clear();
        p3.gear[0].pos_body_m = [0.0, 0.0, -1.0];
        p3.gear[0].compression_max_m = 10.0;
        let mut x = state(-0.9, 0.0, Vector3::zeros());
        let q = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
        let q = q.quaternion();
        x[6..10].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        let mut gs = GroundState::new(&p3);
        gs.on_ground = true;
        let r = rigid_body::rotation_nb(&x);
        assert_eq!(gs.update(&p3, &x, &r, &u), Some(CrashReason::Rollover));
    }

    #[test]
    fn braked_wheels_stick_below_the_limit_and_slide_at_it() {
        let p = params();
        let (pd, theta) = static_equilibrium(&p, 10_000.0).unwrap();
        let mut x = state(pd, theta, Vector3::zeros());
        let r = rigid_body::rotation_nb(&x);
        let mut gs = GroundState::new(&p);
        gs.settle(&p, &x, &r);
        let braked = GroundInputs {
            steer_rad: 0.0,
            brake: 1.0,
        };
        let nose_load = 50_000.0 * (pd - theta.sin() * 1.5 + theta.cos() * 1.0);
        let main_load = 10_000.0 - nose_load;
        // Displaced 1 mm forward: the braked mains stick (k_t 1 mm each, under their
        // 0.5 N_main limit); the free nose wheel slides at its rolling friction.
        x[0] += 1e-3;
        let (f, _) = gs.forces(&p, &x, &r, &braked);
        let stick = 2.0 * 1e5 * 1e-3 + 0.02 * nose_load;
        assert!(
            ((r * f).x + stick).abs() < 1e-3 * stick,
            "{} vs {stick}",
            (r * f).x
        );
        // Displaced 1 m forward: every wheel at its friction limit; the update moves the
        // anchors so that the offset is the limit's (plastic slip), not 1 m.
        x[0] += 1.0;
        let (f, _) = gs.forces(&p, &x, &r, &braked);
        let f_limit = 0.5 * main_load + 0.02 * nose_load;
        assert!(
            ((r * f).x + f_limit).abs() < 0.02 * f_limit,
            "{} vs {f_limit}",
            (r * f).x
        );
        gs.update(&p, &x, &r, &braked);
        let (f2, _) = gs.forces(&p, &x, &r, &braked);
        assert!(((r * f2).x - (r * f).x).abs() < 0.02 * f_limit);
        for (g, a) in p.gear.iter().zip(&gs.anchors) {
            let (pos, _) = point_kinematics(&x, &r, &Vector3::from(g.pos_body_m));
            // At most the friction limit's offset, 0.5 N / k_t < 0.04 m, behind the wheel.
            let off = pos.xy() - a.unwrap();
            assert!(off.x > 0.0 && off.norm() < 0.04, "{off}");
        }
    }
}
