//! OFFBOARD setpoints end to end: a SET_POSITION_TARGET_LOCAL_NED position 3 km away makes the
//! reference (POSITION_TARGET_GLOBAL_INT) go there and circle it at NAV_LOITER_RAD, at the
//! setpoint's altitude. Loopback, ephemeral ports, `--speed 20`; waits bounded, judged on the
//! vehicle's own time stamps.

mod common;

use std::time::{Duration, Instant};

use common::gcs::Gs;
use mav::MavMessage;
use ndsc_link::mav;
use ndscd::guidance::geo::GeoOrigin;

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

    let sp = nalgebra::Vector3::new(0.0, 3000.0, -150.0);
    gs.send(MavMessage::SET_POSITION_TARGET_LOCAL_NED(
        mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: sp.x as f32,
            y: sp.y as f32,
            z: sp.z as f32,
            type_mask: mav::PositionTargetTypemask::from_bits_truncate(0b0000_1111_1111_1000),
            target_system: 1,
            target_component: 1,
            coordinate_frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        },
    ));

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
