//! The geofence and rally points of a QGroundControl `.plan` (pure; `up` reads the file once
//! for both, through [`super::plan_file::load_with`]): its `geoFence` and `rallyPoints` sections as the fence and rally items QGC
//! uploads for them (MAV_MISSION_TYPE_FENCE / _RALLY), which the vehicle then validates as an
//! upload (`crate::vehicle::geofence`). The mission itself is [`super::plan_file`]'s.
//!
//! `geoFence` (`version` 2): `polygons[i]` = `{ "inclusion": bool, "polygon": [[lat, lon], ...] }`
//! become one MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION item per vertex, param1
//! the vertex count; `circles[i]` = `{ "inclusion": bool, "circle": { "center": [lat, lon],
//! "radius": m } }` become MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION, param1 the radius.
//! Polygons come first, then circles, in file order (QGC's upload order); frame MAV_FRAME_GLOBAL
//! (QGC's for fence items; the altitude is unused). `rallyPoints` (`version` 2): `points[i]` =
//! `[lat, lon, alt]`, alt above home (QGC's MAV_FRAME_GLOBAL_RELATIVE_ALT), as
//! MAV_CMD_NAV_RALLY_POINT. A section left out is empty; a malformed one is refused naming the
//! entry. A `QGC WPL 110` file has neither.
// Untrusted bytes (files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use serde_json::Value;

use super::item::{ItemFields, FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT};
use super::plan_file::ParseError;
use crate::vehicle::geofence::{
    CMD_FENCE_CIRCLE_EXCLUSION, CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION,
    CMD_FENCE_POLYGON_INCLUSION, CMD_RALLY_POINT,
};

/// A plan's fence and rally items, in upload order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanGeo {
    pub fence: Vec<ItemFields>,
    pub rally: Vec<ItemFields>,
}

fn err(at: String, what: impl Into<String>) -> ParseError {
    ParseError::Item {
        at,
        what: what.into(),
    }
}

/// deg -> deg * 1e7 (an out-of-range value is refused by the validation).
fn e7(deg: f64) -> i32 {
    (deg * 1e7).round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
}

/// `[lat, lon]` (or `[lat, lon, alt]` when `with_alt`) of finite numbers.
fn coords(v: Option<&Value>, at: &str, with_alt: bool) -> Result<(i32, i32, f32), ParseError> {
    let n = if with_alt { 3 } else { 2 };
    let a = v
        .and_then(Value::as_array)
        .filter(|a| a.len() == n)
        .ok_or_else(|| err(at.to_string(), format!("must be an array of {n} numbers")))?;
    let mut x = [0.0f64; 3];
    for (slot, v) in x.iter_mut().zip(a) {
        *slot = v
            .as_f64()
            .filter(|f| f.is_finite())
            .ok_or_else(|| err(at.to_string(), format!("{v} is not a finite number")))?;
    }
    let [lat, lon, alt] = x;
    Ok((e7(lat), e7(lon), alt as f32))
}

fn item(command: u16, frame: u8, p1: f32, (x, y, z): (i32, i32, f32)) -> ItemFields {
    ItemFields {
        command,
        frame,
        autocontinue: false,
        params: [p1, 0.0, 0.0, 0.0],
        x,
        y,
        z,
    }
}

fn version_2(section: &Value, name: &str) -> Result<(), ParseError> {
    match section.get("version").and_then(Value::as_u64) {
        Some(2) => Ok(()),
        _ => Err(ParseError::Format(format!(
            "`{name}.version` must be 2 (QGroundControl's current format)"
        ))),
    }
}

/// The `geoFence` and `rallyPoints` of `.plan` text (JSON); a `QGC WPL` text has none.
pub fn parse(text: &str) -> Result<PlanGeo, ParseError> {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with("QGC WPL") {
        return Ok(PlanGeo::default());
    }
    let root: Value = serde_json::from_str(t).map_err(|e| ParseError::Json(e.to_string()))?;
    let mut out = PlanGeo::default();
    if let Some(g) = root.get("geoFence").filter(|g| !g.is_null()) {
        version_2(g, "geoFence")?;
        let list = |key: &str| -> Result<Vec<Value>, ParseError> {
            match g.get(key) {
                None | Some(Value::Null) => Ok(Vec::new()),
                Some(Value::Array(a)) => Ok(a.clone()),
                Some(_) => Err(ParseError::Format(format!(
                    "`geoFence.{key}` is not an array"
                ))),
            }
        };
        for (i, p) in list("polygons")?.iter().enumerate() {
            let at = format!("geoFence.polygons[{i}]");
            let inclusion = p
                .get("inclusion")
                .and_then(Value::as_bool)
                .ok_or_else(|| err(at.clone(), "`inclusion` must be true or false"))?;
            let vs = p
                .get("polygon")
                .and_then(Value::as_array)
                .ok_or_else(|| err(at.clone(), "`polygon` must be an array of [lat, lon]"))?;
            let cmd = if inclusion {
                CMD_FENCE_POLYGON_INCLUSION
            } else {
                CMD_FENCE_POLYGON_EXCLUSION
            };
            for (k, v) in vs.iter().enumerate() {
                let c = coords(Some(v), &format!("{at}.polygon[{k}]"), false)?;
                out.fence.push(item(cmd, FRAME_GLOBAL, vs.len() as f32, c));
            }
        }
        for (i, c) in list("circles")?.iter().enumerate() {
            let at = format!("geoFence.circles[{i}]");
            let inclusion = c
                .get("inclusion")
                .and_then(Value::as_bool)
                .ok_or_else(|| err(at.clone(), "`inclusion` must be true or false"))?;
            let circle = c.get("circle");
            let center = coords(
                circle.and_then(|c| c.get("center")),
                &format!("{at}.circle.center"),
                false,
            )?;
            let radius = circle
                .and_then(|c| c.get("radius"))
                .and_then(Value::as_f64)
                .ok_or_else(|| err(at.clone(), "`circle.radius` must be a number"))?;
            let cmd = if inclusion {
                CMD_FENCE_CIRCLE_INCLUSION
            } else {
                CMD_FENCE_CIRCLE_EXCLUSION
            };
            out.fence
                .push(item(cmd, FRAME_GLOBAL, radius as f32, center));
        }
    }
    if let Some(r) = root.get("rallyPoints").filter(|r| !r.is_null()) {
        version_2(r, "rallyPoints")?;
        let points = match r.get("points") {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(a)) => a.clone(),
            Some(_) => {
                return Err(ParseError::Format(
                    "`rallyPoints.points` is not an array".to_string(),
                ))
            }
        };
        for (i, p) in points.iter().enumerate() {
            let c = coords(Some(p), &format!("rallyPoints.points[{i}]"), true)?;
            out.rally
                .push(item(CMD_RALLY_POINT, FRAME_GLOBAL_RELATIVE_ALT, 0.0, c));
        }
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;
    use crate::vehicle::frame::Frame;
    use crate::vehicle::geofence::{Fence, RallyStore};

    const PLAN: &str = r#"{
      "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
      "mission": { "version": 2, "items": [], "plannedHomePosition": [47.397742, 8.545594, 488] },
      "geoFence": { "version": 2,
        "polygons": [ { "inclusion": true, "version": 1,
          "polygon": [[47.38, 8.52], [47.38, 8.57], [47.42, 8.57], [47.42, 8.52]] } ],
        "circles": [ { "inclusion": false, "version": 1,
          "circle": { "center": [47.405, 8.545594], "radius": 150.5 } } ] },
      "rallyPoints": { "version": 2, "points": [[47.40, 8.55, 80], [47.39, 8.54, 120.5]] }
    }"#;

    #[test]
    fn a_plans_fence_and_rally_points_read_as_qgc_uploads_them() {
        let g = parse(PLAN).unwrap();
        assert_eq!(g.fence.len(), 5);
        assert!(g.fence[..4]
            .iter()
            .all(|f| f.command == CMD_FENCE_POLYGON_INCLUSION && f.params[0] == 4.0));
        assert_eq!(g.fence[0].x, 473_800_000);
        assert_eq!(g.fence[1].y, 85_700_000);
        assert_eq!(g.fence[4].command, CMD_FENCE_CIRCLE_EXCLUSION);
        assert_eq!(g.fence[4].params[0], 150.5);
        assert_eq!(g.rally.len(), 2);
        assert_eq!((g.rally[1].x, g.rally[1].z), (473_900_000, 120.5));
        // What the vehicle does with them: a valid fence around home, two rally points.
        let f = Fence::build(&g.fence, &Frame::default()).unwrap();
        assert_eq!((f.polygons.len(), f.circles.len()), (1, 1));
        RallyStore::default().replace(g.rally).unwrap();
    }

    #[test]
    fn sections_left_out_are_empty_and_bad_ones_are_named() {
        let none = r#"{"fileType": "Plan", "mission": {"version": 2, "items": []}}"#;
        assert_eq!(parse(none).unwrap(), PlanGeo::default());
        assert_eq!(parse("QGC WPL 110\n").unwrap(), PlanGeo::default());
        let bad = PLAN.replace("[47.42, 8.57]", "[47.42, null]");
        assert!(
            matches!(parse(&bad), Err(ParseError::Item { at, .. }) if at == "geoFence.polygons[0].polygon[2]")
        );
        let bad = PLAN.replace("[47.39, 8.54, 120.5]", "[47.39, 8.54]");
        assert!(
            matches!(parse(&bad), Err(ParseError::Item { at, .. }) if at == "rallyPoints.points[1]")
        );
        let bad = PLAN.replace("\"inclusion\": false", "\"inclusion\": 0");
        assert!(
            matches!(parse(&bad), Err(ParseError::Item { at, .. }) if at == "geoFence.circles[0]")
        );
        let bad = PLAN.replace(
            "\"geoFence\": { \"version\": 2",
            "\"geoFence\": { \"version\": 1",
        );
        assert!(matches!(parse(&bad), Err(ParseError::Format(_))));
    }
}
