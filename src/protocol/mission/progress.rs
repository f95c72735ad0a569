//! How the stored mission is being flown, as the ground sees it: the run state (MISSION_STATE,
//! mission mode) behind MISSION_CURRENT, MISSION_ITEM_REACHED, and the ground's choice of the
//! current item. The store is the vehicle's; this only reads it (and sets its current item on
//! the ground's request).

use super::messages::*;
use super::transfer::MissionProtocol;
use crate::vehicle::mission::MissionStore;

impl MissionProtocol {
    /// The daemon reports how the mission is being flown (ACTIVE in AUTO.MISSION, PAUSED when
    /// left, COMPLETE at the end) and the mode (`MISSION_MODE_*`), for MISSION_CURRENT.
    pub fn set_run_state(&mut self, state: MissionState, mission_mode: u8) {
        self.run_state = state;
        self.mission_mode = mission_mode;
    }

    /// MISSION_CURRENT as it stands (streamed by the daemon at its rate, PX4: 1 Hz).
    pub fn mission_current(&self, store: &MissionStore) -> MissionCurrent {
        let state = if store.is_empty() {
            MissionState::NoMission
        } else {
            self.run_state
        };
        MissionCurrent {
            seq: store.current(),
            total: store.len() as u16,
            mission_state: state as u8,
            mission_mode: self.mission_mode,
        }
    }

    /// The guidance reached item `seq`: MISSION_ITEM_REACHED.
    pub fn item_reached(&mut self, seq: u16) -> Vec<Outgoing> {
        vec![Outgoing::ItemReached(MissionItemReached { seq })]
    }

    /// The guidance moved on to item `seq`: MISSION_CURRENT at once.
    pub fn current_progressed(&mut self, store: &MissionStore, seq: u16) -> Vec<Outgoing> {
        vec![Outgoing::Current(MissionCurrent {
            seq,
            ..self.mission_current(store)
        })]
    }

    /// MISSION_SET_CURRENT, and the DO_SET_MISSION_CURRENT command (the command handler ACKs
    /// ACCEPTED on `Ok`, DENIED on `Err`).
    pub fn set_current(
        &mut self,
        store: &mut MissionStore,
        seq: u16,
    ) -> Result<Vec<Outgoing>, SetCurrentError> {
        store
            .set_current(seq)
            .map_err(|()| SetCurrentError::NotInMission {
                seq,
                count: store.len(),
            })?;
        if self.run_state == MissionState::Complete {
            self.run_state = MissionState::NotStarted;
        }
        Ok(vec![
            Outgoing::Changed(MissionChange::CurrentSet(seq)),
            Outgoing::Current(self.mission_current(store)),
        ])
    }
}
