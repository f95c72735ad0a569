//! The scenario's `[origin]` is where the simulator's GLOBAL_POSITION_INT is published around
//! (the daemon's local frame reads the same table).

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use ndsc_link::{mav::MavMessage, MavSocket};
use ndsc_sim::shell::telemetry::Home;

mod common;
use common::{heartbeat, root, spawn_sim};

#[test]
fn global_position_is_published_around_the_scenario_origin() {
    let helix = std::fs::read_to_string(root().join("configs/scenarios/helix.toml")).unwrap();
    let origin = "[origin]\nlat_deg = 47.397742\nlon_deg = 8.545594\nalt_m = 488.0\n";
    assert!(helix.contains(origin));
    let text = helix
        .replace(
            origin,
            "[origin]\nlat_deg = -35.3632621\nlon_deg = 149.1652374\nalt_m = 584.0\n",
        )
        .replace(
            "\"../airframes/",
            &format!("\"{}/configs/airframes/", root().display()),
        );
    let dir = std::env::temp_dir().join(format!("ndsc-sim-origin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("helix_canberra.toml");
    std::fs::write(&path, text).unwrap();
    let (_child, addr) = spawn_sim(&[
        "--mode",
        "lockstep",
        "--speed",
        "0",
        "--scenario",
        path.to_str().unwrap(),
    ]);
    let mut sock = MavSocket::bind("127.0.0.1:0", 255, 190).unwrap();
    sock.send_to(&[heartbeat()], addr).unwrap();
    let want = Home {
        lat_deg: -35.3632621,
        lon_deg: 149.1652374,
        alt_m: 584.0,
    }
    .geodetic(&Vector3::new(940.0, -20.0, -75.0));
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut got = None;
    while got.is_none() && Instant::now() < deadline {
        let Some(r) = sock.recv(Some(Duration::from_secs(1))).unwrap() else {
            continue;
        };
        for f in r.frames {
            if let MavMessage::GLOBAL_POSITION_INT(d) = f.msg {
                got = Some((d.lat, d.lon, d.alt));
            }
        }
    }
    let (lat, lon, alt_mm) = got.expect("no GLOBAL_POSITION_INT within 10 s");
    assert!(
        (lat as f64 * 1e-7 - want.0).abs() < 2e-7,
        "{lat} vs {want:?}"
    );
    assert!(
        (lon as f64 * 1e-7 - want.1).abs() < 2e-7,
        "{lon} vs {want:?}"
    );
    assert!((alt_mm as f64 * 1e-3 - 659.0).abs() < 0.01, "{alt_mm}");
    std::fs::remove_dir_all(&dir).unwrap();
}
