//! The simulator's state as MAVLink messages (pure: no socket, no clock).
//!
//! One state sample is one datagram of frames in this order: ATTITUDE_QUATERNION,
//! LOCAL_POSITION_NED, GLOBAL_POSITION_INT, HIGHRES_IMU, WIND_COV, HIL_STATE_QUATERNION. The
//! last one closes the sample: a receiver that assembles a state from several messages can use
//! it as the end marker, and its `time_usec` is the sample's time that a lockstep controller
//! echoes in HIL_ACTUATOR_CONTROLS.
//!
//! Precision MAVLink carries (what a receiver can get back):
//! - LOCAL_POSITION_NED: position and velocity as float32 (24-bit mantissa: ~6e-5 m at 1 km,
//!   ~4e-6 m/s at 50 m/s);
//! - ATTITUDE_QUATERNION: quaternion and body rates as float32 (~6e-8 relative);
//! - HIGHRES_IMU: specific force [m/s^2] and rates as float32;
//! - WIND_COV: wind NED as float32 [m/s] (the simulator's truth, so a receiver can form the
//!   air-relative velocity);
//! - HIL_STATE_QUATERNION: float32 quaternion and rates, lat/lon int32 1e-7 deg (~1.1 cm), alt
//!   int32 mm, velocity int16 cm/s, airspeeds uint16 cm/s, acceleration int16 mG;
//! - GLOBAL_POSITION_INT: as HIL_STATE_QUATERNION for position, velocity cm/s, heading cdeg.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use nalgebra::{UnitQuaternion, Vector3};

use mav::MavMessage;
use ndsc_link::mav;

// Where local NED (0, 0, 0) sits on the Earth: the shared origin type (`ndsc-geo`), under the
// name the shell's command line uses.
pub use ndsc_geo::GeoOrigin as Home;
use ndsc_geo::G0_MPS2;

/// One state sample as the sensors report it (after noise), in the simulator's frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Sample time [us] since the start of the run.
    pub time_us: u64,
    /// Position NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Inertial velocity NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
    /// Attitude body to NED.
    pub q_nb: UnitQuaternion<f64>,
    /// Body rates [rad/s].
    pub omega_body_radps: Vector3<f64>,
    /// Specific force, body axes [m/s^2].
    pub specific_force_body_mps2: Vector3<f64>,
    /// True airspeed [m/s].
    pub airspeed_mps: f64,
    /// Wind NED [m/s].
    pub wind_ned_mps: Vector3<f64>,
    /// Air density [kg/m^3] (indicated airspeed is derived from it).
    pub air_density_kgpm3: f64,
}

/// ISA sea-level density [kg/m^3] (ICAO Doc 7488).
const RHO0_KGPM3: f64 = 1.225;

fn sat_i16(x: f64) -> i16 {
    if x.is_finite() {
        x.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
    } else {
        0
    }
}

fn sat_u16(x: f64) -> u16 {
    if x.is_finite() {
        x.round().clamp(0.0, u16::MAX as f64) as u16
    } else {
        0
    }
}

fn sat_i32(x: f64) -> i32 {
    if x.is_finite() {
        x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
    } else {
        0
    }
}

/// ISA pressure [Pa] and temperature [degC] at geopotential altitude `h_m` below 11 km
/// (ICAO Doc 7488: T0 = 288.15 K, L = 6.5 K/km, p0 = 101325 Pa, exponent g0 M / (R L) = 5.25588).
pub fn isa_pressure_temperature(h_m: f64) -> (f64, f64) {
    let t_k = 288.15 - 0.0065 * h_m;
    let p = 101_325.0 * (t_k / 288.15).powf(5.255_88);
    (p, t_k - 273.15)
}

/// The messages of one sample, in the documented order (HIL_STATE_QUATERNION last).
pub fn state_messages(m: &Measured, home: &Home) -> Vec<MavMessage> {
    let mut out = Vec::with_capacity(STATE_MESSAGES);
    state_messages_into(m, home, &mut out);
    out
}

/// How many messages one sample is.
pub const STATE_MESSAGES: usize = 6;

/// [`state_messages`] into `out` (cleared first), so a loop can reuse one vector.
pub fn state_messages_into(m: &Measured, home: &Home, out: &mut Vec<MavMessage>) {
    out.clear();
    append_state_messages(m, home, out);
}

/// [`state_messages`] appended to `out` (a fleet's sample: one aircraft after another).
pub fn append_state_messages(m: &Measured, home: &Home, out: &mut Vec<MavMessage>) {
    let q = m.q_nb.quaternion();
    let qf = [q.w as f32, q.i as f32, q.j as f32, q.k as f32];
    let w = m.omega_body_radps;
    let time_boot_ms = (m.time_us / 1000) as u32;
    let (lat, lon, alt) = home.to_geodetic(&m.pos_ned_m);
    let lat_e7 = sat_i32(lat * 1e7);
    let lon_e7 = sat_i32(lon * 1e7);
    let alt_mm = sat_i32(alt * 1000.0);
    let v_cm = m.vel_ned_mps * 100.0;
    let (_, _, yaw) = m.q_nb.euler_angles();
    let hdg_cdeg = (yaw.to_degrees().rem_euclid(360.0) * 100.0).round() as u16 % 36000;
    let acc_mg = m.specific_force_body_mps2 / G0_MPS2 * 1000.0;
    let (p_pa, temp_c) = isa_pressure_temperature(alt);
    let ias = m.airspeed_mps * (m.air_density_kgpm3 / RHO0_KGPM3).max(0.0).sqrt();

    let msgs: [MavMessage; STATE_MESSAGES] = [
        MavMessage::ATTITUDE_QUATERNION(mav::ATTITUDE_QUATERNION_DATA {
            time_boot_ms,
            q1: qf[0],
            q2: qf[1],
            q3: qf[2],
            q4: qf[3],
            rollspeed: w.x as f32,
            pitchspeed: w.y as f32,
            yawspeed: w.z as f32,
            ..Default::default()
        }),
        MavMessage::LOCAL_POSITION_NED(mav::LOCAL_POSITION_NED_DATA {
            time_boot_ms,
            x: m.pos_ned_m.x as f32,
            y: m.pos_ned_m.y as f32,
            z: m.pos_ned_m.z as f32,
            vx: m.vel_ned_mps.x as f32,
            vy: m.vel_ned_mps.y as f32,
            vz: m.vel_ned_mps.z as f32,
        }),
        MavMessage::GLOBAL_POSITION_INT(mav::GLOBAL_POSITION_INT_DATA {
            time_boot_ms,
            lat: lat_e7,
            lon: lon_e7,
            alt: alt_mm,
            relative_alt: sat_i32(-m.pos_ned_m.z * 1000.0),
            vx: sat_i16(v_cm.x),
            vy: sat_i16(v_cm.y),
            vz: sat_i16(v_cm.z),
            hdg: hdg_cdeg,
        }),
        MavMessage::HIGHRES_IMU(mav::HIGHRES_IMU_DATA {
            time_usec: m.time_us,
            xacc: m.specific_force_body_mps2.x as f32,
            yacc: m.specific_force_body_mps2.y as f32,
            zacc: m.specific_force_body_mps2.z as f32,
            xgyro: w.x as f32,
            ygyro: w.y as f32,
            zgyro: w.z as f32,
            abs_pressure: (p_pa / 100.0) as f32,
            pressure_alt: alt as f32,
            temperature: temp_c as f32,
            // xacc..zgyro (bits 0-5), abs_pressure (9), pressure_alt (11), temperature (12).
            fields_updated: mav::HighresImuUpdatedFlags::from_bits_truncate(
                0x3F | 1 << 9 | 1 << 11 | 1 << 12,
            ),
            ..Default::default()
        }),
        MavMessage::WIND_COV(mav::WIND_COV_DATA {
            time_usec: m.time_us,
            wind_x: m.wind_ned_mps.x as f32,
            wind_y: m.wind_ned_mps.y as f32,
            wind_z: m.wind_ned_mps.z as f32,
            var_horiz: 0.0,
            var_vert: 0.0,
            wind_alt: alt as f32,
            horiz_accuracy: 0.0,
            vert_accuracy: 0.0,
        }),
        MavMessage::HIL_STATE_QUATERNION(mav::HIL_STATE_QUATERNION_DATA {
            time_usec: m.time_us,
            attitude_quaternion: qf,
            rollspeed: w.x as f32,
            pitchspeed: w.y as f32,
            yawspeed: w.z as f32,
            lat: lat_e7,
            lon: lon_e7,
            alt: alt_mm,
            vx: sat_i16(v_cm.x),
            vy: sat_i16(v_cm.y),
            vz: sat_i16(v_cm.z),
            ind_airspeed: sat_u16(ias * 100.0),
            true_airspeed: sat_u16(m.airspeed_mps * 100.0),
            xacc: sat_i16(acc_mg.x),
            yacc: sat_i16(acc_mg.y),
            zacc: sat_i16(acc_mg.z),
        }),
    ];
    out.extend(msgs);
}

/// A STATUSTEXT with `text` cut to the 50 characters one message carries.
pub fn statustext(severity: mav::MavSeverity, text: &str) -> MavMessage {
    let mut bytes = [0u8; 50];
    for (b, c) in bytes.iter_mut().zip(text.bytes()) {
        *b = c;
    }
    MavMessage::STATUSTEXT(mav::STATUSTEXT_DATA {
        severity,
        text: bytes.into(),
        ..Default::default()
    })
}

/// The simulator's own heartbeat: a fixed-wing, generic autopilot (it is the aircraft, not
/// the flight controller; ndscd presents the PX4 identity on its own links).
pub fn heartbeat(crashed: bool) -> MavMessage {
    MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: mav::MavType::MAV_TYPE_FIXED_WING,
        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_GENERIC,
        base_mode: mav::MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
        system_status: if crashed {
            mav::MavState::MAV_STATE_FLIGHT_TERMINATION
        } else {
            mav::MavState::MAV_STATE_ACTIVE
        },
        mavlink_version: 3,
    })
}

#[cfg(test)]
#[allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]
mod tests {
    use super::*;

    #[test]
    fn isa_at_sea_level_and_1km() {
        let (p0, t0) = isa_pressure_temperature(0.0);
        assert_eq!(p0, 101_325.0);
        assert!((t0 - 15.0).abs() < 1e-12);
        // ICAO standard atmosphere table: 89 874.6 Pa at 1000 m.
        let (p1, _) = isa_pressure_temperature(1000.0);
        assert!((p1 - 89_874.6).abs() < 5.0, "{p1}");
    }

    #[test]
    fn hil_state_is_last_and_carries_the_time() {
        let m = Measured {
            time_us: 12_000,
            pos_ned_m: Vector3::new(1.0, 2.0, -3.0),
            vel_ned_mps: Vector3::new(50.0, 0.0, -1.0),
            q_nb: UnitQuaternion::identity(),
            omega_body_radps: Vector3::zeros(),
            specific_force_body_mps2: Vector3::new(0.0, 0.0, -G0_MPS2),
            airspeed_mps: 50.0,
            wind_ned_mps: Vector3::zeros(),
            air_density_kgpm3: 1.225,
        };
        let v = state_messages(&m, &Home::default());
        match v.last().unwrap() {
            MavMessage::HIL_STATE_QUATERNION(d) => {
                assert_eq!(d.time_usec, 12_000);
                assert_eq!(d.vx, 5000);
                assert_eq!(d.true_airspeed, 5000);
                assert_eq!(d.ind_airspeed, 5000);
                assert_eq!(d.zacc, -1000);
            }
            other => panic!("{other:?}"),
        }
    }
}
