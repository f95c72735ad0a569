//! A mission over the ground link end to end: upload with MISSION_REQUEST_INT, AUTO.MISSION by
//! DO_SET_MODE, every item reached in order (MISSION_ITEM_REACHED), MISSION_CURRENT's
//! `mission_state` ACTIVE while flying and COMPLETE at the end (the extension fields MAVSDK
//! needs, hand-framed by the link), then AUTO.RTL. Loopback, ephemeral ports, `--speed 10`.

mod common;

use std::time::{Duration, Instant};

use common::gcs::{payload, Gs};
use mav::MavMessage;
use ndsc_link::mav;
use ndscd::guidance::geo::GeoOrigin;

#[test]
fn mission_is_uploaded_flown_in_order_and_completes() {
    let mut gs = Gs::launch("mission", None, "10", "2000");

    // Three waypoints 120 m above home, around the helix's start (it is at 940, -20 flying east).
    let origin = GeoOrigin::default();
    let wps = [(1500.0, 900.0), (2300.0, 0.0), (1400.0, -900.0)];
    gs.send(MavMessage::MISSION_COUNT(mav::MISSION_COUNT_DATA {
        count: 3,
        target_system: 1,
        target_component: 1,
        mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    }));
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let f = gs.next(deadline).expect("upload did not finish");
        match f.msg {
            MavMessage::MISSION_REQUEST_INT(r) => {
                assert_eq!((r.target_system, r.target_component), (255, 190));
                let (n, e) = wps[r.seq as usize];
                let (lat, lon, _) = origin.to_geodetic(&nalgebra::Vector3::new(n, e, 0.0));
                #[allow(deprecated)]
                let frame = mav::MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
                gs.send(MavMessage::MISSION_ITEM_INT(mav::MISSION_ITEM_INT_DATA {
                    param1: 0.0,
                    param2: 0.0, // acceptance: NAV_ACC_RAD
                    param3: 0.0,
                    param4: f32::NAN,
                    x: (lat * 1e7).round() as i32,
                    y: (lon * 1e7).round() as i32,
                    z: 120.0,
                    seq: r.seq,
                    command: mav::MavCmd::MAV_CMD_NAV_WAYPOINT,
                    target_system: 1,
                    target_component: 1,
                    frame,
                    mission_type: mav::MavMissionType::MAV_MISSION_TYPE_MISSION,
                    current: 0,
                    autocontinue: 1,
                }));
            }
            #[allow(deprecated)]
            MavMessage::MISSION_REQUEST(_) => panic!("plain MISSION_REQUEST sent"),
            MavMessage::MISSION_ACK(a) => {
                assert_eq!(a.mavtype, mav::MavMissionResult::MAV_MISSION_ACCEPTED);
                break;
            }
            _ => {}
        }
    }
    gs.send(MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
        param1: 129.0,
        param2: 4.0,
        param3: 4.0,
        command: mav::MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    // Items reached in order; MISSION_CURRENT ACTIVE (3) on the way, COMPLETE (5) at the end.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut reached = Vec::new();
    let mut states = Vec::new();
    let mut acked = false;
    let mut in_mission = false;
    while !(reached.len() == 3 && states.last() == Some(&5)) {
        let f = gs.next(deadline).unwrap_or_else(|| {
            panic!("mission not complete: reached {reached:?}, states {states:?}")
        });
        match &f.msg {
            MavMessage::COMMAND_ACK(a) if a.command == mav::MavCmd::MAV_CMD_DO_SET_MODE => {
                assert_eq!(a.result, mav::MavResult::MAV_RESULT_ACCEPTED);
                acked = true;
            }
            MavMessage::HEARTBEAT(h) if f.header.system_id == 1 => {
                in_mission |= h.custom_mode == (4 << 16 | 4 << 24);
            }
            MavMessage::MISSION_ITEM_REACHED(r) => reached.push(r.seq),
            MavMessage::MISSION_CURRENT(_) if acked => {
                let p = payload(&f);
                assert_eq!(u16::from_le_bytes([p[2], p[3]]), 3, "total");
                if states.last() != Some(&p[4]) {
                    states.push(p[4]);
                }
            }
            _ => {}
        }
    }
    assert!(in_mission, "heartbeat never showed AUTO.MISSION");
    assert_eq!(reached, vec![0, 1, 2]);
    assert!(states.contains(&3), "never ACTIVE: {states:?}");

    // Then AUTO.RTL (PX4 custom main mode 4, sub mode 5): accepted, and the heartbeat says so.
    gs.send(MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
        param1: 129.0,
        param2: 4.0,
        param3: 5.0,
        command: mav::MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    assert_eq!(
        gs.ack(mav::MavCmd::MAV_CMD_DO_SET_MODE),
        mav::MavResult::MAV_RESULT_ACCEPTED
    );
    gs.until(|f| {
        matches!(&f.msg, MavMessage::HEARTBEAT(h)
            if f.header.system_id == 1 && h.custom_mode == (4 << 16 | 5 << 24))
    });
}
