//! The runway as the vehicle knows it (pure): where it starts (the landing threshold), its true
//! course, length and width, in the local NED frame; along-track and cross-track helpers; the
//! centre line as a path. Filled from the scenario's `[runway]` table by `ndscd up` and
//! `ndscd batch` and held by the autopilot.
//!
//! Also the representation of an "on the runway" phase ([`GroundRoll`]): what the navigator
//! emits instead of a position reference while the aircraft rolls on its wheels (the takeoff's
//! ground roll, the landing's roll-out). The ground-roll controller (`flight::ground_roll`)
//! flies it; the cascade flies every airborne phase.

use std::f64::consts::PI;

use nalgebra::Vector2;

use super::path::PathTarget;

/// Why a runway was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RunwayError {
    /// A field is not finite or out of its range.
    #[error("runway: {0}")]
    Invalid(&'static str),
}

/// A runway in the local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Runway {
    /// The threshold (start of the runway, on the centre line), north and east [m].
    threshold_ne_m: Vector2<f64>,
    /// Down of the runway surface [m] (NED; 0 = the frame's origin altitude).
    surface_down_m: f64,
    /// True course along the runway from the threshold [rad], from north towards east.
    course_rad: f64,
    /// Length [m].
    length_m: f64,
    /// Width [m].
    width_m: f64,
}

impl Runway {
    /// A runway from its threshold (north, east, down [m]), true course [deg], length and width
    /// [m]. Refused (with the reason) when a field is not finite or a size is not positive.
    pub fn new(
        threshold_ned_m: [f64; 3],
        heading_deg: f64,
        length_m: f64,
        width_m: f64,
    ) -> Result<Self, RunwayError> {
        if !threshold_ned_m.iter().all(|x| x.is_finite()) {
            return Err(RunwayError::Invalid("threshold not finite"));
        }
        if !heading_deg.is_finite() {
            return Err(RunwayError::Invalid("heading not finite"));
        }
        if !(length_m.is_finite() && length_m > 0.0) {
            return Err(RunwayError::Invalid("length must be > 0"));
        }
        if !(width_m.is_finite() && width_m > 0.0) {
            return Err(RunwayError::Invalid("width must be > 0"));
        }
        let [n, e, d] = threshold_ned_m;
        Ok(Self {
            threshold_ne_m: Vector2::new(n, e),
            surface_down_m: d,
            course_rad: wrap_pi(heading_deg.to_radians()),
            length_m,
            width_m,
        })
    }

    /// The threshold, north and east [m].
    pub fn threshold_ne_m(&self) -> Vector2<f64> {
        self.threshold_ne_m
    }

    /// Down of the runway surface [m].
    pub fn surface_down_m(&self) -> f64 {
        self.surface_down_m
    }

    /// True course along the runway [rad] in (-pi, pi].
    pub fn course_rad(&self) -> f64 {
        self.course_rad
    }

    /// Length [m].
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// Width [m].
    pub fn width_m(&self) -> f64 {
        self.width_m
    }

    /// Unit vector along the runway (north, east).
    pub fn along(&self) -> Vector2<f64> {
        Vector2::new(self.course_rad.cos(), self.course_rad.sin())
    }

    /// Distance past the threshold along the centre line of the point `p_ne_m` [m].
    pub fn along_track_m(&self, p_ne_m: &Vector2<f64>) -> f64 {
        (p_ne_m - self.threshold_ne_m).dot(&self.along())
    }

    /// Distance of `p_ne_m` from the centre line [m], positive right of it (looking along the
    /// course), the sign convention of Beard & McLain's cross-track error (eq. 10.8).
    pub fn cross_track_m(&self, p_ne_m: &Vector2<f64>) -> f64 {
        let rel = p_ne_m - self.threshold_ne_m;
        let (s, c) = self.course_rad.sin_cos();
        -s * rel.x + c * rel.y
    }

    /// The centre-line point `along_m` past the threshold (north, east [m]).
    pub fn point_at(&self, along_m: f64) -> Vector2<f64> {
        self.threshold_ne_m + self.along() * along_m
    }

    /// Whether `p_ne_m` is on the paved surface (within the length and half the width).
    pub fn contains(&self, p_ne_m: &Vector2<f64>) -> bool {
        let a = self.along_track_m(p_ne_m);
        (0.0..=self.length_m).contains(&a) && self.cross_track_m(p_ne_m).abs() <= 0.5 * self.width_m
    }

    /// Runway left ahead of `p_ne_m` along the course [m] (negative past the end).
    pub fn remaining_m(&self, p_ne_m: &Vector2<f64>) -> f64 {
        self.length_m - self.along_track_m(p_ne_m)
    }

    /// The centre line as a path the leader can follow (from the threshold to the end,
    /// continued past it).
    pub fn centre_line(&self) -> PathTarget {
        PathTarget::Line {
            from_ne_m: self.threshold_ne_m,
            to_ne_m: self.point_at(self.length_m),
        }
    }

    /// The ground roll along this runway's centre line with `throttle`, `brake` and the pitch
    /// setpoint `pitch_rad`.
    pub fn ground_roll(&self, throttle: GroundThrottle, brake: f64, pitch_rad: f64) -> GroundRoll {
        GroundRoll {
            from_ne_m: self.threshold_ne_m,
            course_rad: self.course_rad,
            throttle,
            brake,
            pitch_rad,
            heading_rate_max_radps: None,
        }
    }
}

/// How the ground roll sets the engine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GroundThrottle {
    /// This throttle [0, 1] (the takeoff's ramp and full power).
    Fixed(f64),
    /// Hold this ground speed [m/s] (taxi; 0 with the brake: stop, the landing's roll-out).
    Speed(f64),
}

/// An "on the runway" phase, as the navigator emits it: track the line through `from_ne_m` on
/// `course_rad` on the wheels, with this throttle, brake and pitch attitude. The landing's
/// roll-out emits the same with `GroundThrottle::Speed(0.0)` and the brake on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundRoll {
    /// A point of the line to track, north and east [m].
    pub from_ne_m: Vector2<f64>,
    /// True course of the line [rad].
    pub course_rad: f64,
    /// Throttle or target speed.
    pub throttle: GroundThrottle,
    /// Wheel brake [0, 1] (0 = released).
    pub brake: f64,
    /// Pitch attitude setpoint [rad] (RWTO_PSP on the takeoff roll; raised at rotation).
    pub pitch_rad: f64,
    /// The heading held turns at most this fast [rad/s] from the heading the ground roll
    /// started with (`None`: no limit, the takeoff's). The landing's roll-out limits it: an
    /// aircraft that touches down crabbed into a crosswind is turned onto the line gently
    /// instead of by the whole crab angle at once.
    pub heading_rate_max_radps: Option<f64>,
}

impl GroundRoll {
    /// Cross-track error of `p_ne_m` from the line [m], positive right of it.
    pub fn cross_track_m(&self, p_ne_m: &Vector2<f64>) -> f64 {
        let rel = p_ne_m - self.from_ne_m;
        let (s, c) = self.course_rad.sin_cos();
        -s * rel.x + c * rel.y
    }
}

/// `a` wrapped into (-pi, pi] [rad].
pub fn wrap_pi(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn east() -> Runway {
        Runway::new([100.0, -50.0, 0.0], 90.0, 1200.0, 30.0).unwrap()
    }

    #[test]
    fn along_and_cross_track_of_an_east_runway() {
        let r = east();
        // 300 m east of the threshold, 10 m south of it: right of an eastward course.
        let p = Vector2::new(90.0, 250.0);
        assert!((r.along_track_m(&p) - 300.0).abs() < 1e-9);
        assert!((r.cross_track_m(&p) - 10.0).abs() < 1e-9);
        assert!(r.contains(&p));
        assert!(
            !r.contains(&Vector2::new(80.0, 250.0)),
            "20 m off a 30 m runway"
        );
        assert!(
            !r.contains(&Vector2::new(100.0, -60.0)),
            "before the threshold"
        );
        assert!((r.remaining_m(&p) - 900.0).abs() < 1e-9);
        assert!((r.point_at(1200.0) - Vector2::new(100.0, 1150.0)).norm() < 1e-9);
        let PathTarget::Line { from_ne_m, to_ne_m } = r.centre_line() else {
            panic!("a line")
        };
        assert_eq!(from_ne_m, r.threshold_ne_m());
        assert!((to_ne_m - r.point_at(1200.0)).norm() < 1e-9);
    }

    #[test]
    fn a_north_runway_has_east_on_its_right_and_the_ground_roll_agrees() {
        let r = Runway::new([0.0; 3], 360.0, 800.0, 20.0).unwrap();
        assert!(r.course_rad().abs() < 1e-12);
        let p = Vector2::new(50.0, 3.0);
        assert!((r.cross_track_m(&p) - 3.0).abs() < 1e-12);
        let g = r.ground_roll(GroundThrottle::Fixed(1.0), 0.0, 0.0);
        assert!((g.cross_track_m(&p) - r.cross_track_m(&p)).abs() < 1e-12);
    }

    #[test]
    fn bad_fields_are_refused() {
        assert!(Runway::new([f64::NAN, 0.0, 0.0], 90.0, 1000.0, 30.0).is_err());
        assert!(Runway::new([0.0; 3], f64::INFINITY, 1000.0, 30.0).is_err());
        assert!(Runway::new([0.0; 3], 90.0, 0.0, 30.0).is_err());
        assert!(Runway::new([0.0; 3], 90.0, 1000.0, -1.0).is_err());
    }

    #[test]
    fn wrap_pi_maps_into_the_half_open_interval() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_pi(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }
}
