//! The telemetry streams as MAVLink (`crate::protocol::streams::Telemetry` -> frames): what each
//! message carries and from where.
//!
//! - Position, velocity, attitude, rates, wind: the state the tick used (the simulator's,
//!   decoded by the sim link); latitude/longitude/altitude from the local frame through
//!   [`Frame::geodetic`](crate::vehicle::frame::Frame::geodetic).
//! - GPS_RAW_INT: a 3D fix of 12 satellites, HDOP 0.8 (a simulated receiver; MAVSDK needs the
//!   fix, QGC shows the count).
//! - SYS_STATUS: gyro, accel, mag, baro, airspeed (differential pressure), GPS and AHRS present,
//!   enabled and healthy (unhealthy when the state is bad); PREARM_CHECK healthy when arming
//!   would pass (MAVSDK's `is_armable`); GEOFENCE healthy unless the
//!   vehicle is outside its fence (MAVProxy prints "fence breach" while the bit is clear). No RC receiver (COM_RC_IN_MODE says none).
//! - Battery: there is no battery model: voltage, current and remaining are "unknown" (UINT16_MAX
//!   and -1 as MAVLink defines them), never invented.
//! - NAV_CONTROLLER_OUTPUT, ATTITUDE_TARGET, POSITION_TARGET_GLOBAL_INT: the reference and the
//!   cascade's bank and angle-of-attack commands (desired pitch = the reference's flight-path
//!   angle + the commanded angle of attack).
//! - NAMED_VALUE_FLOAT: `s_n`, `s_e`, `s_d` (position-loop hypersurface), `z1_pos` [m],
//!   `z1_att` [rad], `eps_pos`/`eta_pos`, `eps_att`/`eta_att` (the filter error rate's peak this
//!   step against the `eta` of Assumption 1).
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use mav::MavMessage;
use ndsc_link::mav;

use super::translate::{mission_current, Geo, Wire};
use crate::protocol::mission as mp;
use crate::protocol::streams::{Stream, Telemetry};

pub(crate) fn ms(t_s: f64) -> u32 {
    (t_s.max(0.0) * 1e3).round() as u32
}
fn us(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e6).round() as u64
}
fn e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}
fn clamp_i16(x: f64) -> i16 {
    x.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}
/// Heading [rad] -> [0, 360) degrees.
fn deg360(rad: f64) -> f64 {
    rad.to_degrees().rem_euclid(360.0)
}

/// The SYS_STATUS sensor bits: present and enabled, and healthy unless the state is bad.
pub fn sys_status_bits(t: &Telemetry) -> (u32, u32, u32) {
    use mav::MavSysStatusSensor as S;
    let sensors = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | S::MAV_SYS_STATUS_SENSOR_3D_MAG
        | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | S::MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
        | S::MAV_SYS_STATUS_SENSOR_GPS
        | S::MAV_SYS_STATUS_AHRS;
    let control = S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | S::MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | S::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    let present = sensors | control | S::MAV_SYS_STATUS_PREARM_CHECK;
    let mut health = control;
    if !t.state_bad {
        health |= sensors;
    }
    if t.armable {
        health |= S::MAV_SYS_STATUS_PREARM_CHECK;
    }
    // MAVProxy prints "fence breach" while the geofence bit is not healthy.
    if !t.fence_breached {
        health |= S::MAV_SYS_STATUS_GEOFENCE;
    }
    (present.bits(), present.bits(), health.bits())
}

/// The message(s) of stream `s` at telemetry `t`.
pub fn stream(s: Stream, t: &Telemetry, geo: &Geo, mc: &mp::MissionCurrent) -> Vec<Wire> {
    let st = &t.state;
    let pos = st.vehicle.pos_ned_m;
    let vel = st.vehicle.vel_ned_mps;
    let (lat, lon, alt) = geo.geodetic(&pos);
    let home_up = -geo.home_ned_m.z;
    let (roll, pitch, yaw) = st.vehicle.q_nb.euler_angles();
    let w = st.vehicle.omega_body_radps;
    let one = |m: MavMessage| vec![Wire::Msg(m)];
    match s {
        Stream::SysStatus => {
            let (p, e, h) = sys_status_bits(t);
            one(MavMessage::SYS_STATUS(mav::SYS_STATUS_DATA {
                onboard_control_sensors_present: mav::MavSysStatusSensor::from_bits_truncate(p),
                onboard_control_sensors_enabled: mav::MavSysStatusSensor::from_bits_truncate(e),
                onboard_control_sensors_health: mav::MavSysStatusSensor::from_bits_truncate(h),
                load: 0,
                voltage_battery: u16::MAX, // no battery model: "unknown"
                current_battery: -1,
                battery_remaining: -1,
                drop_rate_comm: 0,
                errors_comm: 0,
                errors_count1: 0,
                errors_count2: 0,
                errors_count3: 0,
                errors_count4: 0,
                // none of the extended sensors (the crate's default would claim the first)
                onboard_control_sensors_present_extended: mav::MavSysStatusSensorExtended::empty(),
                onboard_control_sensors_enabled_extended: mav::MavSysStatusSensorExtended::empty(),
                onboard_control_sensors_health_extended: mav::MavSysStatusSensorExtended::empty(),
            }))
        }
        Stream::SystemTime => {
            let unix_us = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_micros() as u64);
            one(MavMessage::SYSTEM_TIME(mav::SYSTEM_TIME_DATA {
                time_unix_usec: unix_us,
                time_boot_ms: ms(t.t_s),
            }))
        }
        Stream::ExtendedSysState => one(MavMessage::EXTENDED_SYS_STATE(
            mav::EXTENDED_SYS_STATE_DATA {
                vtol_state: mav::MavVtolState::MAV_VTOL_STATE_FW,
                landed_state: if st.crashed {
                    mav::MavLandedState::MAV_LANDED_STATE_ON_GROUND
                } else {
                    mav::MavLandedState::MAV_LANDED_STATE_IN_AIR
                },
            },
        )),
        Stream::HomePosition => {
            let (hlat, hlon, halt) = geo.home_geodetic();
            one(MavMessage::HOME_POSITION(mav::HOME_POSITION_DATA {
                latitude: e7(hlat),
                longitude: e7(hlon),
                altitude: (halt * 1e3).round() as i32,
                x: geo.home_ned_m.x as f32,
                y: geo.home_ned_m.y as f32,
                z: geo.home_ned_m.z as f32,
                q: [1.0, 0.0, 0.0, 0.0],
                approach_x: 0.0,
                approach_y: 0.0,
                approach_z: 0.0,
                time_usec: 0, // not stamped
            }))
        }
        Stream::GlobalPositionInt => one(MavMessage::GLOBAL_POSITION_INT(
            mav::GLOBAL_POSITION_INT_DATA {
                time_boot_ms: ms(t.t_s),
                lat: e7(lat),
                lon: e7(lon),
                alt: (alt * 1e3).round() as i32,
                relative_alt: ((-pos.z - home_up) * 1e3).round() as i32,
                vx: clamp_i16(vel.x * 100.0),
                vy: clamp_i16(vel.y * 100.0),
                vz: clamp_i16(vel.z * 100.0),
                hdg: (deg360(yaw) * 100.0).round() as u16 % 36000,
            },
        )),
        Stream::GpsRawInt => {
            let gs = vel.xy().norm();
            one(MavMessage::GPS_RAW_INT(mav::GPS_RAW_INT_DATA {
                time_usec: us(t.t_s),
                lat: e7(lat),
                lon: e7(lon),
                alt: (alt * 1e3).round() as i32,
                eph: 80, // HDOP 0.8 (a good simulated fix)
                epv: 120,
                vel: (gs * 100.0).round().min(65534.0) as u16,
                cog: (deg360(vel.y.atan2(vel.x)) * 100.0).round() as u16 % 36000,
                fix_type: mav::GpsFixType::GPS_FIX_TYPE_3D_FIX,
                satellites_visible: 12,
                // extensions: 0 = not reported (no ellipsoid altitude, accuracies or yaw)
                alt_ellipsoid: 0,
                h_acc: 0,
                v_acc: 0,
                vel_acc: 0,
                hdg_acc: 0,
                yaw: 0,
            }))
        }
        Stream::LocalPositionNed => one(MavMessage::LOCAL_POSITION_NED(
            mav::LOCAL_POSITION_NED_DATA {
                time_boot_ms: ms(t.t_s),
                x: pos.x as f32,
                y: pos.y as f32,
                z: pos.z as f32,
                vx: vel.x as f32,
                vy: vel.y as f32,
                vz: vel.z as f32,
            },
        )),
        Stream::Attitude => one(MavMessage::ATTITUDE(mav::ATTITUDE_DATA {
            time_boot_ms: ms(t.t_s),
            roll: roll as f32,
            pitch: pitch as f32,
            yaw: yaw as f32,
            rollspeed: w.x as f32,
            pitchspeed: w.y as f32,
            yawspeed: w.z as f32,
        })),
        Stream::AttitudeQuaternion => {
            let q = st.vehicle.q_nb.quaternion();
            one(MavMessage::ATTITUDE_QUATERNION(
                mav::ATTITUDE_QUATERNION_DATA {
                    time_boot_ms: ms(t.t_s),
                    q1: q.w as f32,
                    q2: q.i as f32,
                    q3: q.j as f32,
                    q4: q.k as f32,
                    rollspeed: w.x as f32,
                    pitchspeed: w.y as f32,
                    yawspeed: w.z as f32,
                    repr_offset_q: [0.0; 4], // not used
                },
            ))
        }
        Stream::VfrHud => one(MavMessage::VFR_HUD(mav::VFR_HUD_DATA {
            airspeed: st.vehicle.airspeed_mps as f32,
            groundspeed: vel.xy().norm() as f32,
            alt: alt as f32,
            climb: -vel.z as f32,
            heading: deg360(yaw).round() as i16 % 360,
            throttle: (t.cmd.throttle.clamp(0.0, 1.0) * 100.0).round() as u16,
        })),
        Stream::NavControllerOutput => {
            let r = &t.reference;
            let d = r.pos_ned_m - pos;
            let along = r.vel_ned_mps.xy();
            let xtrack = if along.norm() > 1e-6 {
                let u = along / along.norm();
                u.x * d.y - u.y * d.x
            } else {
                0.0
            };
            let gamma_ref = (-r.vel_ned_mps.z).atan2(r.vel_ned_mps.xy().norm().max(1e-6));
            one(MavMessage::NAV_CONTROLLER_OUTPUT(
                mav::NAV_CONTROLLER_OUTPUT_DATA {
                    nav_roll: t.bank_cmd_rad.to_degrees() as f32,
                    nav_pitch: (gamma_ref + t.alpha_cmd_rad).to_degrees() as f32,
                    alt_error: (-r.pos_ned_m.z + pos.z) as f32,
                    aspd_error: (t.airspeed_target_mps - st.vehicle.airspeed_mps) as f32,
                    xtrack_error: xtrack as f32,
                    nav_bearing: deg360(along.y.atan2(along.x)).round() as i16,
                    target_bearing: deg360(d.y.atan2(d.x)).round() as i16,
                    wp_dist: d.xy().norm().round().min(65535.0) as u16,
                },
            ))
        }
        Stream::AttitudeTarget => {
            let v = t.reference.vel_ned_mps;
            let gamma_ref = (-v.z).atan2(v.xy().norm().max(1e-6));
            let q = nalgebra::UnitQuaternion::from_euler_angles(
                t.bank_cmd_rad,
                gamma_ref + t.alpha_cmd_rad,
                v.y.atan2(v.x),
            );
            let q = q.quaternion();
            use mav::AttitudeTargetTypemask as A;
            one(MavMessage::ATTITUDE_TARGET(mav::ATTITUDE_TARGET_DATA {
                time_boot_ms: ms(t.t_s),
                q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
                body_roll_rate: 0.0,
                body_pitch_rate: 0.0,
                body_yaw_rate: 0.0,
                thrust: t.cmd.throttle as f32,
                type_mask: A::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                    | A::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                    | A::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
            }))
        }
        Stream::PositionTargetGlobalInt => {
            let r = &t.reference;
            let (rlat, rlon, ralt) = geo.geodetic(&r.pos_ned_m);
            use mav::PositionTargetTypemask as P;
            #[allow(deprecated)]
            let frame = mav::MavFrame::MAV_FRAME_GLOBAL_INT;
            one(MavMessage::POSITION_TARGET_GLOBAL_INT(
                mav::POSITION_TARGET_GLOBAL_INT_DATA {
                    time_boot_ms: ms(t.t_s),
                    lat_int: e7(rlat),
                    lon_int: e7(rlon),
                    alt: ralt as f32,
                    vx: r.vel_ned_mps.x as f32,
                    vy: r.vel_ned_mps.y as f32,
                    vz: r.vel_ned_mps.z as f32,
                    afx: r.acc_ned_mps2.x as f32,
                    afy: r.acc_ned_mps2.y as f32,
                    afz: r.acc_ned_mps2.z as f32,
                    yaw: r.vel_ned_mps.y.atan2(r.vel_ned_mps.x) as f32,
                    yaw_rate: 0.0,
                    type_mask: P::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
                    coordinate_frame: frame,
                },
            ))
        }
        Stream::ServoOutputRaw => {
            // PWM as PX4 maps a normalised output: 1500 +- 500 us for surfaces, 1000..2000 throttle.
            let pwm = |x: f64| (1500.0 + 500.0 * x.clamp(-1.0, 1.0)).round() as u16;
            one(MavMessage::SERVO_OUTPUT_RAW(mav::SERVO_OUTPUT_RAW_DATA {
                time_usec: us(t.t_s) as u32,
                servo1_raw: pwm(t.cmd.roll),
                servo2_raw: pwm(t.cmd.pitch),
                servo3_raw: pwm(t.cmd.yaw),
                servo4_raw: (1000.0 + 1000.0 * t.cmd.throttle.clamp(0.0, 1.0)).round() as u16,
                ..Default::default()
            }))
        }
        Stream::MissionCurrent => vec![mission_current(mc)],
        Stream::BatteryStatus => one(MavMessage::BATTERY_STATUS(mav::BATTERY_STATUS_DATA {
            current_consumed: -1,
            energy_consumed: -1,
            temperature: i16::MAX,
            voltages: [u16::MAX; 10], // no battery model: unknown
            current_battery: -1,
            id: 0,
            battery_function: mav::MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
            mavtype: mav::MavBatteryType::MAV_BATTERY_TYPE_UNKNOWN,
            battery_remaining: -1,
            time_remaining: 0, // unknown
            charge_state: mav::MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_UNDEFINED,
            voltages_ext: [0; 4], // no further cells
            mode: mav::MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
            fault_bitmask: mav::MavBatteryFault::empty(),
        })),
        Stream::WindCov => one(MavMessage::WIND_COV(mav::WIND_COV_DATA {
            time_usec: us(t.t_s),
            wind_x: st.wind_ned_mps.x as f32,
            wind_y: st.wind_ned_mps.y as f32,
            wind_z: st.wind_ned_mps.z as f32,
            var_horiz: 0.0, // the simulator's truth
            var_vert: 0.0,
            wind_alt: alt as f32,
            horiz_accuracy: 0.0,
            vert_accuracy: 0.0,
        })),
        Stream::Altitude => one(MavMessage::ALTITUDE(mav::ALTITUDE_DATA {
            time_usec: us(t.t_s),
            altitude_monotonic: alt as f32,
            altitude_amsl: alt as f32,
            altitude_local: -pos.z as f32,
            altitude_relative: (-pos.z - home_up) as f32,
            altitude_terrain: f32::NAN,
            bottom_clearance: f32::NAN,
        })),
        Stream::ControllerFigures => {
            let nv = |name: &str, v: f64| {
                let mut b = [0u8; 10];
                super::translate::copy_prefix(&mut b, name.as_bytes());
                Wire::Msg(MavMessage::NAMED_VALUE_FLOAT(mav::NAMED_VALUE_FLOAT_DATA {
                    time_boot_ms: ms(t.t_s),
                    value: v as f32,
                    name: b.into(),
                }))
            };
            vec![
                nv("s_n", t.s_pos.x),
                nv("s_e", t.s_pos.y),
                nv("s_d", t.s_pos.z),
                nv("z1_pos", t.z1_pos_m),
                nv("z1_att", t.z1_att_rad),
                nv("eps_pos", t.eps_rate_pos),
                nv("eta_pos", t.eta_pos),
                nv("eps_att", t.eps_rate_att),
                nv("eta_att", t.eta_att),
            ]
        }
    }
}
