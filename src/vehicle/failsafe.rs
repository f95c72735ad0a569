//! The failsafes (pure): a bad simulator state (not finite, or stale), the crash notice, and
//! the ground-link loss (PX4's COM_DL_LOSS_T / NAV_DLL_ACT), the offboard loss (COM_OF_LOSS_T /
//! COM_OBL_RC_ACT).
//!
//! Bad state: a state that is not finite, or one whose simulator time has not moved for
//! [`STATE_STALE_S`] of loop time (realtime mode reuses the last sample), replaces the armed
//! output with the failsafe command the shell computed once: neutral aileron and rudder, the
//! elevator and throttle of straight and level trim at FW_AIRSPD_TRIM. Without a valid attitude
//! there is nothing to close a loop on, so the output is open loop: the airframe's own
//! stability holds it near trim, the way PX4's fixed-wing descend failsafe
//! (`FixedwingPositionControl::control_auto_descend`) flies wings level at a fixed setpoint
//! when position is lost. It is said once (STATUSTEXT CRITICAL), SYS_STATUS reports the
//! AHRS/GPS sensors unhealthy while it lasts, and the first good state ends it (STATUSTEXT
//! INFO) with the laws reset, so no integrator carries what it wound up on the stale state.
//!
//! Link loss: the ground stations' heartbeats come on the wall clock, so their silence is
//! judged on it too (on the loop's clock a sped-up run would see a 1 Hz heartbeat as 20 s of
//! silence at --speed 20); the shell measures it and hands it in.

//!
//! Offboard loss: armed in OFFBOARD and flying a ground setpoint, no new setpoint for
//! COM_OF_LOSS_T of vehicle time (the setpoints come with the loop's messages, so their age is
//! judged on the loop's clock, simulated in lockstep) takes COM_OBL_RC_ACT, once per setpoint
//! (PX4's commander: `offboard_control_signal_lost` after `COM_OF_LOSS_T`). A new setpoint
//! re-arms it. The built-in trajectory is the vehicle's own: nothing to lose.

use crate::guidance::path::PosVel;
use crate::protocol::Severity;
use crate::vehicle::arming::Health;

/// Loop time a state may go unrenewed before the failsafe output replaces the cascade's [s]:
/// 20 control periods at 250 Hz, so scheduling hiccups of a loaded machine do not trip it, and
/// with one period of detection the failsafe output is out within 100 ms of the last new state.
pub const STATE_STALE_S: f64 = 0.08;

/// What the vehicle's state looks like this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Position and velocity NED [m, m/s].
    pub pv: PosVel,
    /// The simulator's time of the sample [s]: a new sample moves it (realtime mode may reuse
    /// the last one), so staleness can be judged.
    pub sample_time_s: f64,
    /// Every field of the state is finite.
    pub finite: bool,
    /// The simulator reported ground contact.
    pub crashed: bool,
    /// True airspeed [m/s] (the land detector's LNDFW_AIRSPD_MAX, the takeoff's rotation).
    pub airspeed_mps: f64,
    /// Heading of the body x axis [rad] from north towards east (a takeoff's course at rest).
    pub heading_rad: f64,
    /// Horizontal wind from the air data, north-east [m/s]: the ground velocity less the
    /// velocity through the air (airspeed, alpha, beta and attitude); meaningless on the ground.
    pub wind_ne_mps: nalgebra::Vector2<f64>,
}

impl From<&crate::flight::StateSample> for Observation {
    /// What the autopilot observes of the sample the controller seam delivers.
    fn from(s: &crate::flight::StateSample) -> Self {
        let v = &s.vehicle;
        Self {
            pv: PosVel {
                pos_ned_m: v.pos_ned_m,
                vel_ned_mps: v.vel_ned_mps,
            },
            sample_time_s: s.time_s,
            finite: v.is_finite(),
            crashed: s.crashed,
            airspeed_mps: v.airspeed_mps,
            heading_rad: crate::flight::mapping::heading_of(&v.q_nb),
            wind_ne_mps: (v.vel_ned_mps - v.air_velocity_ned_mps()).xy(),
        }
    }
}

/// The bad-state failsafe.
#[derive(Clone, Debug, Default)]
pub struct StateFailsafe {
    /// The simulator's time of the last state seen [s].
    last_sample_s: Option<f64>,
    /// Why the failsafe output is on (None: off).
    active: Option<&'static str>,
    /// It ended since the last step: the laws are reset.
    recovered: bool,
}

impl StateFailsafe {
    /// Judges the observation at `now_s` [s], refreshing `health`; the texts to say.
    pub fn observe(
        &mut self,
        now_s: f64,
        obs: &Observation,
        health: &mut Health,
    ) -> Vec<(Severity, String)> {
        let mut texts = Vec::new();
        if self.last_sample_s != Some(obs.sample_time_s) {
            self.last_sample_s = Some(obs.sample_time_s);
            health.last_state_s = Some(now_s);
        }
        let (was_finite, was_crashed) = (health.state_finite, health.crashed);
        health.state_finite = obs.finite;
        health.crashed |= obs.crashed;
        let stale = health
            .last_state_s
            .is_some_and(|last| now_s - last > STATE_STALE_S);
        let bad = if !health.state_finite {
            Some("not finite")
        } else if stale {
            Some("stale")
        } else {
            None
        };
        match (self.active, bad) {
            (None, Some(why)) => texts.push((
                Severity::Critical,
                format!("State {why}: failsafe, wings level at trim"),
            )),
            (Some(_), None) => {
                let text = if was_finite {
                    "State fresh again: failsafe off"
                } else {
                    "State finite again: failsafe off"
                };
                texts.push((Severity::Info, text.to_string()));
            }
            (Some(a), Some(b)) if a != b => texts.push((
                Severity::Critical,
                format!("State {b}: failsafe, wings level at trim"),
            )),
            _ => {}
        }
        self.recovered |= self.active.is_some() && bad.is_none();
        self.active = bad;
        if health.crashed && !was_crashed {
            texts.push((
                Severity::Emergency,
                "Vehicle crashed (ground contact)".to_string(),
            ));
        }
        texts
    }

    /// The failsafe output is on.
    pub fn active(&self) -> bool {
        self.active.is_some()
    }

    /// True once after the failsafe ended.
    pub fn take_recovered(&mut self) -> bool {
        std::mem::take(&mut self.recovered)
    }
}

/// A change of the ground link's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkChange {
    /// Silent for longer than COM_DL_LOSS_T: NAV_DLL_ACT is taken (once).
    Lost,
    /// Heard again (said; the mode stays, as PX4 leaves the failsafe mode to the pilot).
    Regained,
}

/// The ground-link loss failsafe.
#[derive(Clone, Debug, Default)]
pub struct LinkFailsafe {
    lost: bool,
}

impl LinkFailsafe {
    /// The ground stations have been silent for `wall_s` [s of wall time]; `timeout_s` is
    /// COM_DL_LOSS_T.
    pub fn silence(&mut self, wall_s: f64, timeout_s: f64) -> Option<LinkChange> {
        let lost = wall_s > timeout_s;
        if lost && !self.lost {
            self.lost = true;
            Some(LinkChange::Lost)
        } else if !lost && self.lost {
            self.lost = false;
            Some(LinkChange::Regained)
        } else {
            None
        }
    }

    /// The link is lost.
    pub fn lost(&self) -> bool {
        self.lost
    }
}

/// The offboard-loss failsafe.
#[derive(Clone, Debug, Default)]
pub struct OffboardFailsafe {
    /// The arrival time of the setpoint whose loss was already acted on [s].
    tripped_for_s: Option<f64>,
}

impl OffboardFailsafe {
    /// At `now_s` [s], flying the setpoint that arrived at `setpoint_s` [s] (`None`: no setpoint
    /// is flown), with COM_OF_LOSS_T = `timeout_s`: true once when the setpoint is too old.
    pub fn lost(&mut self, now_s: f64, setpoint_s: Option<f64>, timeout_s: f64) -> bool {
        match setpoint_s {
            Some(t) if now_s - t > timeout_s && self.tripped_for_s != Some(t) => {
                self.tripped_for_s = Some(t);
                true
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offboard_loss_trips_once_per_setpoint_after_the_timeout() {
        let mut f = OffboardFailsafe::default();
        assert!(!f.lost(10.0, None, 1.0));
        assert!(!f.lost(10.0, Some(9.5), 1.0));
        assert!(
            !f.lost(10.5, Some(9.5), 1.0),
            "exactly the timeout is not a loss"
        );
        assert!(f.lost(10.504, Some(9.5), 1.0));
        assert!(!f.lost(12.0, Some(9.5), 1.0), "said once");
        // A new setpoint re-arms it.
        assert!(!f.lost(12.0, Some(11.5), 1.0));
        assert!(f.lost(12.6, Some(11.5), 1.0));
    }
}
