//! Vehicle logic (pure): the autopilot core and its parts: modes and arming, the navigator, the
//! failsafes, the local frame, the parameter registry, the mission store; and the pilot, which
//! flies the core's reference with the flight cascade.

pub mod arming;
pub mod autopilot;
pub mod commander;
pub mod failsafe;
pub mod frame;
pub mod mission;
pub mod modes;
pub mod navigator;
pub mod params;
pub mod pilot;

pub use autopilot::{Autopilot, Event, MissionStartError, Override, Step};
pub use failsafe::Observation;
pub use frame::Frame;
pub use pilot::{Pilot, PilotStep};
