//! What the cascade hands to the aircraft: the surface deflections the allocation solved for and
//! the normalised actuator setpoint they become. The flight code's own types; the adapters to a
//! particular plant or link (the simulator's command, a MAVLink message) live outside the pure
//! layers.

/// Control-surface deflections in the aerodynamic model's own sign convention [rad] (Beard &
/// McLain: positive elevator is trailing edge down, nose down; for the bundled airframes positive
/// aileron rolls right wing down and positive rudder yaws nose left). The model's
/// [`command_from_surfaces`](super::AircraftModel::command_from_surfaces) maps them to the
/// normalised [`ActuatorSetpoint`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceDeflections {
    /// Aileron [rad].
    pub aileron_rad: f64,
    /// Elevator [rad].
    pub elevator_rad: f64,
    /// Rudder [rad].
    pub rudder_rad: f64,
}

/// The normalised actuator setpoint one control step produces, in PX4's sign convention (the
/// order and meaning of HIL_ACTUATOR_CONTROLS' controls[0..3] and of PX4's actuator_controls:
/// roll, pitch, yaw, throttle; controls[4] carries the wheel brake).
///
/// Every channel is a named field whose neutral value is 0, so [`Default`] is "surfaces neutral,
/// engine idle, brake released". A further channel is one more field with its range in
/// [`sanitized`](Self::sanitized) and [`in_range`](Self::in_range) and its mapping in the
/// plant's adapter; a plant without it ignores it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorSetpoint {
    /// Roll [-1, 1]; positive rolls right wing down.
    pub roll: f64,
    /// Pitch [-1, 1]; positive pitches nose up.
    pub pitch: f64,
    /// Yaw [-1, 1]; positive yaws nose right (rudder and, on the ground, nose-wheel steering).
    pub yaw: f64,
    /// Throttle [0, 1].
    pub throttle: f64,
    /// Wheel brake [0, 1]; 0 = released.
    pub brake: f64,
}

impl ActuatorSetpoint {
    /// Range of the roll, pitch and yaw channels [-].
    pub const ATTITUDE_RANGE: (f64, f64) = (-1.0, 1.0);
    /// Range of the throttle channel [-].
    pub const THROTTLE_RANGE: (f64, f64) = (0.0, 1.0);
    /// Range of the brake channel [-].
    pub const BRAKE_RANGE: (f64, f64) = (0.0, 1.0);

    /// The setpoint with every channel clamped to its range; a non-finite channel becomes
    /// neutral (0).
    pub fn sanitized(&self) -> Self {
        let c = |x: f64, (lo, hi): (f64, f64)| if x.is_finite() { x.clamp(lo, hi) } else { 0.0 };
        Self {
            roll: c(self.roll, Self::ATTITUDE_RANGE),
            pitch: c(self.pitch, Self::ATTITUDE_RANGE),
            yaw: c(self.yaw, Self::ATTITUDE_RANGE),
            throttle: c(self.throttle, Self::THROTTLE_RANGE),
            brake: c(self.brake, Self::BRAKE_RANGE),
        }
    }

    /// True when every channel is finite and inside its range.
    pub fn in_range(&self) -> bool {
        let ok = |x: f64, (lo, hi): (f64, f64)| x.is_finite() && x >= lo && x <= hi;
        ok(self.roll, Self::ATTITUDE_RANGE)
            && ok(self.pitch, Self::ATTITUDE_RANGE)
            && ok(self.yaw, Self::ATTITUDE_RANGE)
            && ok(self.throttle, Self::THROTTLE_RANGE)
            && ok(self.brake, Self::BRAKE_RANGE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitized_clamps_and_neutralises() {
        let s = ActuatorSetpoint {
            roll: 2.0,
            pitch: f64::NAN,
            yaw: -3.0,
            throttle: 1.5,
            brake: f64::INFINITY,
        };
        assert!(!s.in_range());
        let c = s.sanitized();
        assert_eq!(
            c,
            ActuatorSetpoint {
                roll: 1.0,
                pitch: 0.0,
                yaw: -1.0,
                throttle: 1.0,
                brake: 0.0,
            }
        );
        assert!(c.in_range());
        assert!(ActuatorSetpoint::default().in_range());
        let idle_below = ActuatorSetpoint {
            throttle: -0.1,
            ..ActuatorSetpoint::default()
        };
        assert_eq!(idle_below.sanitized().throttle, 0.0);
        let over_brake = ActuatorSetpoint {
            brake: 1.5,
            ..ActuatorSetpoint::default()
        };
        assert!(!over_brake.in_range());
        assert_eq!(over_brake.sanitized().brake, 1.0);
    }
}
