//! The mission store (pure): the accepted mission in project types and the current item.
//!
//! A mission is replaced whole, only after every item decoded and the mission passed
//! [`validate_mission`]: any refusal leaves the old mission as it was.

pub mod item;
pub mod plan_file;
pub mod plan_geo;

pub use item::{
    validate_mission, AltRef, GlobalPoint, ItemError, ItemFields, ItemKind, LoiterRadius,
    MissionItem, SpeedKind, MAX_ITEMS,
};

/// The stored mission.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MissionStore {
    items: Vec<MissionItem>,
    current: u16,
    revision: u64,
}

impl MissionStore {
    /// The items, in sequence order.
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// No mission.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The current item (the one to fly next when the mission starts or resumes).
    pub fn current(&self) -> u16 {
        self.current
    }

    /// Bumped on every change (replace, clear, set current): the daemon rebuilds the mission
    /// guidance when it changes.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Replaces the mission after validating it whole; `current` is the uploaded item flagged
    /// current (0 when none or out of range). On error the old mission stays.
    pub fn replace(&mut self, items: Vec<MissionItem>, current: u16) -> Result<(), ItemError> {
        validate_mission(&items)?;
        self.current = if (current as usize) < items.len() {
            current
        } else {
            0
        };
        self.items = items;
        self.revision += 1;
        Ok(())
    }

    /// Removes every item.
    pub fn clear(&mut self) {
        self.items.clear();
        self.current = 0;
        self.revision += 1;
    }

    /// Sets the current item; `Err(())` (and no change) when `seq` is not in the mission.
    #[allow(clippy::result_unit_err)]
    pub fn set_current(&mut self, seq: u16) -> Result<(), ()> {
        if (seq as usize) < self.items.len() {
            self.current = seq;
            self.revision += 1;
            Ok(())
        } else {
            Err(())
        }
    }

    /// Records progress reported by the guidance (no revision bump: the guidance already knows).
    pub fn note_progress(&mut self, seq: u16) {
        if (seq as usize) < self.items.len() {
            self.current = seq;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use item::*;

    fn wp() -> MissionItem {
        MissionItem::decode(ItemFields {
            command: CMD_WAYPOINT,
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            autocontinue: true,
            params: [0.0; 4],
            x: 473_977_420,
            y: 85_455_940,
            z: 100.0,
        })
        .unwrap()
    }

    #[test]
    fn refused_mission_keeps_the_old_one() {
        let mut s = MissionStore::default();
        s.replace(vec![wp(), wp()], 1).unwrap();
        let r = s.revision();
        let mut bad = wp();
        bad.kind = ItemKind::DoJump {
            target_seq: 9,
            repeat: 1,
        };
        assert!(s.replace(vec![wp(), bad], 0).is_err());
        assert_eq!(s.len(), 2);
        assert_eq!(s.current(), 1);
        assert_eq!(s.revision(), r);
        assert!(s.set_current(2).is_err());
        s.set_current(0).unwrap();
        s.clear();
        assert!(s.is_empty());
    }
}
