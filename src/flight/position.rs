//! Nominal position loop, eq. (19): per NED axis `p' = v`, `v' = u_n` (N = 2, f = 0), flown by
//! NDSC, DSC or BSC, with the output limited to what the airframe can produce.

use nalgebra::Vector3;

use crate::control::{ChainInput, Internals, LawKind, LawParams, ParamError, StrictFeedbackLaw};
use crate::guidance::Reference;

use super::model::FlightLimits;

/// Gain of the climb/descent-rate guard [1/s]: near the climb limit the vertical command may only
/// push back toward the allowed band, at this rate (one second to cancel an excess).
const CLIMB_GUARD_GAIN_PER_S: f64 = 1.0;

/// Output of one position-loop step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionOutput {
    /// Desired inertial acceleration NED, after every limit [m/s^2].
    pub u_n_mps2: Vector3<f64>,
    /// Position error `z_1 = p - p_d` NED [m].
    pub pos_error_m: Vector3<f64>,
    /// Velocity error against the reference `v - p_d'` NED [m/s].
    pub vel_error_mps: Vector3<f64>,
    /// The law's `s` per axis.
    pub s: Vector3<f64>,
    /// The climb guard changed the vertical command.
    pub climb_limited: bool,
}

/// The position loop.
#[derive(Clone, Debug)]
pub struct PositionLoop {
    law: StrictFeedbackLaw<2, 3>,
    k1: f64,
    limits: FlightLimits,
}

impl PositionLoop {
    /// A loop of `kind` with `params` (validated by the law) inside the airframe's `limits`.
    pub fn new(kind: LawKind, params: LawParams, limits: FlightLimits) -> Result<Self, ParamError> {
        let k1 = params.k[0];
        Ok(Self {
            law: StrictFeedbackLaw::new(kind, params)?,
            k1,
            limits,
        })
    }

    /// Takes over `old`'s law state (integrals, filters) when both fly the same law, so new
    /// gains apply without an engage transient; a different law starts fresh (an engage).
    pub fn carry_state_from(&mut self, old: &Self) {
        if old.law.kind() == self.law.kind() {
            let mut law = old.law.clone();
            if law.set_params(self.law.params().clone()).is_ok() {
                self.law = law;
            }
        }
    }

    /// Engage: integrals and filters restart.
    pub fn reset(&mut self) {
        self.law.reset();
    }

    /// The law this loop flies.
    pub fn law_kind(&self) -> LawKind {
        self.law.kind()
    }

    /// The law's internals.
    pub fn internals(&self) -> &Internals<2, 3> {
        self.law.internals()
    }

    /// One tick.
    pub fn step(
        &mut self,
        pos_ned_m: &Vector3<f64>,
        vel_ned_mps: &Vector3<f64>,
        r: &Reference,
        dt_s: f64,
    ) -> PositionOutput {
        // BSC's analytic Phi_1' for the double integrator: Phi_1 = -k_1 (p - p_d) + p_d'.
        let bsc_phi1_dot = -self.k1 * (vel_ned_mps - r.vel_ned_mps) + r.acc_ned_mps2;
        let input = ChainInput {
            x: [*pos_ned_m, *vel_ned_mps],
            f: [Vector3::zeros(); 2],
            xd: r.pos_ned_m,
            xd_dot: r.vel_ned_mps,
            xd_ddot: r.acc_ned_mps2,
            bsc_phi_dot: Some([bsc_phi1_dot, Vector3::zeros()]),
        };
        let mut u = self.law.step(&input, dt_s);
        // Climb/descent guard: beyond the limit, only accelerations back toward it pass. It
        // clips after the law, so the law's anti-windup does not see it: NDSC's down-axis
        // integrals keep integrating while the guard holds the command (docs/CASCADE.md,
        // "envelope"). Passing the band to `StrictFeedbackLaw::step_within` instead freezes
        // them; measured, that moves the acceptance figures (NDSC within 5 m from 11.44 ->
        // 11.94 s, RMS 0.045 -> 0.043 m), so today's order stays the default for now.
        let climb = -vel_ned_mps.z;
        let mut climb_limited = false;
        let u_min = CLIMB_GUARD_GAIN_PER_S * (climb - self.limits.max_climb_mps); // down accel floor
        let u_max = CLIMB_GUARD_GAIN_PER_S * (climb + self.limits.max_descent_mps);
        if u.z < u_min {
            u.z = u_min;
            climb_limited = true;
        } else if u.z > u_max {
            u.z = u_max;
            climb_limited = true;
        }
        let inn = self.law.internals();
        PositionOutput {
            u_n_mps2: u,
            pos_error_m: pos_ned_m - r.pos_ned_m,
            vel_error_mps: vel_ned_mps - r.vel_ned_mps,
            s: inn.s,
            climb_limited,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> FlightLimits {
        FlightLimits {
            max_load_factor: 2.0,
            max_bank_rad: 0.7,
            max_climb_mps: 4.0,
            max_descent_mps: 6.0,
            max_alpha_rad: 0.2,
            min_alpha_rad: -0.1,
        }
    }

    fn params() -> LawParams {
        LawParams {
            k: vec![0.2, 3.0],
            gamma: 0.05,
            phi: 0.5,
            u_max: vec![4.5, 4.5, 3.0],
            ..LawParams::position_loop()
        }
    }

    fn reference() -> Reference {
        Reference {
            pos_ned_m: Vector3::new(0.0, 0.0, -100.0),
            vel_ned_mps: Vector3::new(0.0, 50.0, 0.0),
            ..Reference::default()
        }
    }

    #[test]
    fn output_limited_per_axis_and_integrals_frozen_while_saturated() {
        for kind in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
            let mut l = PositionLoop::new(kind, params(), limits()).unwrap();
            let r = reference();
            // 500 m off on every axis: every component saturates.
            let p = r.pos_ned_m + Vector3::new(-500.0, -500.0, 500.0);
            let mut prev = l.internals().integral;
            let mut frozen_ticks = 0;
            for k in 0..250 {
                let out = l.step(&p, &r.vel_ned_mps, &r, 0.004);
                let u = out.u_n_mps2;
                assert!(
                    u.x.abs() <= 4.5 + 1e-12
                        && u.y.abs() <= 4.5 + 1e-12
                        && u.z.abs() <= 3.0 + 1e-12,
                    "{kind}: {u}"
                );
                let inn = l.internals();
                for (c, _) in inn.saturated.iter().enumerate().filter(|(_, &s)| s) {
                    // Anti-windup: a saturated component's integrals do not move.
                    for (before, now) in prev.iter().zip(&inn.integral) {
                        assert_eq!(before[c], now[c], "{kind} tick {k} axis {c}");
                    }
                    frozen_ticks += 1;
                }
                prev = inn.integral;
            }
            assert!(frozen_ticks > 100, "{kind}: {frozen_ticks}");
        }
    }

    #[test]
    fn climb_guard_stops_pushing_beyond_the_climb_limit() {
        let mut l = PositionLoop::new(LawKind::Dsc, params(), limits()).unwrap();
        let r = reference();
        // Far below the reference, already climbing at 6 m/s (limit 4): no further upward push.
        let p = r.pos_ned_m + Vector3::new(0.0, 0.0, 200.0);
        let v = r.vel_ned_mps + Vector3::new(0.0, 0.0, -6.0);
        let out = l.step(&p, &v, &r, 0.004);
        assert!(out.climb_limited);
        // Floor k (climb - max) = 1 * (6 - 4) = +2 m/s^2 down.
        assert!((out.u_n_mps2.z - 2.0).abs() < 1e-12, "{}", out.u_n_mps2);
        // Descending at 8 m/s (limit 6) while far above: the command may not push down.
        let mut l = PositionLoop::new(LawKind::Dsc, params(), limits()).unwrap();
        let p = r.pos_ned_m + Vector3::new(0.0, 0.0, -200.0);
        let v = r.vel_ned_mps + Vector3::new(0.0, 0.0, 8.0);
        let out = l.step(&p, &v, &r, 0.004);
        assert!(
            out.climb_limited && (out.u_n_mps2.z + 2.0).abs() < 1e-12,
            "{}",
            out.u_n_mps2
        );
    }

    #[test]
    fn on_the_reference_asks_the_reference_acceleration() {
        use crate::guidance::{Helix, ReferenceGenerator};
        let h = Helix::paper(100.0);
        for kind in [LawKind::Ndsc, LawKind::Dsc, LawKind::Bsc] {
            let mut l = PositionLoop::new(kind, params(), limits()).unwrap();
            let dt = 0.004;
            for k in 0..500 {
                let r = h.sample(k as f64 * dt);
                let u = l.step(&r.pos_ned_m, &r.vel_ned_mps, &r, dt).u_n_mps2;
                // Flying exactly on the helix, the command is its centripetal acceleration
                // (2.5 m/s^2). DSC and NDSC see it through the filter, whose continuous
                // derivative over-estimates a sampled ramp's slope by (dt/tau)/(1 - e^(-dt/tau))
                // (src/control/filter.rs), and lag by about tau * jerk = 0.05 * 0.125 m/s^2.
                let gain = if kind == LawKind::Bsc {
                    1.0
                } else {
                    let x = dt / params().tau_s;
                    x / (1.0 - (-x).exp())
                };
                if k > 100 {
                    assert!(
                        (u - r.acc_ned_mps2 * gain).norm() < 0.01,
                        "{kind} t {}: {u} vs {}",
                        k as f64 * dt,
                        r.acc_ned_mps2
                    );
                }
            }
        }
    }
}
