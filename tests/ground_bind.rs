//! Ground sockets bind to loopback unless configured otherwise (secure by default): the
//! built-in defaults and the shipped configuration keep every socket the daemon binds on
//! 127.0.0.1, and a configured address is the one used.

use std::net::SocketAddr;

use ndscd::config::DaemonConfig;

fn binds(c: &DaemonConfig) -> [SocketAddr; 3] {
    [c.gcs_link.gcs_bind, c.gcs_link.api_bind, c.sim_link.bind]
}

#[test]
fn default_and_shipped_configs_bind_loopback_only() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/ndscd.toml"),
    )
    .unwrap();
    for (what, c) in [
        ("built-in defaults", DaemonConfig::default()),
        ("configs/ndscd.toml", DaemonConfig::parse(&text).unwrap()),
    ] {
        for a in binds(&c) {
            assert!(a.ip().is_loopback(), "{what}: binds {a}");
        }
        // and telemetry goes to loopback peers unless told otherwise
        assert!(c.gcs_link.gcs_address.ip().is_loopback(), "{what}");
        assert!(c.gcs_link.api_address.ip().is_loopback(), "{what}");
    }
}

#[test]
fn a_configured_bind_address_is_the_one_used() {
    let c = DaemonConfig::parse(
        "[gcs_link]\ngcs_bind = \"0.0.0.0:18570\"\napi_bind = \"192.0.2.1:14580\"\n",
    )
    .unwrap();
    assert_eq!(c.gcs_link.gcs_bind, "0.0.0.0:18570".parse().unwrap());
    assert_eq!(c.gcs_link.api_bind, "192.0.2.1:14580".parse().unwrap());
    // the other defaults stay loopback
    assert!(c.sim_link.bind.ip().is_loopback());
}
