//! AUTO.RTL's reference: climb or descend to RTL_RETURN_ALT above home while flying home, then
//! loiter over home at NAV_LOITER_RAD. (PX4 returns at its current altitude when already above
//! RTL_RETURN_ALT; ndscd returns at RTL_RETURN_ALT either way.)
//!
//! One orbit vector field does both: far from home it points at home (B&M eq. 10.14 tends to the
//! bearing to the centre), near it it settles onto the circle. "Arrived" is the leader getting
//! onto the circle ([`OrbitProgress`]).

use nalgebra::Vector2;

use super::mission::{MissionContext, NavParams};
use super::path::{Leader, OrbitProgress, PathTarget, PosVel};
use super::Reference;

/// The RTL circle and altitude (up) [m] for `ctx` and `p`.
pub fn rtl_orbit(ctx: &MissionContext, p: &NavParams) -> (PathTarget, f64) {
    let home = Vector2::new(ctx.home_ned_m.x, ctx.home_ned_m.y);
    (
        PathTarget::Orbit {
            center_ne_m: home,
            radius_m: p.loiter_radius_m(None, p.cruise_speed_mps),
            clockwise: true,
        },
        -ctx.home_ned_m.z + p.rtl_return_alt_m,
    )
}

/// The RTL reference generator.
#[derive(Clone, Debug)]
pub struct Rtl {
    leader: Leader,
    target: PathTarget,
    alt_m: f64,
    params: NavParams,
    progress: OrbitProgress,
}

impl Rtl {
    /// Starts at `t_s` [s] from `start` (the reference flown until now, for continuity).
    pub fn new(start: &Reference, t_s: f64, ctx: &MissionContext, params: NavParams) -> Self {
        let (target, alt_m) = rtl_orbit(ctx, &params);
        Self {
            leader: Leader::from_reference(start, t_s, &params.limits),
            target,
            alt_m,
            params,
            progress: OrbitProgress::default(),
        }
    }

    /// The same return (its circle and altitude) restarted at `t_s` [s] from `start` (the
    /// navigator's leash): a return to a rally point stays one.
    pub fn restart(&self, start: &Reference, t_s: f64, params: NavParams) -> Self {
        Self {
            leader: Leader::from_reference(start, t_s, &params.limits),
            target: self.target,
            alt_m: self.alt_m,
            params,
            progress: OrbitProgress::default(),
        }
    }

    /// Whether the aircraft's reference is on the circle over home.
    pub fn arrived(&self) -> bool {
        self.progress.on_since_s.is_some()
    }

    /// Advances to `t_s`; returns the reference and whether it arrived home on this step.
    pub fn step(&mut self, t_s: f64, _vehicle: &PosVel) -> (Reference, bool) {
        let was = self.arrived();
        self.leader.advance(
            t_s,
            &self.target,
            self.params.cruise_speed_mps,
            self.alt_m,
            &self.params.limits,
        );
        self.progress.update(&self.leader, &self.target);
        (self.leader.reference(), !was && self.arrived())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::geo::GeoOrigin;
    use nalgebra::Vector3;

    #[test]
    fn goes_home_at_the_return_altitude_and_loiters() {
        let ctx = MissionContext {
            origin: GeoOrigin::default(),
            home_ned_m: Vector3::new(0.0, 0.0, 0.0),
        };
        let p = NavParams {
            nav_loiter_rad_m: 350.0,
            limits: crate::guidance::path::LeaderLimits::new(45f64.to_radians(), 4.0, 6.0),
            ..NavParams::default()
        };
        let start = Reference {
            pos_ned_m: Vector3::new(1500.0, -900.0, -60.0),
            vel_ned_mps: Vector3::new(25.0, 0.0, 0.0),
            ..Reference::default()
        };
        let mut rtl = Rtl::new(&start, 0.0, &ctx, p);
        let v = PosVel::default();
        let mut arrived_at = None;
        let mut closest = f64::INFINITY;
        for k in 1..=40_000 {
            let t = k as f64 * 0.01;
            let (r, now) = rtl.step(t, &v);
            closest = closest.min(r.pos_ned_m.xy().norm());
            if now {
                arrived_at = Some(t);
            }
        }
        let t = arrived_at.expect("arrived");
        // 1750 m less the 350 m radius, at no more than 50 m/s (starting at 25): > 28 s.
        assert!(t > 28.0 && t < 60.0, "{t}");
        let (r, _) = rtl.step(400.01, &v);
        let d = r.pos_ned_m.xy().norm();
        assert!((d - p.nav_loiter_rad_m).abs() < 2.0, "{d}");
        assert!((-r.pos_ned_m.z - p.rtl_return_alt_m).abs() < 0.5);
        assert!(
            closest > p.nav_loiter_rad_m * 0.8,
            "approaches the circle, not the centre"
        );
    }
}
