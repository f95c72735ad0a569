//! The link to the simulator: HIL_ACTUATOR_CONTROLS out, the state messages in, translated into
//! [`ndsc_sim::SimState`] (MAVLink types stop here).
//!
//! What the daemon reconstructs and from which message (the simulator's [`telemetry`] order;
//! precision is float32 unless said):
//! - time: HIL_STATE_QUATERNION `time_usec` (exact), the message that closes a sample;
//! - position and velocity NED: LOCAL_POSITION_NED;
//! - attitude and body rates: ATTITUDE_QUATERNION (re-normalised);
//! - specific force: HIGHRES_IMU;
//! - wind: WIND_COV (the simulator's truth; zero if absent), hence the air-relative velocity,
//!   airspeed, alpha and beta (Beard & McLain eq. 2.7 inverted);
//! - air density: ISA at `-pd`, the same altitude the physics uses;
//! - not carried: surface positions and throttle after the actuators (left at zero), and the
//!   simulator's `on_ground` truth (left false: the vehicle infers landing itself);
//! - `crashed`: set (for good) by the simulator's `CRASHED` STATUSTEXT.
//!
//! A sample whose pieces do not all carry the closing message's time is counted as incomplete
//! and dropped rather than mixed.
//!
//! [`telemetry`]: ndsc_sim::shell::telemetry
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::io;
use std::net::SocketAddr;
use std::time::Instant;

use mav::MavMessage;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use ndsc_link::{mav, split_frames, AsyncMavSocket, Encoder, FrameAt, LinkStats};
use ndsc_sim::{ActuatorCommand, RigidBodyState, SimState, SurfaceDeflections};

/// One state from the simulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSample {
    /// The simulator's sample time [us] (echoed in lockstep).
    pub time_us: u64,
    /// The state as the daemon knows it.
    pub state: SimState,
    /// When the datagram closing the sample arrived (wall clock).
    pub received: Instant,
}

/// Something the simulator said besides its state. (Not boxed: a state is the common case and
/// lives for one tick.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum SimEvent {
    /// A complete state sample.
    State(SimSample),
    /// A STATUSTEXT from the simulator (severity as MAVLink's 0..7, text).
    Text(u8, String),
}

/// The events one datagram completed, in order, each with the index of the vehicle it is about
/// (0 for the only one; k for the fleet's system id k + 1): iterate to take them. The common
/// case, one state, is kept inline, so a control period allocates nothing for it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimEvents {
    first: Option<(usize, SimEvent)>,
    rest: Vec<(usize, SimEvent)>,
}

impl SimEvents {
    fn push(&mut self, e: (usize, SimEvent)) {
        if self.first.is_none() {
            self.first = Some(e);
        } else {
            self.rest.push(e);
        }
    }

    /// How many events.
    pub fn len(&self) -> usize {
        usize::from(self.first.is_some()) + self.rest.len()
    }

    /// No event.
    pub fn is_empty(&self) -> bool {
        self.first.is_none()
    }
}

impl IntoIterator for SimEvents {
    type Item = (usize, SimEvent);
    type IntoIter = std::iter::Chain<
        std::option::IntoIter<(usize, SimEvent)>,
        std::vec::IntoIter<(usize, SimEvent)>,
    >;

    fn into_iter(self) -> Self::IntoIter {
        self.first.into_iter().chain(self.rest)
    }
}

/// Copies of the frames sent and received since the last [`SimLink::take_captured`], in
/// buffers kept from one period to the next (a `.tlog` of the link allocates nothing per
/// period once warm).
#[derive(Debug, Default)]
struct Capture {
    frames: Vec<Vec<u8>>,
    /// How many of `frames` hold this period's frames.
    len: usize,
}

impl Capture {
    fn push(&mut self, bytes: &[u8]) {
        match self.frames.get_mut(self.len) {
            Some(v) => {
                v.clear();
                v.extend_from_slice(bytes);
            }
            None => self.frames.push(bytes.to_vec()),
        }
        self.len += 1;
    }

    fn take(&mut self) -> &[Vec<u8>] {
        let n = std::mem::take(&mut self.len);
        self.frames.get(..n).unwrap_or_default()
    }
}

/// Counters of the translation (on top of the socket's [`LinkStats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AssemblyStats {
    /// Samples assembled.
    pub samples: u64,
    /// Samples dropped because a piece was missing or from another time.
    pub incomplete: u64,
    /// Samples with a non-finite field (passed on: the controller holds its output).
    pub non_finite: u64,
}

#[derive(Clone, Copy, Debug, Default)]
struct Partial {
    local: Option<(u32, [f32; 6])>,
    att: Option<(u32, [f32; 7])>,
    imu: Option<(u64, [f32; 3])>,
    wind: Option<(u64, [f32; 3])>,
}

/// Builds [`SimState`]s from the simulator's messages (pure).
#[derive(Clone, Debug, Default)]
pub struct Assembler {
    partial: Partial,
    crashed: bool,
    /// Counters.
    pub stats: AssemblyStats,
}

impl Assembler {
    /// Feeds one message; returns an event when one is complete.
    pub fn handle(&mut self, msg: &MavMessage, received: Instant) -> Option<SimEvent> {
        match msg {
            MavMessage::LOCAL_POSITION_NED(d) => {
                self.partial.local = Some((d.time_boot_ms, [d.x, d.y, d.z, d.vx, d.vy, d.vz]));
            }
            MavMessage::ATTITUDE_QUATERNION(d) => {
                self.partial.att = Some((
                    d.time_boot_ms,
                    [
                        d.q1,
                        d.q2,
                        d.q3,
                        d.q4,
                        d.rollspeed,
                        d.pitchspeed,
                        d.yawspeed,
                    ],
                ));
            }
            MavMessage::HIGHRES_IMU(d) => {
                self.partial.imu = Some((d.time_usec, [d.xacc, d.yacc, d.zacc]))
            }
            MavMessage::WIND_COV(d) => {
                self.partial.wind = Some((d.time_usec, [d.wind_x, d.wind_y, d.wind_z]))
            }
            MavMessage::STATUSTEXT(d) => {
                let text = d
                    .text
                    .to_str()
                    .unwrap_or("")
                    .trim_end_matches('\0')
                    .to_string();
                if text.contains("CRASHED") {
                    self.crashed = true;
                }
                return Some(SimEvent::Text(d.severity as u8, text));
            }
            MavMessage::HIL_STATE_QUATERNION(d) => {
                let p = std::mem::take(&mut self.partial);
                return match self.build(d, &p) {
                    Some(state) => {
                        self.stats.samples += 1;
                        Some(SimEvent::State(SimSample {
                            time_us: d.time_usec,
                            state,
                            received,
                        }))
                    }
                    None => {
                        self.stats.incomplete += 1;
                        None
                    }
                };
            }
            _ => {}
        }
        None
    }

    fn build(&mut self, h: &mav::HIL_STATE_QUATERNION_DATA, p: &Partial) -> Option<SimState> {
        let ms = (h.time_usec / 1000) as u32;
        let (t_local, l) = p.local?;
        let (t_att, a) = p.att?;
        if t_local != ms || t_att != ms {
            return None;
        }
        let f = |x: f32| x as f64;
        let pos = Vector3::new(f(l[0]), f(l[1]), f(l[2]));
        let vel = Vector3::new(f(l[3]), f(l[4]), f(l[5]));
        let q_nb =
            UnitQuaternion::from_quaternion(Quaternion::new(f(a[0]), f(a[1]), f(a[2]), f(a[3])));
        let omega = Vector3::new(f(a[4]), f(a[5]), f(a[6]));
        let accel = match p.imu {
            Some((t, v)) if t == h.time_usec => Vector3::new(f(v[0]), f(v[1]), f(v[2])),
            // HIL_STATE_QUATERNION's mG as the fallback.
            _ => {
                Vector3::new(h.xacc as f64, h.yacc as f64, h.zacc as f64)
                    * (ndsc_geo::G0_MPS2 / 1000.0)
            }
        };
        let wind = match p.wind {
            Some((t, v)) if t == h.time_usec => Vector3::new(f(v[0]), f(v[1]), f(v[2])),
            _ => Vector3::zeros(),
        };
        let vel_body = q_nb.inverse() * vel;
        let air_body = q_nb.inverse() * (vel - wind);
        let airspeed = air_body.norm();
        let (alpha, beta) = if airspeed > 1e-3 {
            (
                air_body.z.atan2(air_body.x),
                (air_body.y / airspeed).clamp(-1.0, 1.0).asin(),
            )
        } else {
            (0.0, 0.0)
        };
        let state = SimState {
            time_s: h.time_usec as f64 * 1e-6,
            body: RigidBodyState {
                pos_ned_m: pos,
                vel_body_mps: vel_body,
                q_nb,
                omega_body_radps: omega,
            },
            vel_ned_mps: vel,
            specific_force_body_mps2: accel,
            airspeed_mps: airspeed,
            alpha_rad: alpha,
            beta_rad: beta,
            wind_ned_mps: wind,
            air_density_kgpm3: ndsc_sim::atmosphere::density_kgpm3(-pos.z),
            surfaces: SurfaceDeflections::default(),
            throttle: 0.0,
            on_ground: false,
            crashed: self.crashed,
        };
        let finite = pos
            .iter()
            .chain(vel.iter())
            .chain(omega.iter())
            .all(|x| x.is_finite())
            && q_nb.coords.iter().all(|x| x.is_finite());
        if !finite {
            self.stats.non_finite += 1;
        }
        Some(state)
    }
}

/// The system id in a frame's header (MAVLink 2 or 1), for telling a fleet's frames apart.
pub fn frame_system_id(frame: &[u8]) -> Option<u8> {
    match frame.first()? {
        0xFD => frame.get(5).copied(),
        0xFE => frame.get(3).copied(),
        _ => None,
    }
}

/// The daemon's end of the simulator link: one vehicle, or a fleet of them over the same
/// socket (each vehicle's frames carry its system id 1..N, both ways; one datagram per period
/// each way carries every vehicle's).
pub struct SimLink {
    sock: AsyncMavSocket,
    sim_addr: SocketAddr,
    /// One per vehicle.
    assemblers: Vec<Assembler>,
    /// A fleet's: one per vehicle, system id k + 1 (empty with one vehicle: the socket's).
    encoders: Vec<Encoder>,
    capture: Option<Capture>,
    /// The frames of the last datagram (reused).
    frames: Vec<FrameAt>,
    /// A fleet's outgoing datagram (reused).
    out: Vec<u8>,
}

impl SimLink {
    /// Binds `bind` and talks to the simulator at `sim_addr`, as `system_id`/`component_id`.
    pub async fn connect(
        bind: SocketAddr,
        sim_addr: SocketAddr,
        system_id: u8,
        component_id: u8,
    ) -> io::Result<Self> {
        Ok(Self {
            sock: AsyncMavSocket::bind(bind, system_id, component_id).await?,
            sim_addr,
            assemblers: vec![Assembler::default()],
            encoders: Vec::new(),
            capture: None,
            frames: Vec::new(),
            out: Vec::new(),
        })
    }

    /// Serves a fleet of `vehicles` (1: the one vehicle, as [`SimLink::connect`] made it).
    /// Vehicle k's frames go out from system id k + 1 (component as connected) and the
    /// simulator's frames from system id k + 1 are vehicle k's.
    pub fn set_vehicles(&mut self, vehicles: usize) {
        let n = vehicles.max(1);
        self.assemblers = vec![Assembler::default(); n];
        let comp = self.sock.encoder.component_id;
        self.encoders = if n == 1 {
            Vec::new()
        } else {
            (1..=n)
                .map(|k| Encoder::new(k.min(255) as u8, comp))
                .collect()
        };
    }

    /// How many vehicles the link serves.
    pub fn vehicles(&self) -> usize {
        self.assemblers.len()
    }

    /// Keeps a copy of every frame sent and received (for `.tlog`); drain with
    /// [`SimLink::take_captured`].
    pub fn capture_frames(&mut self, on: bool) {
        self.capture = on.then(Capture::default);
    }

    /// The frames captured since the last call (their buffers are reused by the next
    /// capture).
    pub fn take_captured(&mut self) -> &[Vec<u8>] {
        self.capture.as_mut().map_or(&[], Capture::take)
    }

    /// Our address.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    /// Socket counters (malformed, bad CRC, unknown, ...).
    pub fn link_stats(&self) -> LinkStats {
        self.sock.stats()
    }

    /// Translation counters (summed over a fleet's vehicles).
    pub fn assembly_stats(&self) -> AssemblyStats {
        self.assemblers
            .iter()
            .fold(AssemblyStats::default(), |a, b| AssemblyStats {
                samples: a.samples + b.stats.samples,
                incomplete: a.incomplete + b.stats.incomplete,
                non_finite: a.non_finite + b.stats.non_finite,
            })
    }

    /// Waits for the next datagram and returns what it completed (possibly nothing).
    /// Cancel-safe. Datagrams from other addresses than the simulator are counted and ignored.
    pub async fn recv(&mut self) -> io::Result<SimEvents> {
        let r = self.sock.recv_into(&mut self.frames).await?;
        let now = Instant::now();
        let mut events = SimEvents::default();
        if r.from != self.sim_addr {
            return Ok(events);
        }
        let datagram = self.sock.datagram();
        let fleet = self.assemblers.len() > 1;
        for f in &self.frames {
            if let Some(c) = self.capture.as_mut() {
                c.push(datagram.get(f.span.clone()).unwrap_or_default());
            }
            // One vehicle: every frame is its, whatever the simulator's system id.
            let k = if fleet {
                (f.header.system_id as usize).wrapping_sub(1)
            } else {
                0
            };
            let Some(a) = self.assemblers.get_mut(k) else {
                continue;
            };
            if let Some(e) = a.handle(&f.msg, now) {
                events.push((k, e));
            }
        }
        Ok(events)
    }

    /// Sends a fleet's actuator commands, vehicle k's `cmds[k]` for its state stamped as given,
    /// in one datagram (one vehicle: as [`SimLink::send_actuators`]).
    pub async fn send_fleet_actuators(
        &mut self,
        cmds: &[(ActuatorCommand, u64)],
        lockstep: bool,
    ) -> io::Result<()> {
        if self.encoders.is_empty() {
            return match cmds.first() {
                Some((c, t)) => self.send_actuators(c, *t, lockstep).await,
                None => Ok(()),
            };
        }
        self.out.clear();
        for ((c, t), enc) in cmds.iter().zip(self.encoders.iter_mut()) {
            let before = self.out.len();
            enc.encode(&actuator_message(c, *t, lockstep), &mut self.out);
            if let (Some(cap), Some(f)) = (self.capture.as_mut(), self.out.get(before..)) {
                cap.push(f);
            }
        }
        let sim = self.sim_addr;
        self.sock.try_send_encoded(&self.out, cmds.len(), sim)
    }

    /// Sends the actuator command for the state stamped `time_us`, lockstep flag as given.
    pub async fn send_actuators(
        &mut self,
        cmd: &ActuatorCommand,
        time_us: u64,
        lockstep: bool,
    ) -> io::Result<()> {
        let msg = actuator_message(cmd, time_us, lockstep);
        self.send(&[msg]).await
    }

    /// Sends our heartbeat (registers us with the simulator as a peer).
    pub async fn send_heartbeat(&mut self) -> io::Result<()> {
        let msg = MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: mav::MavType::MAV_TYPE_FIXED_WING,
            autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: mav::MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
            system_status: mav::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        self.send(&[msg]).await
    }

    async fn send(&mut self, msgs: &[MavMessage]) -> io::Result<()> {
        let sim = self.sim_addr;
        let bytes = self.sock.send_to(msgs, sim).await?;
        if let Some(c) = self.capture.as_mut() {
            split_frames(bytes).for_each(|f| c.push(f));
        }
        Ok(())
    }
}

/// HIL_ACTUATOR_CONTROLS for `cmd` at `time_us`, lockstep flag as given (PX4's channels:
/// roll, pitch, yaw, throttle, then the wheel brake).
fn actuator_message(cmd: &ActuatorCommand, time_us: u64, lockstep: bool) -> MavMessage {
    let mut controls = [0f32; 16];
    controls[0] = cmd.roll as f32;
    controls[1] = cmd.pitch as f32;
    controls[2] = cmd.yaw as f32;
    controls[3] = cmd.throttle as f32;
    controls[4] = cmd.brake as f32;
    MavMessage::HIL_ACTUATOR_CONTROLS(mav::HIL_ACTUATOR_CONTROLS_DATA {
        time_usec: time_us,
        controls,
        mode: mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            | mav::MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED,
        flags: mav::HilActuatorControlsFlags::from_bits_truncate(lockstep as u64),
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
    use ndsc_sim::shell::telemetry::{state_messages, Home, Measured};

    fn measured(t_us: u64) -> Measured {
        Measured {
            time_us: t_us,
            pos_ned_m: Vector3::new(940.0, -20.0, -75.0),
            vel_ned_mps: Vector3::new(0.5, 50.0, -0.2),
            q_nb: UnitQuaternion::from_euler_angles(0.1, 0.05, 1.5),
            omega_body_radps: Vector3::new(0.01, -0.02, 0.03),
            specific_force_body_mps2: Vector3::new(0.1, 0.2, -9.7),
            airspeed_mps: 0.0,
            wind_ned_mps: Vector3::new(3.0, -2.0, 0.0),
            air_density_kgpm3: 1.2,
        }
    }

    #[test]
    fn assembles_the_simulators_sample_within_float32() {
        let m = measured(12_000);
        let mut a = Assembler::default();
        let now = Instant::now();
        let mut out = None;
        for msg in state_messages(&m, &Home::default()) {
            if let Some(e) = a.handle(&msg, now) {
                out = Some(e);
            }
        }
        let Some(SimEvent::State(s)) = out else {
            panic!("no state")
        };
        assert_eq!(s.time_us, 12_000);
        let st = s.state;
        assert_eq!(st.time_s, 0.012);
        assert!((st.body.pos_ned_m - m.pos_ned_m).norm() < 1e-4);
        assert!((st.vel_ned_mps - m.vel_ned_mps).norm() < 1e-5);
        assert!(st.body.q_nb.angle_to(&m.q_nb) < 1e-6);
        assert!((st.wind_ned_mps - m.wind_ned_mps).norm() < 1e-6);
        // Air-relative speed from velocity minus wind.
        let v_air = (m.vel_ned_mps - m.wind_ned_mps).norm();
        assert!((st.airspeed_mps - v_air).abs() < 1e-5);
        // alpha, beta rebuild the air velocity (Beard & McLain eq. 2.7).
        let (sa, ca) = st.alpha_rad.sin_cos();
        let (sb, cb) = st.beta_rad.sin_cos();
        let rebuilt = st.body.q_nb * (v_air * Vector3::new(ca * cb, sb, sa * cb));
        assert!((rebuilt - (m.vel_ned_mps - m.wind_ned_mps)).norm() < 1e-4);
        assert_eq!(a.stats.samples, 1);
    }

    #[test]
    fn events_come_out_in_order_first_one_inline() {
        let mut ev = SimEvents::default();
        assert!(ev.is_empty());
        assert_eq!(ev.clone().into_iter().count(), 0);
        for k in 0..3u8 {
            ev.push((usize::from(k), SimEvent::Text(k, format!("t{k}"))));
        }
        assert_eq!(ev.len(), 3);
        assert!(!ev.is_empty());
        let got: Vec<_> = ev.into_iter().collect();
        let want: Vec<_> = (0..3u8)
            .map(|k| (usize::from(k), SimEvent::Text(k, format!("t{k}"))))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn capture_hands_out_each_periods_frames_once_in_reused_buffers() {
        let mut c = Capture::default();
        assert!(c.take().is_empty());
        c.push(&[1, 2, 3]);
        c.push(&[4]);
        assert_eq!(c.take(), &[vec![1, 2, 3], vec![4]]);
        assert!(c.take().is_empty()); // taken
        let buf0 = c.frames[0].as_ptr();
        c.push(&[5, 6]);
        assert_eq!(c.take(), &[vec![5, 6]]);
        assert_eq!(c.frames[0].as_ptr(), buf0); // the same buffer, refilled
        for k in 0..5u8 {
            c.push(&[k]);
        }
        assert_eq!(c.take().len(), 5);
    }

    #[test]
    fn mixed_times_are_dropped_not_merged() {
        let mut a = Assembler::default();
        let now = Instant::now();
        let old = state_messages(&measured(4000), &Home::default());
        let new = state_messages(&measured(8000), &Home::default());
        // Position from the old sample, the rest from the new one.
        a.handle(&old[1], now);
        for (i, msg) in new.iter().enumerate() {
            if i != 1 {
                assert!(!matches!(a.handle(msg, now), Some(SimEvent::State(_))));
            }
        }
        assert_eq!(a.stats.incomplete, 1);
    }

    #[test]
    fn crash_text_marks_the_state() {
        let mut a = Assembler::default();
        let now = Instant::now();
        let t = ndsc_sim::shell::telemetry::statustext(
            mav::MavSeverity::MAV_SEVERITY_CRITICAL,
            "ndsc-sim: CRASHED t=3.00s",
        );
        assert!(matches!(a.handle(&t, now), Some(SimEvent::Text(2, _))));
        let mut last = None;
        for msg in state_messages(&measured(0), &Home::default()) {
            last = a.handle(&msg, now).or(last);
        }
        let Some(SimEvent::State(s)) = last else {
            panic!()
        };
        assert!(s.state.crashed);
    }
}
