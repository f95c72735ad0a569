//! Snapshots of the geofence, offboard-loss and return-destination parameters for the
//! autopilot core (PX4's names and numbers; what each maps to on this vehicle is in the
//! declarations, [`super::decl`]).

use super::store::ParamStore;

/// What a geofence breach does (GF_ACTION).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FenceAction {
    /// 0: nothing (the health bit still reports the breach).
    None,
    /// 1: a STATUSTEXT only.
    Warn,
    /// 2: Hold mode, AUTO.LOITER where the breach happened.
    Hold,
    /// 3: AUTO.RTL.
    Return,
    /// 5: AUTO.LAND (onto the scenario's runway when it has one, else straight ahead).
    Land,
}

/// What an offboard loss does (COM_OBL_RC_ACT).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OffboardLossAction {
    /// 0, 1, 5: AUTO.LOITER.
    Hold,
    /// 3: AUTO.RTL.
    Return,
    /// 4: AUTO.LAND.
    Land,
}

/// Where AUTO.RTL goes (RTL_TYPE, PX4's values of src/modules/navigator/rtl_params.c).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RtlType {
    /// 0: the closest of home and the rally points, straight there.
    ClosestSafePoint,
    /// 1: the closest of the mission landing and the rally points, straight there; home when
    /// there is neither.
    ClosestNotHome,
    /// 2: the mission landing along the mission path (the mission from its current item);
    /// without one, home (PX4 flies the mission backwards; ndscd straight home).
    MissionPath,
    /// 3: the closest of home, the mission landing and the rally points, straight there.
    Closest,
}

/// Geofence, offboard loss and RTL destination settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyParams {
    /// GF_ACTION.
    pub fence_action: FenceAction,
    /// GF_MAX_HOR_DIST: largest horizontal distance from home [m]; 0 = off.
    pub fence_max_hor_m: f64,
    /// GF_MAX_VER_DIST: largest height above home [m]; 0 = off.
    pub fence_max_ver_m: f64,
    /// COM_OF_LOSS_T: setpoint silence in OFFBOARD before the action [s of vehicle time].
    pub offboard_loss_timeout_s: f64,
    /// COM_OBL_RC_ACT.
    pub offboard_loss_action: OffboardLossAction,
    /// RTL_TYPE.
    pub rtl_type: RtlType,
}

impl ParamStore {
    /// Geofence, offboard loss and RTL destination settings.
    pub fn safety(&self) -> SafetyParams {
        match &self.derived {
            Some(d) => d.safety,
            None => self.compute_safety(),
        }
    }

    pub(super) fn compute_safety(&self) -> SafetyParams {
        SafetyParams {
            fence_action: match self.i("GF_ACTION") {
                0 => FenceAction::None,
                2 => FenceAction::Hold,
                3 => FenceAction::Return,
                5 => FenceAction::Land,
                _ => FenceAction::Warn,
            },
            fence_max_hor_m: self.f("GF_MAX_HOR_DIST"),
            fence_max_ver_m: self.f("GF_MAX_VER_DIST"),
            offboard_loss_timeout_s: self.f("COM_OF_LOSS_T"),
            offboard_loss_action: match self.i("COM_OBL_RC_ACT") {
                3 => OffboardLossAction::Return,
                4 => OffboardLossAction::Land,
                _ => OffboardLossAction::Hold,
            },
            rtl_type: match self.i("RTL_TYPE") {
                1 => RtlType::ClosestNotHome,
                2 => RtlType::MissionPath,
                3 => RtlType::Closest,
                _ => RtlType::ClosestSafePoint,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::params::ParamValue;

    #[test]
    fn px4_numbers_map_to_what_the_vehicle_flies_and_the_rest_is_refused() {
        let mut s = ParamStore::new();
        let d = s.safety();
        assert_eq!(d.fence_action, FenceAction::Warn);
        assert_eq!(d.offboard_loss_timeout_s, 1.0);
        assert_eq!(d.offboard_loss_action, OffboardLossAction::Hold);
        assert_eq!(d.rtl_type, RtlType::ClosestSafePoint);
        for (v, want) in [
            (0, FenceAction::None),
            (2, FenceAction::Hold),
            (3, FenceAction::Return),
            (5, FenceAction::Land),
        ] {
            s.set("GF_ACTION", ParamValue::Int32(v)).unwrap();
            assert_eq!(s.safety().fence_action, want);
        }
        assert!(
            s.set("GF_ACTION", ParamValue::Int32(4)).is_err(),
            "terminate refused"
        );
        for (v, want) in [
            (1, OffboardLossAction::Hold),
            (3, OffboardLossAction::Return),
            (4, OffboardLossAction::Land),
            (5, OffboardLossAction::Hold),
        ] {
            s.set("COM_OBL_RC_ACT", ParamValue::Int32(v)).unwrap();
            assert_eq!(s.safety().offboard_loss_action, want);
        }
        for v in [2, 6, 7] {
            assert!(
                s.set("COM_OBL_RC_ACT", ParamValue::Int32(v)).is_err(),
                "{v}"
            );
        }
        // 2 and 3 are the mission landing (guidance::mission); beyond PX4's range, refused.
        assert!(s.set("RTL_TYPE", ParamValue::Int32(2)).is_ok());
        assert!(s.set("RTL_TYPE", ParamValue::Int32(4)).is_err());
    }
}
