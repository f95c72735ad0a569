//! Reference generators (pure): everything the aircraft is asked to fly becomes a smooth
//! [`Reference`] `p_d(t)` with its first three derivatives, tracked by one position law.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`Reference`], the [`ReferenceGenerator`] trait, [`TrajectoryReference`] (a scenario's trajectory) |
//! | `helix.rs` | [`Helix`]: the paper's section-4 helix |
//! | `loiter.rs` | [`Loiter`]: a circle at constant altitude and ground speed |
//! | `path.rs` | the path follower behind the navigation references: a virtual leader flown along lines and orbits by a vector field |
//! | `mission.rs` | AUTO.MISSION: the stored mission flown item by item on the path follower |
//! | `rtl.rs` | AUTO.RTL: home at the return altitude, then a loiter over it |
//! | `takeoff.rs` | AUTO.TAKEOFF for an air start: the climb-out on the course, then a loiter |
//! | `runway.rs` | [`runway::Runway`] (threshold, course, length, width; along/cross-track) and [`runway::GroundRoll`], the "on the runway" phase the navigator emits |
//! | `runway_takeoff.rs` | the runway takeoff in PX4's phases: throttle ramp, ground roll, rotation, climb-out |
//! | `geo.rs` | `ndsc-geo`'s local NED <-> geodetic conversions, re-exported under the path guidance uses |

pub mod geo;
pub mod helix;
pub mod loiter;
pub mod mission;
pub mod path;
pub mod rtl;
pub mod runway;
pub mod runway_takeoff;
pub mod takeoff;

use nalgebra::Vector3;

pub use helix::Helix;
pub use loiter::Loiter;

/// The reference at one instant, inertial NED.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Reference {
    /// Position `p_d` NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Velocity `p_d'` NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
    /// Acceleration `p_d''` NED [m/s^2].
    pub acc_ned_mps2: Vector3<f64>,
    /// Jerk `p_d'''` NED [m/s^3].
    pub jerk_ned_mps3: Vector3<f64>,
}

/// A time-parametrised reference.
pub trait ReferenceGenerator {
    /// The reference at time `t_s` [s] since the generator's start.
    fn sample(&self, t_s: f64) -> Reference;
}

/// The generator of a scenario's trajectory (built from the simulator's scenario file at the
/// edge, src/sim_adapter.rs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrajectoryReference {
    /// A helix.
    Helix(Helix),
    /// A loiter circle.
    Loiter(Loiter),
}

impl ReferenceGenerator for TrajectoryReference {
    fn sample(&self, t_s: f64) -> Reference {
        match self {
            TrajectoryReference::Helix(h) => h.sample(t_s),
            TrajectoryReference::Loiter(l) => l.sample(t_s),
        }
    }
}
