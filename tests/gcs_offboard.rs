//! OFFBOARD setpoints end to end: a SET_POSITION_TARGET_LOCAL_NED position 3 km away makes the
//! reference (POSITION_TARGET_GLOBAL_INT) go there and circle it at NAV_LOITER_RAD, at the
//! setpoint's altitude; setpoints that stop take COM_OBL_RC_ACT after COM_OF_LOSS_T of vehicle
//! time. Loopback, ephemeral ports; waits bounded, judged on the vehicle's own time stamps.

mod common;

use std::time::{Duration, Instant};

use common::gcs::Gs;
use mav::MavMessage;
use ndsc_link::mav;
use ndscd::guidance::geo::GeoOrigin;
use ndscd::protocol::identity::custom_mode;
use ndscd::vehicle::modes::FlightMode;

fn setpoint(sp: nalgebra::Vector3<f64>) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
        x: sp.x as f32,
        y: sp.y as f32,
        z: sp.z as f32,
        type_mask: mav::PositionTargetTypemask::from_bits_truncate(0b0000_1111_1111_1000),
        target_system: 1,
        target_component: 1,
        coordinate_frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    })
}

/// The vehicle's time [ms] of a telemetry frame that carries one.
fn time_ms(m: &MavMessage) -> Option<u32> {
    match m {
        MavMessage::GLOBAL_POSITION_INT(p) => Some(p.time_boot_ms),
        MavMessage::POSITION_TARGET_GLOBAL_INT(p) => Some(p.time_boot_ms),
        MavMessage::ATTITUDE(a) => Some(a.time_boot_ms),
        _ => None,
    }
}

/// At real time (vehicle time = wall time, so the test's stream is judged as sent): a stream of
/// setpoints at 10 Hz for 3 s keeps OFFBOARD (COM_OF_LOSS_T = 1 s, PX4's default); once it
/// stops, the vehicle says so and enters COM_OBL_RC_ACT = 3's AUTO.RTL, about COM_OF_LOSS_T of
/// vehicle time after the last setpoint.
#[test]
fn setpoints_that_stop_take_com_obl_rc_act_after_com_of_loss_t() {
    let mut gs = Gs::start("offboard-loss", None);
    gs.set_int("COM_OBL_RC_ACT", 3);
    let sp = nalgebra::Vector3::new(0.0, 3000.0, -150.0);
    let start = Instant::now();
    let mut next = Instant::now();
    let mut seen_ms = 0u32;
    let mut last_sent_ms = 0u32;
    while start.elapsed() < Duration::from_secs(3) {
        if Instant::now() >= next {
            gs.send(setpoint(sp));
            last_sent_ms = seen_ms;
            next += Duration::from_millis(100);
        }
        let Some(f) = gs.next(Instant::now() + Duration::from_millis(20)) else {
            continue;
        };
        seen_ms = time_ms(&f.msg).unwrap_or(seen_ms).max(seen_ms);
        if let MavMessage::STATUSTEXT(t) = &f.msg {
            let t = String::from_utf8_lossy(&t.text[..]);
            assert!(
                !t.contains("Offboard setpoints lost"),
                "lost while streaming: {t}"
            );
        }
        if let MavMessage::HEARTBEAT(h) = &f.msg {
            if f.header.system_id == 1 {
                assert_eq!(
                    h.custom_mode,
                    custom_mode(FlightMode::Offboard),
                    "left OFFBOARD while streaming"
                );
            }
        }
    }
    assert!(last_sent_ms > 0, "no telemetry while streaming");
    // Stopped: the text, then the heartbeat in AUTO.RTL.
    let deadline = Instant::now() + Duration::from_secs(10);
    let lost_ms = loop {
        let f = gs.next(deadline).expect("the offboard loss was never said");
        if let Some(t) = time_ms(&f.msg) {
            seen_ms = seen_ms.max(t);
        }
        if matches!(&f.msg, MavMessage::STATUSTEXT(t)
            if String::from_utf8_lossy(&t.text[..]).contains("Offboard setpoints lost for 1.0 s: AUTO.RTL"))
        {
            break seen_ms;
        }
    };
    let elapsed_s = (lost_ms - last_sent_ms) as f64 / 1e3;
    eprintln!("offboard loss said {elapsed_s:.3} s of vehicle time after the last setpoint");
    // The last setpoint arrived after `last_sent_ms` and the loss came before `lost_ms` plus
    // one telemetry period: about COM_OF_LOSS_T, never much less.
    assert!(
        (0.8..2.0).contains(&elapsed_s),
        "lost {elapsed_s:.2} s of vehicle time after the last setpoint"
    );
    gs.until(|f| {
        matches!(&f.msg, MavMessage::HEARTBEAT(h)
            if f.header.system_id == 1 && h.custom_mode == custom_mode(FlightMode::Rtl))
    });
}

#[test]
fn a_position_setpoint_is_flown_to_and_circled() {
    let mut gs = Gs::launch("offboard", None, "20", "2000");
    // Wait for the first telemetry (we are a peer now too).
    let deadline = Instant::now() + Duration::from_secs(20);
    while !matches!(
        gs.next(deadline).expect("telemetry").msg,
        MavMessage::GLOBAL_POSITION_INT(_)
    ) {}

    // NAV_LOITER_RAD as the vehicle reports it (PARAM_REQUEST_READ -> PARAM_VALUE): the circle
    // the reference must fly, whatever the parameter's default is.
    let mut id = [0u8; 16];
    id[..14].copy_from_slice(b"NAV_LOITER_RAD");
    gs.send(MavMessage::PARAM_REQUEST_READ(
        mav::PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: id.into(),
        },
    ));
    let f = gs.until(|f| {
        matches!(&f.msg, MavMessage::PARAM_VALUE(v)
            if String::from_utf8_lossy(&v.param_id[..]).trim_end_matches('\0') == "NAV_LOITER_RAD")
    });
    let MavMessage::PARAM_VALUE(v) = f.msg else {
        unreachable!()
    };
    let radius = f64::from(v.param_value);
    assert!(radius > 100.0, "NAV_LOITER_RAD = {radius}");

    // The flight below lasts minutes of vehicle time at --speed 20: the setpoint is repeated
    // every 10 s of it, well inside a COM_OF_LOSS_T of 60 s, so the offboard-loss failsafe
    // stays quiet whatever the machine's load.
    gs.set_real("COM_OF_LOSS_T", 60.0);
    let sp = nalgebra::Vector3::new(0.0, 3000.0, -150.0);
    gs.send(setpoint(sp));
    let mut last_sent_ms: Option<u32> = None;

    let origin = GeoOrigin::default();
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut t_set: Option<u32> = None;
    let mut closest = f64::INFINITY;
    let mut on_circle_since: Option<u32> = None;
    loop {
        let f = gs
            .next(deadline)
            .unwrap_or_else(|| panic!("never circled the setpoint (closest {closest:.0} m)"));
        let MavMessage::POSITION_TARGET_GLOBAL_INT(p) = f.msg else {
            continue;
        };
        let t0 = *t_set.get_or_insert(p.time_boot_ms);
        if p.time_boot_ms > last_sent_ms.unwrap_or(t0) + 10_000 {
            gs.send(setpoint(sp));
            last_sent_ms = Some(p.time_boot_ms);
        }
        let r = origin.to_ned(
            p.lat_int as f64 * 1e-7,
            p.lon_int as f64 * 1e-7,
            p.alt as f64,
        );
        let d = (r.xy() - sp.xy()).norm();
        closest = closest.min(d);
        // At the setpoint's altitude (150 m) and on the circle, for 60 s of vehicle time.
        if (d - radius).abs() < 50.0 && (-r.z - 150.0).abs() < 5.0 {
            let since = *on_circle_since.get_or_insert(p.time_boot_ms);
            if p.time_boot_ms - since > 60_000 {
                break;
            }
        } else {
            on_circle_since = None;
        }
        assert!(
            p.time_boot_ms - t0 < 400_000,
            "not settled after 400 s (closest {closest:.0} m)"
        );
    }
}
