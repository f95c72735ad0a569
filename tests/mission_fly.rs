//! A small mission flown closed-loop in one process: uploaded through the mission protocol state
//! machine, stored, turned into a reference by the mission guidance, tracked by the real cascade
//! on the 6-DOF Cessna 182 of the simulator (a test-local loop like `ndscd batch`'s). Every item
//! must be reached in order and the mission must complete.

mod common;

use std::path::Path;

use nalgebra::Vector3;
use ndsc_sim::{Airframe, Scenario, Simulator};
use ndscd::airframe_model::NominalAirframe;
use ndscd::flight::{Cascade, CascadeConfig, VehicleState};
use ndscd::guidance::geo::GeoOrigin;
use ndscd::guidance::mission::{MissionContext, MissionEvent, MissionGuidance, NavParams};
use ndscd::guidance::path::PosVel;
use ndscd::guidance::Reference;
use ndscd::protocol::mission::{
    Incoming, MissionCount, MissionItemInt, MissionResult, Outgoing, MISSION_TYPE_MISSION,
};
use ndscd::protocol::Endpoint;

use common::mission_machine::Machine;

const GCS: Endpoint = Endpoint {
    system_id: 255,
    component_id: 190,
};

/// MISSION_ITEM_INT for a point at north, east [m] and `alt` above home, as a GCS would send it.
fn item(
    seq: u16,
    command: u16,
    frame: u8,
    params: [f32; 4],
    ne: (f64, f64),
    alt: f32,
) -> MissionItemInt {
    let (lat, lon, _) = GeoOrigin::default().to_geodetic(&Vector3::new(ne.0, ne.1, 0.0));
    MissionItemInt {
        seq,
        frame,
        command,
        current: 0,
        autocontinue: 1,
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        x: (lat * 1e7).round() as i32,
        y: (lon * 1e7).round() as i32,
        z: alt,
        mission_type: MISSION_TYPE_MISSION,
    }
}

fn upload(m: &mut Machine, items: &[MissionItemInt]) {
    let mut out = m.handle(
        Incoming::Count(MissionCount {
            count: items.len() as u16,
            mission_type: MISSION_TYPE_MISSION,
        }),
        GCS,
        0.0,
    );
    for it in items {
        out = m.handle(Incoming::Item(*it), GCS, 0.0);
    }
    assert!(matches!(
        out[0],
        Outgoing::Ack { msg, .. } if msg.r#type == MissionResult::Accepted as u8
    ));
}

/// What a closed-loop run produced.
struct Flown {
    reached: Vec<u16>,
    complete_at: Option<f64>,
    /// Largest 3-D distance aircraft - reference after the first 30 s [m].
    max_err_m: f64,
    proto: Machine,
    /// Final aircraft position NED [m].
    end_pos_ned_m: Vector3<f64>,
}

fn ctx() -> MissionContext {
    MissionContext {
        origin: GeoOrigin::default(),
        home_ned_m: Vector3::zeros(),
    }
}

/// Uploads `items`, then flies them for `duration_s` from home, 100 m up, heading north at the
/// trim speed: simulator + cascade at 250 Hz, the mission guidance in between.
fn fly(items: &[MissionItemInt], duration_s: f64) -> Flown {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scenario = Scenario::load(&root.join("configs/scenarios/helix.toml")).unwrap();
    scenario.initial.pos_ned_m = [0.0, 0.0, -100.0];
    scenario.initial.heading_rad = 0.0;
    let airframe = Airframe::load(&scenario.airframe_path(root)).unwrap();
    let config = CascadeConfig::default();
    let mut sim = Simulator::new(airframe.clone(), &scenario).unwrap();
    let mut cascade =
        Cascade::new(&config, NominalAirframe::new(airframe, &config.limits)).unwrap();
    let mut proto = Machine::new();
    upload(&mut proto, items);

    let rate_hz = 250.0;
    let dt = 1.0 / rate_hz;
    let s0 = *sim.state();
    let start = Reference {
        pos_ned_m: s0.body.pos_ned_m,
        vel_ned_mps: s0.vel_ned_mps,
        ..Reference::default()
    };
    let mut guidance = MissionGuidance::new(
        proto.store().items(),
        proto.store().current(),
        ctx(),
        NavParams::default(),
        &start,
        0.0,
    );
    let mut reached = Vec::new();
    let mut complete_at = None;
    let mut max_err = 0.0f64;
    let n = (duration_s * rate_hz) as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        let s = *sim.state();
        assert!(!s.crashed, "crashed at {t} s");
        let pv = PosVel {
            pos_ned_m: s.body.pos_ned_m,
            vel_ned_mps: s.vel_ned_mps,
        };
        let (r, events) = guidance.step(t, &pv);
        for e in events {
            match e {
                MissionEvent::ItemReached(seq) => {
                    proto.item_reached(seq);
                    reached.push(seq);
                }
                MissionEvent::CurrentChanged(seq) => {
                    proto.current_progressed(seq);
                }
                MissionEvent::Complete => {
                    complete_at.get_or_insert(t);
                }
            }
        }
        if t > 30.0 {
            let e = (s.body.pos_ned_m - r.pos_ned_m).norm();
            if e > max_err {
                max_err = e;
                if std::env::var("MISSION_FLY_DEBUG").is_ok() {
                    eprintln!(
                        "t {t:.2} err {:?} ref acc {:?} vel {:?} V {:.1}",
                        s.body.pos_ned_m - r.pos_ned_m,
                        r.acc_ned_mps2,
                        r.vel_ned_mps,
                        s.airspeed_mps
                    );
                }
            }
        }
        let (cmd, _) = cascade.step(&VehicleState::from(&s), &r, dt);
        sim.step(&cmd.into(), dt);
    }
    eprintln!(
        "reached {reached:?}, complete at {complete_at:?} s, max tracking error after 30 s \
         {max_err:.2} m"
    );
    Flown {
        reached,
        complete_at,
        max_err_m: max_err,
        proto,
        end_pos_ned_m: sim.state().body.pos_ned_m,
    }
}

#[test]
fn the_cascade_flies_a_small_mission_reaching_every_item_in_order() {
    // A 1.5 km box with a climb, a DO_CHANGE_SPEED and MAVSDK's 1 m acceptance radius.
    let nan = f32::NAN;
    let wp = 16;
    let rel = 6; // MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    let items = [
        item(0, wp, rel, [nan, 1.0, nan, nan], (1500.0, 0.0), 100.0),
        item(1, 178, 2, [0.0, 45.0, -1.0, 0.0], (0.0, 0.0), 0.0),
        item(2, wp, rel, [nan, 1.0, nan, nan], (1500.0, 1500.0), 130.0),
        item(3, wp, rel, [nan, 1.0, nan, nan], (0.0, 1500.0), 130.0),
        item(4, wp, rel, [nan, 1.0, nan, nan], (0.0, 0.0), 100.0),
    ];
    let f = fly(&items, 200.0);
    assert_eq!(f.reached, vec![0, 1, 2, 3, 4]);
    assert_eq!(f.proto.mission_current().seq, 4);
    // 6 km of legs at no more than 50 m/s: at least 120 s (measured 159.6 s).
    let t = f.complete_at.expect("mission never completed");
    assert!(t > 120.0 && t < 200.0, "{t}");
    // The reference turns at 20 deg of bank (NavParams' default, inside the position loop's
    // 4.5 m/s^2 output limit): the cascade stays within the helix acceptance's 5 m band after the
    // first 30 s (measured 2.99 m; with a 45 deg reference it ran 250 m wide and finally crashed).
    assert!(f.max_err_m < 5.0, "max tracking error {} m", f.max_err_m);
}

#[test]
fn takeoff_loiter_turns_and_rtl_items_in_closed_loop() {
    let rel = 3; // MAV_FRAME_GLOBAL_RELATIVE_ALT
    let items = [
        item(0, 22, rel, [0.0; 4], (0.0, 0.0), 150.0),
        item(1, 18, rel, [1.0, 0.0, 0.0, 0.0], (3000.0, 0.0), 150.0),
        item(2, 20, 2, [0.0; 4], (0.0, 0.0), 0.0),
    ];
    let mut items = items;
    items[0].x = 0; // takeoff without a position: climb on the current course
    items[0].y = 0;
    let f = fly(&items, 420.0);
    assert_eq!(f.reached, vec![0, 1, 2]);
    assert!(f.complete_at.is_some(), "RTL never arrived");
    // Measured 7.48 m, at 181 s: the aircraft lags the reference along track while it turns
    // for home (3.6 m/s^2) and descends from 150 to 100 m at the same time; the box mission
    // (climbs and turns, never both) stays within 3 m. A cascade property, reported; bounded
    // here at twice the 5 m band.
    assert!(f.max_err_m < 10.0, "max tracking error {} m", f.max_err_m);
    // Loitering over home at RTL_RETURN_ALT on NAV_LOITER_RAD.
    let p = NavParams::default();
    let d = f.end_pos_ned_m.xy().norm();
    assert!((d - p.nav_loiter_rad_m).abs() < 10.0, "{d}");
    assert!((-f.end_pos_ned_m.z - p.rtl_return_alt_m).abs() < 5.0);
}
