//! The geofence and the rally points (pure): their stores, the validation of an upload, and
//! the breach check.
//!
//! Fence items (MAV_MISSION_TYPE_FENCE), MAVLink's numbers:
//! - MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION 5001 / _EXCLUSION 5002: one vertex
//!   (x, y = latitude, longitude) of a polygon; param1 = the polygon's vertex count, the same on
//!   each of its consecutive vertices, at least 3;
//! - MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION 5003 / _EXCLUSION 5004: centre x, y, param1 = radius [m]
//!   (> 0);
//! - MAV_CMD_NAV_FENCE_RETURN_POINT 5000: stored and served back (this vehicle's breach actions
//!   do not fly to it).
//!
//! Rally items (MAV_MISSION_TYPE_RALLY): MAV_CMD_NAV_RALLY_POINT 5100 (x, y, z = latitude,
//! longitude, altitude in the item's frame).
//!
//! Every item needs a global frame (MAV_FRAME_GLOBAL, _RELATIVE_ALT and their _INT aliases) and
//! finite coordinates in range. A fence whose zones exclude home (home outside every inclusion
//! zone, or inside an exclusion zone) is refused too: armed at home, the vehicle would be in
//! breach at once. Any refusal keeps the old store; a store is replaced whole.
//!
//! The breach rule is PX4's (`Geofence::isInsidePolygonOrCircle`): a position is inside the
//! fence when it is inside at least one inclusion zone (or there is none) and inside no
//! exclusion zone. Zones are vertical prisms (no altitude limits of their own; GF_MAX_VER_DIST
//! bounds the altitude above home). The zones are converted to the local NED frame once, when
//! the fence is stored (the frame's origin never moves), so the per-tick check is plain plane
//! geometry: the even-odd ray-crossing test for polygons, a distance for circles.
// Untrusted numbers (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use nalgebra::{Vector2, Vector3};
use ndsc_link::mav;
use thiserror::Error;

use crate::vehicle::frame::Frame;
use crate::vehicle::mission::item::{
    FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT,
};
use crate::vehicle::mission::{AltRef, GlobalPoint, ItemError, ItemFields, MissionStore};

/// MAV_CMD_NAV_FENCE_RETURN_POINT.
pub const CMD_FENCE_RETURN_POINT: u16 = mav::MavCmd::MAV_CMD_NAV_FENCE_RETURN_POINT as u16;
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION.
pub const CMD_FENCE_POLYGON_INCLUSION: u16 =
    mav::MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION as u16;
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION.
pub const CMD_FENCE_POLYGON_EXCLUSION: u16 =
    mav::MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION as u16;
/// MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION.
pub const CMD_FENCE_CIRCLE_INCLUSION: u16 = mav::MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION as u16;
/// MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION.
pub const CMD_FENCE_CIRCLE_EXCLUSION: u16 = mav::MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION as u16;
/// MAV_CMD_NAV_RALLY_POINT.
pub const CMD_RALLY_POINT: u16 = mav::MavCmd::MAV_CMD_NAV_RALLY_POINT as u16;

/// Most fence items or rally points stored (each; PX4's dataman holds 64 of each by default:
/// `DM_KEY_FENCE_POINTS_MAX`, `DM_KEY_SAFE_POINTS_MAX`).
pub const MAX_FENCE_ITEMS: usize = 64;

/// Why a fence or a set of rally points is refused. The protocol maps each to its
/// MAV_MISSION_RESULT.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Error)]
pub enum FenceError {
    /// One item is bad (command, frame, a parameter or a coordinate).
    #[error(transparent)]
    Item(#[from] ItemError),
    /// A polygon's vertices are inconsistent (MAV_MISSION_INVALID_PARAM1: param1 is the count).
    #[error("item {seq}: {why}")]
    Polygon { seq: u16, why: &'static str },
    /// Home would be in breach (MAV_MISSION_INVALID).
    #[error("home is {0}")]
    ExcludesHome(&'static str),
}

fn invalid(command: u16, index: u8, why: &'static str) -> ItemError {
    ItemError::InvalidParam {
        command,
        index,
        why,
    }
}

fn is_global(frame: u8) -> bool {
    matches!(
        frame,
        FRAME_GLOBAL | FRAME_GLOBAL_RELATIVE_ALT | FRAME_GLOBAL_INT | FRAME_GLOBAL_RELATIVE_ALT_INT
    )
}

/// Latitude and longitude [deg * 1e7] of an item, checked in range.
fn lat_lon(f: &ItemFields) -> Result<(i32, i32), ItemError> {
    if !(-900_000_000..=900_000_000).contains(&f.x) {
        return Err(invalid(f.command, 5, "latitude outside [-90, 90] deg"));
    }
    if !(-1_800_000_000..=1_800_000_000).contains(&f.y) {
        return Err(invalid(f.command, 6, "longitude outside [-180, 180] deg"));
    }
    Ok((f.x, f.y))
}

fn global_point(f: &ItemFields) -> Result<GlobalPoint, ItemError> {
    let (lat_e7, lon_e7) = lat_lon(f)?;
    if !f.z.is_finite() {
        return Err(invalid(f.command, 7, "altitude is not finite"));
    }
    Ok(GlobalPoint {
        lat_e7,
        lon_e7,
        alt_m: f.z,
        alt_ref: if matches!(f.frame, FRAME_GLOBAL | FRAME_GLOBAL_INT) {
            AltRef::Msl
        } else {
            AltRef::Home
        },
    })
}

/// One decoded fence item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FenceItem {
    /// A polygon vertex; `count` = the polygon's vertex count (param1).
    Vertex {
        inclusion: bool,
        count: u16,
        lat_e7: i32,
        lon_e7: i32,
    },
    /// A circle: centre and radius [m].
    Circle {
        inclusion: bool,
        radius_m: f32,
        lat_e7: i32,
        lon_e7: i32,
    },
    /// The fence's return point.
    ReturnPoint(GlobalPoint),
}

impl FenceItem {
    /// Decodes and checks one fence item (the polygon-level checks are in [`Fence::build`]).
    pub fn decode(f: &ItemFields) -> Result<Self, ItemError> {
        let c = f.command;
        let known = matches!(
            c,
            CMD_FENCE_RETURN_POINT
                | CMD_FENCE_POLYGON_INCLUSION
                | CMD_FENCE_POLYGON_EXCLUSION
                | CMD_FENCE_CIRCLE_INCLUSION
                | CMD_FENCE_CIRCLE_EXCLUSION
        );
        if !known {
            return Err(ItemError::UnsupportedCommand(c));
        }
        if !is_global(f.frame) {
            return Err(ItemError::UnsupportedFrame {
                command: c,
                frame: f.frame,
            });
        }
        let p1 = f.params[0];
        Ok(match c {
            CMD_FENCE_POLYGON_INCLUSION | CMD_FENCE_POLYGON_EXCLUSION => {
                if !(p1.is_finite()
                    && p1.fract() == 0.0
                    && (3.0..=MAX_FENCE_ITEMS as f32).contains(&p1))
                {
                    return Err(invalid(c, 1, "vertex count must be a whole number >= 3"));
                }
                let (lat_e7, lon_e7) = lat_lon(f)?;
                FenceItem::Vertex {
                    inclusion: c == CMD_FENCE_POLYGON_INCLUSION,
                    count: p1 as u16,
                    lat_e7,
                    lon_e7,
                }
            }
            CMD_FENCE_CIRCLE_INCLUSION | CMD_FENCE_CIRCLE_EXCLUSION => {
                if !(p1.is_finite() && p1 > 0.0) {
                    return Err(invalid(c, 1, "radius must be > 0 m"));
                }
                let (lat_e7, lon_e7) = lat_lon(f)?;
                FenceItem::Circle {
                    inclusion: c == CMD_FENCE_CIRCLE_INCLUSION,
                    radius_m: p1,
                    lat_e7,
                    lon_e7,
                }
            }
            _ => FenceItem::ReturnPoint(global_point(f)?),
        })
    }
}

/// A polygon zone in the local frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    /// Inclusion (true) or exclusion zone.
    pub inclusion: bool,
    /// Vertices north, east [m], in upload order (either winding).
    pub vertices_ne_m: Vec<Vector2<f64>>,
}

/// A circular zone in the local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Inclusion (true) or exclusion zone.
    pub inclusion: bool,
    /// Centre north, east [m].
    pub center_ne_m: Vector2<f64>,
    /// Radius [m].
    pub radius_m: f64,
}

/// The fence's zones in the local frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fence {
    pub polygons: Vec<Polygon>,
    pub circles: Vec<Circle>,
    /// MAV_CMD_NAV_FENCE_RETURN_POINT, if uploaded (stored, not flown).
    pub return_point: Option<GlobalPoint>,
}

/// Whether `p` is inside the polygon `v` (even-odd rule, W. R. Franklin's PNPOLY crossing test:
/// a ray from `p` towards +east crosses the boundary an odd number of times). Points exactly on
/// an edge may fall either way.
pub fn in_polygon(p: Vector2<f64>, v: &[Vector2<f64>]) -> bool {
    let mut inside = false;
    let n = v.len();
    for i in 0..n {
        let (Some(a), Some(b)) = (v.get(i), v.get((i + n - 1) % n)) else {
            continue;
        };
        // Edge a-b straddles the line north = p.x, and the crossing is east of p.
        if (a.x > p.x) != (b.x > p.x) {
            let y_cross = a.y + (p.x - a.x) * (b.y - a.y) / (b.x - a.x);
            if p.y < y_cross {
                inside = !inside;
            }
        }
    }
    inside
}

impl Circle {
    /// Whether `p` [m, north-east] is inside (or on) the circle.
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        (p - self.center_ne_m).norm() <= self.radius_m
    }
}

impl Fence {
    /// Whether there are no zones.
    pub fn is_empty(&self) -> bool {
        self.polygons.is_empty() && self.circles.is_empty()
    }

    /// Whether `p` [m, north-east] is inside the fence: inside an inclusion zone (or there is
    /// none) and inside no exclusion zone (PX4's rule).
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        let mut had_inclusion = false;
        let mut in_inclusion = false;
        let zones = self
            .polygons
            .iter()
            .map(|z| (z.inclusion, in_polygon(p, &z.vertices_ne_m)))
            .chain(self.circles.iter().map(|c| (c.inclusion, c.contains(p))));
        for (inclusion, inside) in zones {
            if inclusion {
                had_inclusion = true;
                in_inclusion |= inside;
            } else if inside {
                return false;
            }
        }
        !had_inclusion || in_inclusion
    }

    /// Decodes and validates a whole fence (the items in upload order) into the local frame of
    /// `frame`, refused when it would exclude `frame`'s home.
    pub fn build(items: &[ItemFields], frame: &Frame) -> Result<Self, FenceError> {
        if items.len() > MAX_FENCE_ITEMS {
            return Err(ItemError::TooMany(items.len()).into());
        }
        let ne = |lat_e7: i32, lon_e7: i32| {
            let n = frame.ned_of_e7(lat_e7, lon_e7, frame.origin.alt_m);
            Vector2::new(n.x, n.y)
        };
        let mut fence = Fence::default();
        // The polygon being read: its kind, count, and the vertices so far.
        let mut open: Option<(bool, u16, Vec<Vector2<f64>>)> = None;
        for (seq, f) in items.iter().enumerate() {
            let seq = seq as u16;
            let item = FenceItem::decode(f)?;
            if let Some((inc, count, vs)) = open.as_mut() {
                match item {
                    FenceItem::Vertex {
                        inclusion,
                        count: c,
                        lat_e7,
                        lon_e7,
                    } if inclusion == *inc && c == *count => vs.push(ne(lat_e7, lon_e7)),
                    _ => {
                        return Err(FenceError::Polygon {
                            seq,
                            why: "polygon ends before its vertex count",
                        })
                    }
                }
                if vs.len() == *count as usize {
                    if let Some((inclusion, _, vertices_ne_m)) = open.take() {
                        fence.polygons.push(Polygon {
                            inclusion,
                            vertices_ne_m,
                        });
                    }
                }
                continue;
            }
            match item {
                FenceItem::Vertex {
                    inclusion,
                    count,
                    lat_e7,
                    lon_e7,
                } => open = Some((inclusion, count, vec![ne(lat_e7, lon_e7)])),
                FenceItem::Circle {
                    inclusion,
                    radius_m,
                    lat_e7,
                    lon_e7,
                } => fence.circles.push(Circle {
                    inclusion,
                    center_ne_m: ne(lat_e7, lon_e7),
                    radius_m: radius_m as f64,
                }),
                FenceItem::ReturnPoint(g) => fence.return_point = Some(g),
            }
        }
        if open.is_some() {
            return Err(FenceError::Polygon {
                seq: items.len().saturating_sub(1) as u16,
                why: "the last polygon has fewer vertices than its count",
            });
        }
        let home = frame.home_ned_m.xy();
        if !fence.contains(home) {
            let in_exclusion = fence
                .polygons
                .iter()
                .any(|z| !z.inclusion && in_polygon(home, &z.vertices_ne_m))
                || fence
                    .circles
                    .iter()
                    .any(|c| !c.inclusion && c.contains(home));
            return Err(FenceError::ExcludesHome(if in_exclusion {
                "inside an exclusion zone"
            } else {
                "outside every inclusion zone"
            }));
        }
        Ok(fence)
    }
}

/// The stored fence: the items as uploaded (served back verbatim) and their zones.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FenceStore {
    items: Vec<ItemFields>,
    fence: Fence,
    revision: u64,
}

impl FenceStore {
    /// The items as uploaded.
    pub fn items(&self) -> &[ItemFields] {
        &self.items
    }

    /// The zones.
    pub fn fence(&self) -> &Fence {
        &self.fence
    }

    /// Bumped on every change.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Replaces the fence after validating it whole against `frame` (its home). On error the
    /// old fence stays.
    pub fn replace(&mut self, items: Vec<ItemFields>, frame: &Frame) -> Result<(), FenceError> {
        self.fence = Fence::build(&items, frame)?;
        self.items = items;
        self.revision += 1;
        Ok(())
    }

    /// Removes every zone.
    pub fn clear(&mut self) {
        self.items.clear();
        self.fence = Fence::default();
        self.revision += 1;
    }
}

/// Decodes and checks one rally item.
pub fn decode_rally(f: &ItemFields) -> Result<GlobalPoint, ItemError> {
    if f.command != CMD_RALLY_POINT {
        return Err(ItemError::UnsupportedCommand(f.command));
    }
    if !is_global(f.frame) {
        return Err(ItemError::UnsupportedFrame {
            command: f.command,
            frame: f.frame,
        });
    }
    global_point(f)
}

/// The stored rally points: the items as uploaded and their points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RallyStore {
    items: Vec<ItemFields>,
    points: Vec<GlobalPoint>,
}

impl RallyStore {
    /// The items as uploaded.
    pub fn items(&self) -> &[ItemFields] {
        &self.items
    }

    /// The points.
    pub fn points(&self) -> &[GlobalPoint] {
        &self.points
    }

    /// Replaces the rally points after checking every one. On error the old ones stay.
    pub fn replace(&mut self, items: Vec<ItemFields>) -> Result<(), FenceError> {
        if items.len() > MAX_FENCE_ITEMS {
            return Err(ItemError::TooMany(items.len()).into());
        }
        let points = items
            .iter()
            .map(decode_rally)
            .collect::<Result<Vec<_>, _>>()?;
        self.items = items;
        self.points = points;
        Ok(())
    }

    /// Removes every point.
    pub fn clear(&mut self) {
        self.items.clear();
        self.points.clear();
    }

    /// The rally point nearest to `pos_ned_m` (horizontally) in `frame`'s local NED [m], its
    /// altitude as the point gives it.
    pub fn nearest(&self, frame: &Frame, pos_ned_m: &Vector3<f64>) -> Option<Vector3<f64>> {
        self.points
            .iter()
            .map(|g| {
                let (ne, up) = frame.point(g);
                Vector3::new(ne.x, ne.y, -up)
            })
            .min_by(|a, b| {
                let da = (a.xy() - pos_ned_m.xy()).norm();
                let db = (b.xy() - pos_ned_m.xy()).norm();
                da.total_cmp(&db)
            })
    }
}

/// The fence and rally stores, and the frame (home) a fence is judged in.
pub struct GeoStores<'a> {
    pub fence: &'a mut FenceStore,
    pub rally: &'a mut RallyStore,
    pub frame: &'a Frame,
}

/// What the machine borrows: the mission store, and the fence and rally stores when the
/// vehicle keeps them. A mission store alone answers fence and rally transfers as a vehicle
/// without them (an upload refused MAV_MISSION_UNSUPPORTED, a download of 0 items).
pub trait PlanStore {
    /// The mission.
    fn mission(&self) -> &MissionStore;
    /// The mission, to change it.
    fn mission_mut(&mut self) -> &mut MissionStore;
    /// The fence and rally stores; `None`: there are none.
    fn geo(&mut self) -> Option<GeoStores<'_>>;
}

impl PlanStore for MissionStore {
    fn mission(&self) -> &MissionStore {
        self
    }
    fn mission_mut(&mut self) -> &mut MissionStore {
        self
    }
    fn geo(&mut self) -> Option<GeoStores<'_>> {
        None
    }
}

/// The three stores of a vehicle, borrowed together (the autopilot's, in the daemon); what the mission protocol borrows.
pub struct PlanStores<'a> {
    pub mission: &'a mut MissionStore,
    pub fence: &'a mut FenceStore,
    pub rally: &'a mut RallyStore,
    pub frame: &'a Frame,
}

impl PlanStore for PlanStores<'_> {
    fn mission(&self) -> &MissionStore {
        self.mission
    }
    fn mission_mut(&mut self) -> &mut MissionStore {
        self.mission
    }
    fn geo(&mut self) -> Option<GeoStores<'_>> {
        Some(GeoStores {
            fence: self.fence,
            rally: self.rally,
            frame: self.frame,
        })
    }
}

/// Why the vehicle is outside the fence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Breach {
    /// Outside the uploaded zones.
    Zones,
    /// Farther from home than GF_MAX_HOR_DIST.
    Horizontal,
    /// Higher above home than GF_MAX_VER_DIST.
    Vertical,
}

impl std::fmt::Display for Breach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Breach::Zones => "outside the fence",
            Breach::Horizontal => "beyond GF_MAX_HOR_DIST from home",
            Breach::Vertical => "above GF_MAX_VER_DIST over home",
        })
    }
}

/// The breach check of one position (pure): the zones of `fence`, then the distance limits from
/// `home_ned_m` (0 = off, PX4's meaning of GF_MAX_HOR_DIST / GF_MAX_VER_DIST) [m].
pub fn breach(
    fence: &Fence,
    pos_ned_m: &Vector3<f64>,
    home_ned_m: &Vector3<f64>,
    max_hor_m: f64,
    max_ver_m: f64,
) -> Option<Breach> {
    if !fence.contains(pos_ned_m.xy()) {
        return Some(Breach::Zones);
    }
    if max_hor_m > 0.0 && (pos_ned_m.xy() - home_ned_m.xy()).norm() > max_hor_m {
        return Some(Breach::Horizontal);
    }
    if max_ver_m > 0.0 && home_ned_m.z - pos_ned_m.z > max_ver_m {
        return Some(Breach::Vertical);
    }
    None
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A fence item at the latitude, longitude `ll` [deg * 1e7].
    pub(crate) fn item(command: u16, p1: f32, ll: (i32, i32)) -> ItemFields {
        ItemFields {
            command,
            frame: FRAME_GLOBAL,
            autocontinue: false,
            params: [p1, 0.0, 0.0, 0.0],
            x: ll.0,
            y: ll.1,
            z: 0.0,
        }
    }

    /// Latitude, longitude [deg * 1e7] of the local north, east `ne` [m] in the default frame.
    pub(crate) fn ll(n: f64, e: f64) -> (i32, i32) {
        let (lat, lon, _) = Frame::default().geodetic(&Vector3::new(n, e, 0.0));
        ((lat * 1e7).round() as i32, (lon * 1e7).round() as i32)
    }

    /// A square inclusion polygon of half side `h` [m] around the origin, and an exclusion circle
    /// of radius 100 m at (500, 500).
    pub(crate) fn square_and_hole(h: f64) -> Vec<ItemFields> {
        let c = CMD_FENCE_POLYGON_INCLUSION;
        vec![
            item(c, 4.0, ll(-h, -h)),
            item(c, 4.0, ll(-h, h)),
            item(c, 4.0, ll(h, h)),
            item(c, 4.0, ll(h, -h)),
            item(CMD_FENCE_CIRCLE_EXCLUSION, 100.0, ll(500.0, 500.0)),
        ]
    }

    #[test]
    fn a_square_with_a_hole_contains_home_not_the_hole_nor_outside() {
        let f = Fence::build(&square_and_hole(1000.0), &Frame::default()).unwrap();
        assert_eq!((f.polygons.len(), f.circles.len()), (1, 1));
        assert!(f.contains(Vector2::new(0.0, 0.0)));
        assert!(f.contains(Vector2::new(900.0, -900.0)));
        assert!(!f.contains(Vector2::new(500.0, 450.0)), "in the hole");
        assert!(!f.contains(Vector2::new(1100.0, 0.0)));
        assert!(!f.contains(Vector2::new(0.0, -1100.0)));
    }

    #[test]
    fn bad_fences_are_refused_with_the_reason() {
        let fr = Frame::default();
        let c = CMD_FENCE_POLYGON_INCLUSION;
        // Two vertices only.
        let two = vec![item(c, 2.0, ll(0.0, 0.0)), item(c, 2.0, ll(1.0, 1.0))];
        assert!(matches!(
            Fence::build(&two, &fr),
            Err(FenceError::Item(ItemError::InvalidParam { index: 1, .. }))
        ));
        // Count says 4, three given.
        let mut short = square_and_hole(1000.0);
        short.remove(3);
        assert!(matches!(
            Fence::build(&short, &fr),
            Err(FenceError::Polygon { seq: 3, .. })
        ));
        // Counts disagree inside one polygon.
        let mut mixed = square_and_hole(1000.0);
        mixed[2].params[0] = 5.0;
        assert!(matches!(
            Fence::build(&mixed, &fr),
            Err(FenceError::Polygon { seq: 2, .. })
        ));
        // Radius 0, a local frame, a latitude out of range, an unknown command.
        let bad = [
            (item(CMD_FENCE_CIRCLE_INCLUSION, 0.0, ll(0.0, 0.0)), 1u8),
            (
                item(CMD_FENCE_CIRCLE_INCLUSION, f32::NAN, ll(0.0, 0.0)),
                1u8,
            ),
            (item(CMD_FENCE_CIRCLE_INCLUSION, 10.0, (900_000_001, 0)), 5),
        ];
        for (it, index) in bad {
            assert!(
                matches!(Fence::build(&[it], &fr), Err(FenceError::Item(ItemError::InvalidParam { index: i, .. })) if i == index),
                "{it:?}"
            );
        }
        let mut local = item(CMD_FENCE_CIRCLE_INCLUSION, 10.0, ll(0.0, 0.0));
        local.frame = 1; // MAV_FRAME_LOCAL_NED
        assert!(matches!(
            Fence::build(&[local], &fr),
            Err(FenceError::Item(ItemError::UnsupportedFrame { .. }))
        ));
        assert!(matches!(
            Fence::build(&[item(16, 0.0, ll(0.0, 0.0))], &fr),
            Err(FenceError::Item(ItemError::UnsupportedCommand(16)))
        ));
    }

    #[test]
    fn a_fence_that_excludes_home_is_refused_and_the_old_one_kept() {
        let fr = Frame::default();
        let mut s = FenceStore::default();
        s.replace(square_and_hole(1000.0), &fr).unwrap();
        let rev = s.revision();
        // Home outside the only inclusion zone.
        let away = vec![item(CMD_FENCE_CIRCLE_INCLUSION, 100.0, ll(2000.0, 0.0))];
        assert_eq!(
            s.replace(away, &fr),
            Err(FenceError::ExcludesHome("outside every inclusion zone"))
        );
        // Home inside an exclusion zone.
        let over = vec![item(CMD_FENCE_CIRCLE_EXCLUSION, 100.0, ll(10.0, 0.0))];
        assert_eq!(
            s.replace(over, &fr),
            Err(FenceError::ExcludesHome("inside an exclusion zone"))
        );
        assert_eq!(s.items(), &square_and_hole(1000.0)[..]);
        assert_eq!(s.revision(), rev);
        // Home moved out of a region is judged at the new home.
        let moved = Frame {
            home_ned_m: Vector3::new(2000.0, 0.0, 0.0),
            ..fr
        };
        assert!(s.replace(square_and_hole(1000.0), &moved).is_err());
        s.clear();
        assert!(s.fence().is_empty());
    }

    #[test]
    fn breach_checks_the_zones_then_the_distances() {
        let f = Fence::build(&square_and_hole(1000.0), &Frame::default()).unwrap();
        let home = Vector3::zeros();
        let at = |n: f64, e: f64, up: f64| Vector3::new(n, e, -up);
        assert_eq!(breach(&f, &at(0.0, 0.0, 100.0), &home, 0.0, 0.0), None);
        assert_eq!(
            breach(&f, &at(0.0, 1200.0, 100.0), &home, 0.0, 0.0),
            Some(Breach::Zones)
        );
        assert_eq!(
            breach(&f, &at(600.0, 0.0, 100.0), &home, 500.0, 0.0),
            Some(Breach::Horizontal)
        );
        assert_eq!(
            breach(&f, &at(0.0, 0.0, 130.0), &home, 0.0, 120.0),
            Some(Breach::Vertical)
        );
        assert_eq!(
            breach(&Fence::default(), &at(5000.0, 0.0, 1000.0), &home, 0.0, 0.0),
            None
        );
    }

    #[test]
    fn rally_points_are_checked_and_the_nearest_is_chosen() {
        let fr = Frame::default();
        let mut r = RallyStore::default();
        let p = |n: f64, e: f64| ItemFields {
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            z: 80.0,
            ..item(CMD_RALLY_POINT, 0.0, ll(n, e))
        };
        r.replace(vec![p(1000.0, 0.0), p(-1000.0, 0.0)]).unwrap();
        let near = r.nearest(&fr, &Vector3::new(-600.0, 0.0, -100.0)).unwrap();
        assert!(
            (near - Vector3::new(-1000.0, 0.0, -80.0)).norm() < 0.1,
            "{near}"
        );
        let mut bad = p(0.0, 0.0);
        bad.z = f32::INFINITY;
        assert!(r.replace(vec![p(0.0, 0.0), bad]).is_err());
        assert_eq!(r.points().len(), 2);
        assert!(matches!(
            r.replace(vec![item(CMD_FENCE_RETURN_POINT, 0.0, ll(0.0, 0.0))]),
            Err(FenceError::Item(ItemError::UnsupportedCommand(_)))
        ));
    }

    proptest! {
        /// A convex polygon (a regular n-gon) contains exactly the points within its inscribed
        /// circle and none beyond its circumscribed one, whatever the winding.
        #[test]
        fn regular_polygons_agree_with_their_circles(
            n in 3usize..12, r in 10.0f64..5000.0, rot in 0.0f64..6.3,
            cx in -1e4f64..1e4, cy in -1e4f64..1e4,
            ang in 0.0f64..6.3, frac in 0.0f64..2.0, ccw in any::<bool>(),
        ) {
            let c = Vector2::new(cx, cy);
            let mut v: Vec<_> = (0..n)
                .map(|k| {
                    let a = rot + k as f64 * std::f64::consts::TAU / n as f64;
                    c + Vector2::new(a.cos(), a.sin()) * r
                })
                .collect();
            if ccw { v.reverse(); }
            let inscribed = r * (std::f64::consts::PI / n as f64).cos();
            let d = frac * r;
            let p = c + Vector2::new(ang.cos(), ang.sin()) * d;
            if d < inscribed * 0.999 {
                prop_assert!(in_polygon(p, &v));
            }
            if d > r * 1.001 {
                prop_assert!(!in_polygon(p, &v));
            }
        }

        /// An exclusion zone wins over an inclusion zone; with only exclusions, everything
        /// outside them is inside the fence.
        #[test]
        fn exclusion_wins(px in -3000.0f64..3000.0, py in -3000.0f64..3000.0,
                          ri in 100.0f64..2000.0, re in 10.0f64..1000.0) {
            let p = Vector2::new(px, py);
            let inc = Circle { inclusion: true, center_ne_m: Vector2::zeros(), radius_m: ri };
            let exc = Circle { inclusion: false, center_ne_m: Vector2::new(50.0, 0.0), radius_m: re };
            let both = Fence { circles: vec![inc, exc], ..Fence::default() };
            prop_assert_eq!(both.contains(p), inc.contains(p) && !exc.contains(p));
            let only_exc = Fence { circles: vec![exc], ..Fence::default() };
            prop_assert_eq!(only_exc.contains(p), !exc.contains(p));
        }
    }
}
