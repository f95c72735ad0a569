//! Ground-link loss end to end: `ndscd up` with NAV_DLL_ACT = 2 (Return) and
//! COM_DL_LOSS_T = 5 s set over the loopback GCS link. While the test ground station's
//! heartbeats flow nothing happens; COM_DL_LOSS_T after the last one the daemon says
//! "Data link lost: AUTO.RTL" and its HEARTBEAT reports PX4's AUTO.RTL; a heartbeat again is
//! reported as the link regained (the mode stays, as in PX4).

mod common;

use std::time::{Duration, Instant};

use common::gcs::Gs;
use mav::MavMessage;
use ndsc_link::mav;
use ndscd::protocol::identity::custom_mode;
use ndscd::vehicle::modes::FlightMode;

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: mav::MavType::MAV_TYPE_GCS,
        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: mav::MavModeFlag::empty(),
        system_status: mav::MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn set_int(gs: &mut Gs, name: &str, v: i32) {
    gs.send(MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
        // an INT32 travels as its bytes in the float field (MAVLink's parameter protocol)
        param_value: f32::from_bits(v as u32),
        target_system: 1,
        target_component: 1,
        param_id: name.into(),
        param_type: mav::MavParamType::MAV_PARAM_TYPE_INT32,
    }));
    gs.until(|f| {
        matches!(&f.msg, MavMessage::PARAM_VALUE(p)
            if String::from_utf8_lossy(&p.param_id[..]).trim_end_matches('\0') == name
                && p.param_value.to_bits() == v as u32)
    });
}

fn is_text(f: &ndsc_link::Frame, needle: &str) -> bool {
    matches!(&f.msg, MavMessage::STATUSTEXT(t)
        if String::from_utf8_lossy(&t.text[..]).contains(needle))
}

#[test]
fn silent_ground_link_takes_nav_dll_act_after_com_dl_loss_t() {
    let mut gs = Gs::start("link-loss", None);
    gs.send(gcs_heartbeat());
    set_int(&mut gs, "NAV_DLL_ACT", 2);
    set_int(&mut gs, "COM_DL_LOSS_T", 5);
    // heartbeats at 2 Hz for 6 s (longer than COM_DL_LOSS_T): no loss
    let start = Instant::now();
    let mut next_hb = Instant::now();
    while start.elapsed() < Duration::from_secs(6) {
        if Instant::now() >= next_hb {
            gs.send(gcs_heartbeat());
            next_hb += Duration::from_millis(500);
        }
        if let Some(f) = gs.next(Instant::now() + Duration::from_millis(50)) {
            assert!(!is_text(&f, "Data link lost"), "lost while heartbeats flow");
        }
    }
    // silence: the action after COM_DL_LOSS_T (the link task checks every 250 ms)
    gs.send(gcs_heartbeat());
    let last_hb = Instant::now();
    let deadline = last_hb + Duration::from_secs(10);
    let lost_at = loop {
        let f = gs.next(deadline).expect("no 'Data link lost' within 10 s");
        if is_text(&f, "Data link lost: ") && is_text(&f, "RTL") {
            break Instant::now();
        }
    };
    let after = lost_at - last_hb;
    eprintln!("link loss declared {after:?} after the last heartbeat");
    assert!(after >= Duration::from_secs(5), "{after:?}");
    assert!(after <= Duration::from_millis(6000), "{after:?}");
    let rtl = custom_mode(FlightMode::Rtl);
    gs.until(|f| {
        matches!(&f.msg, MavMessage::HEARTBEAT(h) if f.header.system_id == 1 && h.custom_mode == rtl)
    });
    // the link returns: said, the mode stays
    gs.send(gcs_heartbeat());
    gs.until(|f| is_text(f, "Data link regained"));
    let h = gs.heartbeat();
    assert_eq!(h.custom_mode, rtl);
}
