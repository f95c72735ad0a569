//! Vehicle logic (pure): the autopilot core and its parts: modes and arming, the navigator, the
//! failsafes, the local frame, the parameter registry, the mission store; and the pilot, which
//! flies the core's reference with the flight cascade.
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `autopilot.rs` | [`Autopilot`]: the one owner of the vehicle's state; the [`Event`]s it takes, its [`Step`] and [`Override`] |
//! | `commander.rs` | the flight mode, arming, and what a ground command asks of the vehicle |
//! | `modes.rs` | the flight modes ndscd flies, in PX4's terms |
//! | `arming.rs` | the arming checks: armed only on a healthy state |
//! | `navigator.rs` | which reference source flies now, and the switches between them |
//! | `failsafe.rs` | the failsafes (bad or stale state, crash, ground-link loss, offboard loss) and the [`Observation`] they watch |
//! | `frame.rs` | [`Frame`]: the geodetic origin and home, global <-> local NED |
//! | `geofence.rs` | the geofence and rally-point stores, their validation, the pure breach check |
//! | `params/` | the parameter registry: declarations, values, snapshots for the flight code, the parameter file, the generated reference |
//! | `mission/` | the mission store, its items, and mission files (`.plan`, `QGC WPL 110`) |
//! | `pilot.rs` | [`Pilot`]: the autopilot and the flight cascade per tick, [`PilotStep`] |

pub mod arming;
pub mod autopilot;
pub mod commander;
pub mod failsafe;
pub mod frame;
pub mod geofence;
pub mod mission;
pub mod modes;
pub mod navigator;
pub mod params;
pub mod pilot;

pub use autopilot::{Autopilot, Event, MissionStartError, Override, Step};
pub use failsafe::Observation;
pub use frame::Frame;
pub use pilot::{Pilot, PilotStep};
