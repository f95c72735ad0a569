//! The mission protocol machine together with the store it borrows (the autopilot's, in the
//! daemon), called as the machine was when it owned the store: the tests that drive the
//! protocol alone share it.

use ndscd::protocol::mission::{Incoming, MissionCurrent, MissionProtocol, Outgoing};
use ndscd::protocol::Endpoint;
use ndscd::vehicle::mission::MissionStore;

/// The protocol machine and the store it borrows (the vehicle's, in the daemon), called as the
/// machine was when it owned the store.
#[derive(Clone)]
pub struct Machine {
    pub proto: MissionProtocol,
    pub store: MissionStore,
}

impl Machine {
    pub fn new() -> Self {
        Self {
            proto: MissionProtocol::new(),
            store: MissionStore::default(),
        }
    }
    pub fn handle(&mut self, ev: Incoming, from: Endpoint, now_s: f64) -> Vec<Outgoing> {
        self.proto.handle(&mut self.store, ev, from, now_s)
    }
    pub fn poll(&mut self, now_s: f64) -> Vec<Outgoing> {
        self.proto.poll(now_s)
    }
    pub fn busy(&self) -> bool {
        self.proto.busy()
    }
    pub fn store(&self) -> &MissionStore {
        &self.store
    }
    pub fn mission_current(&self) -> MissionCurrent {
        self.proto.mission_current(&self.store)
    }
    pub fn item_reached(&mut self, seq: u16) -> Vec<Outgoing> {
        self.proto.item_reached(seq)
    }
    /// The vehicle notes the progress in its store, the machine says it.
    pub fn current_progressed(&mut self, seq: u16) -> Vec<Outgoing> {
        self.store.note_progress(seq);
        self.proto.current_progressed(&self.store, seq)
    }
}
