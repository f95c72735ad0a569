//! A `.plan` with a geofence and rally points given to `ndscd up --mission`: both are stored
//! before t = 0 as if uploaded, and a ground station downloads them (MISSION_REQUEST_LIST of
//! MAV_MISSION_TYPE_FENCE / _RALLY) as the items QGC would have sent. A fence that excludes
//! home refuses the start with a clear error. Loopback, ephemeral ports, bounded waits.

mod common;

use common::gcs::{scratch, Gs};
use mav::MavMessage;
use ndsc_link::mav;
use serde_json::json;

/// configs/missions/square.plan with `geoFence` and `rallyPoints` filled in.
fn plan_with(fence: serde_json::Value, rally: serde_json::Value) -> String {
    let text =
        std::fs::read_to_string(common::root().join("configs/missions/square.plan")).unwrap();
    let mut plan: serde_json::Value = serde_json::from_str(&text).unwrap();
    plan["geoFence"] = fence;
    plan["rallyPoints"] = rally;
    plan.to_string()
}

fn count_of(gs: &mut Gs, mission_type: mav::MavMissionType) -> u16 {
    gs.send(MavMessage::MISSION_REQUEST_LIST(
        mav::MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type,
        },
    ));
    match gs
        .until(|f| matches!(&f.msg, MavMessage::MISSION_COUNT(c) if c.mission_type == mission_type))
        .msg
    {
        MavMessage::MISSION_COUNT(c) => c.count,
        _ => unreachable!(),
    }
}

fn item(gs: &mut Gs, mission_type: mav::MavMissionType, seq: u16) -> mav::MISSION_ITEM_INT_DATA {
    gs.send(MavMessage::MISSION_REQUEST_INT(
        mav::MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            mission_type,
        },
    ));
    match gs
        .until(|f| matches!(&f.msg, MavMessage::MISSION_ITEM_INT(i) if i.seq == seq && i.mission_type == mission_type))
        .msg
    {
        MavMessage::MISSION_ITEM_INT(i) => i,
        _ => unreachable!(),
    }
}

#[test]
fn a_plans_fence_and_rally_points_are_stored_and_served() {
    let dir = scratch("fence-plan");
    let plan = dir.join("fenced.plan");
    let fence = json!({ "version": 2,
        "polygons": [{ "inclusion": true, "version": 1,
            "polygon": [[47.37, 8.50], [47.37, 8.60], [47.43, 8.60], [47.43, 8.50]] }],
        "circles": [{ "inclusion": false, "version": 1,
            "circle": { "center": [47.41, 8.56], "radius": 120.0 } }] });
    let rally = json!({ "version": 2, "points": [[47.40, 8.55, 90.0]] });
    std::fs::write(&plan, plan_with(fence, rally)).unwrap();
    let mut gs = Gs::launch_with(
        "fence-plan-up",
        None,
        "10",
        "600",
        &["--mission", plan.to_str().unwrap()],
    );
    use mav::MavMissionType as T;
    assert_eq!(count_of(&mut gs, T::MAV_MISSION_TYPE_FENCE), 5);
    let v = item(&mut gs, T::MAV_MISSION_TYPE_FENCE, 2);
    assert_eq!(
        v.command,
        mav::MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    );
    assert_eq!((v.param1, v.x, v.y), (4.0, 474_300_000, 86_000_000));
    let c = item(&mut gs, T::MAV_MISSION_TYPE_FENCE, 4);
    assert_eq!(c.command, mav::MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION);
    assert_eq!(c.param1, 120.0);
    assert_eq!(count_of(&mut gs, T::MAV_MISSION_TYPE_RALLY), 1);
    let r = item(&mut gs, T::MAV_MISSION_TYPE_RALLY, 0);
    assert_eq!(r.command, mav::MavCmd::MAV_CMD_NAV_RALLY_POINT);
    assert_eq!((r.x, r.y, r.z), (474_000_000, 85_500_000, 90.0));
}

#[test]
fn a_plan_whose_fence_excludes_home_flies_nothing() {
    let dir = scratch("fence-plan-bad");
    let plan = dir.join("away.plan");
    let fence = json!({ "version": 2, "polygons": [],
        "circles": [{ "inclusion": true, "version": 1,
            "circle": { "center": [47.50, 8.545594], "radius": 300.0 } }] });
    std::fs::write(
        &plan,
        plan_with(fence, json!({ "version": 2, "points": [] })),
    )
    .unwrap();
    let out = common::ndscd()
        .args(["up", "--speed", "10", "--duration", "5", "--quiet"])
        .args(["--gcs-bind", "127.0.0.1:0", "--api-bind", "127.0.0.1:0"])
        .arg("--state-dir")
        .arg(dir.join("state"))
        .arg("--log-dir")
        .arg(dir.join("logs"))
        .arg("--mission")
        .arg(&plan)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("geofence") && err.contains("home is outside every inclusion zone"),
        "{err}"
    );
}
