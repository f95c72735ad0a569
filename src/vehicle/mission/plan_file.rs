//! Mission files (pure, except the thin [`load`]): QGroundControl's `.plan` JSON and the
//! `QGC WPL 110` text format, read into the same validated `Vec<MissionItem>` a MAVLink upload
//! produces. Each item goes through [`MissionItem::decode`] and the whole mission through
//! [`validate_mission`], exactly as `src/protocol/mission.rs` does for MISSION_ITEM_INT; a file
//! with any refused item gives an error and no mission.
//!
//! `.plan` (`fileType` "Plan", `mission.version` 2): each `mission.items[i]` of `type`
//! "SimpleItem" carries `command`, `frame`, `autoContinue`, `params[7]` (a NaN is written as
//! `null`) and `doJumpId`. A DO_JUMP's param1 names its target's `doJumpId`; it becomes the
//! target's index in the mission (what QGroundControl uploads). `plannedHomePosition` is read
//! and sets nothing, as in PX4 (home is where the vehicle is).
//!
//! The fixed-wing landing pattern, a "ComplexItem" of `complexItemType` "fwLandingPattern", is
//! expanded into the items QGroundControl uploads for it (its `LandingComplexItem::
//! appendMissionItems`, src/MissionManager/LandingComplexItem.cc, and `FixedWingLandingComplexItem`,
//! versions 1 and 2 of the item as its `load` reads them):
//! 1. DO_LAND_START, frame MISSION, every parameter 0;
//! 2. the final approach's start at `landingApproachCoordinate` (`loiterCoordinate` in older
//!    files) [lat, lon, alt]: with `useLoiterToAlt` (default true) NAV_LOITER_TO_ALT with
//!    param1 = 1 (heading required), param2 = `loiterRadius` [m], negative unless
//!    `loiterClockwise`, param3 = 0, param4 = 1 (exit at the tangent); else NAV_WAYPOINT with
//!    params 0, 0, 0, NaN;
//! 3. NAV_LAND at `landCoordinate` [lat, lon, alt], params 0.
//!
//! Items 2 and 3 take frame GLOBAL_RELATIVE_ALT when `altitudesAreRelative` (version 2; version
//! 1 has `loiterAltitudeRelative` and `landAltitudeRelative`, and QGroundControl makes both
//! relative when they differ), else GLOBAL. `stopTakingPhotos` and `stopVideoPhotos` (default
//! false when absent) make QGroundControl upload camera items after the DO_LAND_START
//! (DO_SET_CAM_TRIGG_DIST and IMAGE_STOP_CAPTURE, VIDEO_STOP_CAPTURE); this vehicle has no camera
//! and refuses those commands in an upload, so a pattern with either set is refused, naming the
//! setting. Other complex items (survey, corridor scan, structure scan, the VTOL landing) are
//! refused with their index and kind: expanding them needs QGroundControl's geometry.
//!
//! `QGC WPL 110`: after the header, one item a line, whitespace-separated (tabs in practice):
//! seq, current, frame, command, p1..p4, x (lat deg), y (lon deg), z (alt m), autocontinue;
//! blank lines and `#` comment lines are skipped, items take their order in the file (the seq
//! column is not trusted), as pymavlink's `mavwp` reads them. The first line with seq 0 is the
//! home position in QGroundControl's and Mission Planner's files: it is skipped like
//! `plannedHomePosition`, and DO_JUMP targets (numbered with home as 0 in those files) move down
//! by one. The `current` column is read and ignored: a loaded mission starts at its first item.
//!
//! Positions: latitude and longitude [deg] become MISSION_ITEM_INT's deg * 1e7 (rounded). A
//! positioned item (waypoint, loiters) with no latitude or longitude (`null`, NaN) is refused;
//! for the others an unset position is 0 (NAV_TAKEOFF: "no horizontal target").
// Untrusted bytes (files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::path::{Path, PathBuf};

use serde_json::Value;
use thiserror::Error;

use super::item::{
    validate_mission, ItemError, ItemFields, MissionItem, CMD_DO_JUMP, CMD_DO_LAND_START, CMD_LAND,
    CMD_LOITER_TIME, CMD_LOITER_TO_ALT, CMD_LOITER_TURNS, CMD_LOITER_UNLIM, CMD_WAYPOINT,
};

/// Why a mission file's text is refused (no mission is produced).
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ParseError {
    /// Neither a `QGC WPL 110` header nor JSON.
    #[error(
        "not a mission file: expected a QGroundControl .plan (JSON) or a `QGC WPL 110` header"
    )]
    UnknownFormat,
    /// Not valid JSON.
    #[error("not valid JSON: {0}")]
    Json(String),
    /// The file's overall shape (missing `mission.items`, wrong `fileType`, another version).
    #[error("{0}")]
    Format(String),
    /// One item is malformed; `at` names it (`mission.items[3]`, `line 5`).
    #[error("{at}: {what}")]
    Item { at: String, what: String },
    /// One item was decoded and refused by the mission-item validation.
    #[error("{at}: {cause}")]
    Refused { at: String, cause: ItemError },
    /// The items decoded but the mission as a whole is refused (size, DO_JUMP targets).
    #[error("mission refused: {0}")]
    Mission(ItemError),
}

/// Why [`load`] failed.
#[derive(Debug, Error)]
pub enum MissionFileError {
    /// The file could not be read.
    #[error("cannot read mission file {path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// The file was read and refused.
    #[error("mission file {path}: {error}")]
    Parse { path: PathBuf, error: ParseError },
}

/// Reads a mission file (format from its content: a `QGC WPL` header, else `.plan` JSON).
pub fn load(path: &Path) -> Result<Vec<MissionItem>, MissionFileError> {
    load_with(path, parse)
}

/// Reads the file at `path` and parses it with `parse`, both errors naming the file.
pub fn load_with<T>(
    path: &Path,
    parse: impl FnOnce(&str) -> Result<T, ParseError>,
) -> Result<T, MissionFileError> {
    let text = std::fs::read_to_string(path).map_err(|cause| MissionFileError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    parse(&text).map_err(|error| MissionFileError::Parse {
        path: path.to_path_buf(),
        error,
    })
}

/// Parses mission text in either format (a `QGC WPL` first line selects the text format).
pub fn parse(text: &str) -> Result<Vec<MissionItem>, ParseError> {
    let t = text.trim_start_matches('\u{feff}').trim_start();
    if t.starts_with("QGC WPL") {
        parse_wpl(t)
    } else if t.starts_with('{') {
        parse_plan(t)
    } else {
        Err(ParseError::UnknownFormat)
    }
}

/// deg -> deg * 1e7, saturated (an out-of-range value is then refused by the validation).
fn e7(deg: f64) -> i32 {
    let v = (deg * 1e7).round();
    v.clamp(i32::MIN as f64, i32::MAX as f64) as i32
}

fn is_positioned(command: u16) -> bool {
    matches!(
        command,
        CMD_WAYPOINT
            | CMD_LOITER_UNLIM
            | CMD_LOITER_TURNS
            | CMD_LOITER_TIME
            | CMD_LOITER_TO_ALT
            | CMD_LAND
    )
}

/// The raw numbers of one item before decoding (lat/lon in degrees, NaN = unset).
struct RawItem {
    at: String,
    command: u16,
    frame: u8,
    autocontinue: bool,
    params: [f32; 4],
    lat_deg: f64,
    lon_deg: f64,
    alt_m: f32,
}

impl RawItem {
    fn fields(&self) -> Result<ItemFields, ParseError> {
        let coord = |v: f64, index: u8, name: &str| {
            if v.is_finite() {
                Ok(e7(v))
            } else if is_positioned(self.command) {
                Err(ParseError::Item {
                    at: self.at.clone(),
                    what: format!(
                        "param{index} ({name}) of command {} is not set",
                        self.command
                    ),
                })
            } else {
                Ok(0)
            }
        };
        Ok(ItemFields {
            command: self.command,
            frame: self.frame,
            autocontinue: self.autocontinue,
            params: self.params,
            x: coord(self.lat_deg, 5, "latitude")?,
            y: coord(self.lon_deg, 6, "longitude")?,
            z: self.alt_m,
        })
    }
}

/// Decodes every item and validates the mission, as the MAVLink upload does.
fn finish(raw: Vec<RawItem>) -> Result<Vec<MissionItem>, ParseError> {
    let mut items = Vec::with_capacity(raw.len());
    for r in &raw {
        let f = r.fields()?;
        let it = MissionItem::decode(f).map_err(|cause| ParseError::Refused {
            at: r.at.clone(),
            cause,
        })?;
        items.push(it);
    }
    validate_mission(&items).map_err(ParseError::Mission)?;
    Ok(items)
}

// ---- .plan -----------------------------------------------------------------------------------

fn item_err(at: &str, what: impl Into<String>) -> ParseError {
    ParseError::Item {
        at: at.to_string(),
        what: what.into(),
    }
}

/// A JSON integer in `[0, max]`.
fn json_uint(v: Option<&Value>, at: &str, key: &str, max: u64) -> Result<u64, ParseError> {
    match v.and_then(Value::as_u64) {
        Some(n) if n <= max => Ok(n),
        Some(n) => Err(item_err(at, format!("`{key}` {n} is out of range"))),
        None => Err(item_err(
            at,
            format!("`{key}` must be a whole number >= 0 (got {})", shown(v)),
        )),
    }
}

fn shown(v: Option<&Value>) -> String {
    match v {
        None => "nothing".to_string(),
        Some(v) => {
            let s = v.to_string();
            if s.len() > 40 {
                format!("{}...", s.chars().take(40).collect::<String>())
            } else {
                s
            }
        }
    }
}

/// Parses QGroundControl `.plan` JSON.
pub fn parse_plan(text: &str) -> Result<Vec<MissionItem>, ParseError> {
    let root: Value = serde_json::from_str(text).map_err(|e| ParseError::Json(e.to_string()))?;
    let file_type = root.get("fileType").and_then(Value::as_str);
    if file_type != Some("Plan") {
        return Err(ParseError::Format(format!(
            "not a QGroundControl plan: `fileType` is {} (want \"Plan\")",
            shown(root.get("fileType"))
        )));
    }
    let mission = root
        .get("mission")
        .and_then(Value::as_object)
        .ok_or_else(|| ParseError::Format("no `mission` object".to_string()))?;
    match mission.get("version").and_then(Value::as_u64) {
        Some(2) => {}
        _ => {
            return Err(ParseError::Format(format!(
            "`mission.version` is {} (only version 2, QGroundControl's current format, is read)",
            shown(mission.get("version"))
        )))
        }
    }
    // Read (its shape checked) and then ignored: PX4 takes home from the vehicle.
    if let Some(h) = mission.get("plannedHomePosition") {
        let ok = h.is_null()
            || h.as_array()
                .is_some_and(|a| a.len() == 3 && a.iter().all(|x| x.is_number() || x.is_null()));
        if !ok {
            return Err(ParseError::Format(
                "`mission.plannedHomePosition` must be [lat, lon, alt]".to_string(),
            ));
        }
    }
    let list = mission
        .get("items")
        .and_then(Value::as_array)
        .ok_or_else(|| ParseError::Format("no `mission.items` array".to_string()))?;
    let mut raw = Vec::with_capacity(list.len());
    let mut jump_ids: Vec<Option<u64>> = Vec::with_capacity(list.len());
    for (i, v) in list.iter().enumerate() {
        let at = format!("mission.items[{i}]");
        let obj = v
            .as_object()
            .ok_or_else(|| item_err(&at, "is not an object"))?;
        match obj.get("type").and_then(Value::as_str) {
            Some("SimpleItem") => {}
            Some("ComplexItem") => {
                let kind = obj
                    .get("complexItemType")
                    .and_then(Value::as_str)
                    .unwrap_or("unknown");
                if kind == FW_LANDING_PATTERN {
                    for r in fw_landing_pattern(obj, &at)? {
                        raw.push(r);
                        jump_ids.push(None);
                    }
                    continue;
                }
                return Err(item_err(
                    &at,
                    format!(
                        "a \"{kind}\" complex item is not supported; convert it to simple \
                         items (waypoints) in QGroundControl first"
                    ),
                ));
            }
            _ => {
                return Err(item_err(
                    &at,
                    format!("`type` is {} (want \"SimpleItem\")", shown(obj.get("type"))),
                ))
            }
        }
        let command = json_uint(obj.get("command"), &at, "command", u16::MAX as u64)? as u16;
        let frame = json_uint(obj.get("frame"), &at, "frame", u8::MAX as u64)? as u8;
        let autocontinue = obj
            .get("autoContinue")
            .and_then(Value::as_bool)
            .ok_or_else(|| item_err(&at, "`autoContinue` must be true or false"))?;
        let params = obj
            .get("params")
            .and_then(Value::as_array)
            .ok_or_else(|| item_err(&at, "no `params` array"))?;
        if params.len() != 7 {
            return Err(item_err(
                &at,
                format!("`params` has {} entries (want 7)", params.len()),
            ));
        }
        let mut p = [f64::NAN; 7];
        for (k, (slot, v)) in p.iter_mut().zip(params).enumerate() {
            *slot = match v {
                Value::Null => f64::NAN,
                v => v.as_f64().ok_or_else(|| {
                    item_err(&at, format!("params[{k}] is {v} (want a number or null)"))
                })?,
            };
        }
        let [p1, p2, p3, p4, lat, lon, alt] = p;
        jump_ids.push(match obj.get("doJumpId") {
            None | Some(Value::Null) => None,
            Some(v) => Some(
                v.as_u64()
                    .ok_or_else(|| item_err(&at, format!("`doJumpId` is {v} (want a number)")))?,
            ),
        });
        raw.push(RawItem {
            at,
            command,
            frame,
            autocontinue,
            params: [p1 as f32, p2 as f32, p3 as f32, p4 as f32],
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt as f32,
        });
    }
    // DO_JUMP's param1 is its target's doJumpId in the file; the vehicle wants the index.
    for r in raw.iter_mut().filter(|r| r.command == CMD_DO_JUMP) {
        let id = r.params[0];
        if !(id.is_finite() && id.fract() == 0.0 && id >= 0.0) {
            continue; // refused by the decoding, naming param1
        }
        let target = jump_ids.iter().position(|j| *j == Some(id as u64));
        match target {
            Some(index) => r.params[0] = index as f32,
            None => {
                return Err(item_err(
                    &r.at,
                    format!("DO_JUMP to doJumpId {id}, which no item has"),
                ))
            }
        }
    }
    finish(raw)
}

/// QGroundControl's `complexItemType` of the fixed-wing landing pattern.
pub const FW_LANDING_PATTERN: &str = "fwLandingPattern";
/// MAV_FRAME_MISSION.
const FRAME_MISSION: u8 = 2;
/// MAV_FRAME_GLOBAL.
const FRAME_GLOBAL: u8 = 0;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT.
const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;

/// A required boolean of a complex item.
fn json_bool(
    obj: &serde_json::Map<String, Value>,
    at: &str,
    key: &str,
) -> Result<bool, ParseError> {
    obj.get(key).and_then(Value::as_bool).ok_or_else(|| {
        item_err(
            at,
            format!(
                "`{key}` must be true or false (got {})",
                shown(obj.get(key))
            ),
        )
    })
}

/// An optional boolean of a complex item (`default` when absent).
fn json_bool_or(
    obj: &serde_json::Map<String, Value>,
    at: &str,
    key: &str,
    default: bool,
) -> Result<bool, ParseError> {
    match obj.get(key) {
        None => Ok(default),
        Some(_) => json_bool(obj, at, key),
    }
}

/// A [lat, lon, alt] coordinate of a complex item, every entry a number (QGroundControl's
/// `JsonHelper::loadGeoCoordinate` with the altitude required).
fn json_coord(
    obj: &serde_json::Map<String, Value>,
    at: &str,
    key: &str,
) -> Result<(f64, f64, f64), ParseError> {
    let bad = || {
        item_err(
            at,
            format!(
                "`{key}` must be [lat, lon, alt] in numbers (got {})",
                shown(obj.get(key))
            ),
        )
    };
    let a = obj.get(key).and_then(Value::as_array).ok_or_else(bad)?;
    match a.as_slice() {
        [lat, lon, alt] => match (lat.as_f64(), lon.as_f64(), alt.as_f64()) {
            (Some(lat), Some(lon), Some(alt)) => Ok((lat, lon, alt)),
            _ => Err(bad()),
        },
        _ => Err(bad()),
    }
}

/// Expands a "fwLandingPattern" complex item into the items QGroundControl uploads for it (see
/// the module doc); `at` names the item in the file.
fn fw_landing_pattern(
    obj: &serde_json::Map<String, Value>,
    at: &str,
) -> Result<Vec<RawItem>, ParseError> {
    let version = json_uint(obj.get("version"), at, "version", u64::MAX)?;
    let relative = match version {
        1 => {
            let loiter = json_bool(obj, at, "loiterAltitudeRelative")?;
            let land = json_bool(obj, at, "landAltitudeRelative")?;
            // QGroundControl: differing settings are no longer supported, both become relative.
            loiter || land
        }
        2 => {
            json_bool(obj, at, "valueSetIsDistance")?;
            json_bool(obj, at, "altitudesAreRelative")?
        }
        v => {
            return Err(item_err(
                at,
                format!("{FW_LANDING_PATTERN} version {v} is not supported (want 1 or 2)"),
            ))
        }
    };
    let approach_key = if obj.contains_key("landingApproachCoordinate") {
        "landingApproachCoordinate"
    } else {
        "loiterCoordinate"
    };
    let (a_lat, a_lon, a_alt) = json_coord(obj, at, approach_key)?;
    let (l_lat, l_lon, l_alt) = json_coord(obj, at, "landCoordinate")?;
    let radius_m = obj
        .get("loiterRadius")
        .and_then(Value::as_f64)
        .ok_or_else(|| {
            item_err(
                at,
                format!(
                    "`loiterRadius` must be a number (got {})",
                    shown(obj.get("loiterRadius"))
                ),
            )
        })?;
    let clockwise = json_bool(obj, at, "loiterClockwise")?;
    let use_loiter = json_bool_or(obj, at, "useLoiterToAlt", true)?;
    for (key, what) in [
        (
            "stopTakingPhotos",
            "DO_SET_CAM_TRIGG_DIST and IMAGE_STOP_CAPTURE",
        ),
        ("stopVideoPhotos", "VIDEO_STOP_CAPTURE"),
    ] {
        if json_bool_or(obj, at, key, false)? {
            return Err(item_err(
                at,
                format!(
                    "`{key}` is set: QGroundControl would upload {what}, which this vehicle \
                     (no camera) refuses; clear it in the landing pattern's camera settings"
                ),
            ));
        }
    }
    let frame = if relative {
        FRAME_GLOBAL_RELATIVE_ALT
    } else {
        FRAME_GLOBAL
    };
    let item =
        |k: usize, command: u16, frame: u8, params: [f32; 4], pos: (f64, f64, f64)| RawItem {
            at: format!("{at} ({FW_LANDING_PATTERN} item {k})"),
            command,
            frame,
            autocontinue: true,
            params,
            lat_deg: pos.0,
            lon_deg: pos.1,
            alt_m: pos.2 as f32,
        };
    let approach = if use_loiter {
        let signed = if clockwise { radius_m } else { -radius_m };
        item(
            1,
            CMD_LOITER_TO_ALT,
            frame,
            [1.0, signed as f32, 0.0, 1.0],
            (a_lat, a_lon, a_alt),
        )
    } else {
        item(
            1,
            CMD_WAYPOINT,
            frame,
            [0.0, 0.0, 0.0, f32::NAN],
            (a_lat, a_lon, a_alt),
        )
    };
    Ok(vec![
        item(
            0,
            CMD_DO_LAND_START,
            FRAME_MISSION,
            [0.0; 4],
            (0.0, 0.0, 0.0),
        ),
        approach,
        item(2, CMD_LAND, frame, [0.0; 4], (l_lat, l_lon, l_alt)),
    ])
}

// ---- QGC WPL 110 -----------------------------------------------------------------------------

/// Parses the `QGC WPL 110` text format.
pub fn parse_wpl(text: &str) -> Result<Vec<MissionItem>, ParseError> {
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or_default();
    if header != "QGC WPL 110" {
        return Err(ParseError::Format(format!(
            "header is {header:?}; only \"QGC WPL 110\" is read"
        )));
    }
    let mut raw: Vec<RawItem> = Vec::new();
    let mut home_skipped = false;
    let mut first = true;
    for (n, line) in lines {
        let at = format!("line {}", n + 1);
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split_whitespace().collect();
        let [seq, current, frame, command, p1, p2, p3, p4, x, y, z, autocontinue] = cols.as_slice()
        else {
            return Err(item_err(&at, format!("{} columns (want 12)", cols.len())));
        };
        let int = |s: &str, name: &str, max: u64| -> Result<u64, ParseError> {
            match s.parse::<u64>() {
                Ok(v) if v <= max => Ok(v),
                _ => Err(item_err(
                    &at,
                    format!("{name} {s:?} is not a whole number in [0, {max}]"),
                )),
            }
        };
        let float = |s: &str, name: &str| -> Result<f64, ParseError> {
            s.parse::<f64>()
                .map_err(|_| item_err(&at, format!("{name} {s:?} is not a number")))
        };
        let seq = int(seq, "seq", u64::from(u16::MAX))?;
        let _current = int(current, "current", 1)?;
        let frame = int(frame, "frame", u64::from(u8::MAX))? as u8;
        let command = int(command, "command", u64::from(u16::MAX))? as u16;
        let autocontinue = int(autocontinue, "autocontinue", 1)? == 1;
        let p = [
            float(p1, "param1")? as f32,
            float(p2, "param2")? as f32,
            float(p3, "param3")? as f32,
            float(p4, "param4")? as f32,
        ];
        let (lat, lon, alt) = (float(x, "x")?, float(y, "y")?, float(z, "z")? as f32);
        if std::mem::take(&mut first) && seq == 0 {
            home_skipped = true; // the home line: read, sets nothing
            continue;
        }
        raw.push(RawItem {
            at,
            command,
            frame,
            autocontinue,
            params: p,
            lat_deg: lat,
            lon_deg: lon,
            alt_m: alt,
        });
    }
    if home_skipped {
        // DO_JUMP targets count the home line as item 0.
        for r in raw.iter_mut().filter(|r| r.command == CMD_DO_JUMP) {
            let t = r.params[0];
            if t.is_finite() && t.fract() == 0.0 {
                if t < 1.0 {
                    return Err(item_err(&r.at, "DO_JUMP to the home line (item 0)"));
                }
                r.params[0] = t - 1.0;
            }
        }
    }
    finish(raw)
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
    use crate::vehicle::mission::item::{
        AltRef, ItemKind, CMD_DO_CHANGE_SPEED, CMD_RETURN_TO_LAUNCH, CMD_TAKEOFF,
    };

    const PLAN: &str = r#"{
  "fileType": "Plan",
  "geoFence": {"circles": [], "polygons": [], "version": 2},
  "groundStation": "QGroundControl",
  "mission": {
    "cruiseSpeed": 15,
    "firmwareType": 12,
    "hoverSpeed": 5,
    "items": [
      {"autoContinue": true, "command": 22, "doJumpId": 1, "frame": 3,
       "params": [15, 0, 0, null, 0, 0, 120], "type": "SimpleItem"},
      {"AMSLAltAboveTerrain": null, "Altitude": 100, "AltitudeMode": 1,
       "autoContinue": true, "command": 16, "doJumpId": 2, "frame": 3,
       "params": [0, null, 0, null, 47.4067, 8.5456, 100], "type": "SimpleItem"},
      {"autoContinue": true, "command": 178, "doJumpId": 3, "frame": 2,
       "params": [0, 40, -1, 0, 0, 0, 0], "type": "SimpleItem"},
      {"autoContinue": true, "command": 16, "doJumpId": 4, "frame": 0,
       "params": [0, 25, 0, null, 47.4067, 8.5589, 588], "type": "SimpleItem"},
      {"autoContinue": true, "command": 177, "doJumpId": 5, "frame": 2,
       "params": [2, 3, 0, 0, 0, 0, 0], "type": "SimpleItem"},
      {"autoContinue": true, "command": 20, "doJumpId": 6, "frame": 2,
       "params": [0, 0, 0, 0, 0, 0, 0], "type": "SimpleItem"}
    ],
    "plannedHomePosition": [47.397742, 8.545594, 488],
    "vehicleType": 1,
    "version": 2
  },
  "rallyPoints": {"points": [], "version": 2},
  "version": 1
}"#;

    #[test]
    fn plan_with_null_params_reads_as_an_upload_would() {
        let items = parse(PLAN).unwrap();
        assert_eq!(items.len(), 6);
        let cmds: Vec<u16> = items.iter().map(|i| i.fields.command).collect();
        assert_eq!(
            cmds,
            [
                CMD_TAKEOFF,
                CMD_WAYPOINT,
                CMD_DO_CHANGE_SPEED,
                CMD_WAYPOINT,
                CMD_DO_JUMP,
                CMD_RETURN_TO_LAUNCH
            ]
        );
        match items[1].kind {
            ItemKind::Waypoint {
                point,
                acceptance_radius_m,
                ..
            } => {
                assert_eq!(point.lat_e7, 474_067_000);
                assert_eq!(point.lon_e7, 85_456_000);
                assert_eq!(point.alt_ref, AltRef::Home);
                assert_eq!(acceptance_radius_m, None); // null = NaN = default
            }
            k => panic!("{k:?}"),
        }
        assert!(items[1].fields.params[1].is_nan());
        match items[3].kind {
            ItemKind::Waypoint {
                point,
                acceptance_radius_m,
                ..
            } => {
                assert_eq!(point.alt_ref, AltRef::Msl);
                assert_eq!(acceptance_radius_m, Some(25.0));
            }
            k => panic!("{k:?}"),
        }
        match items[0].kind {
            ItemKind::Takeoff {
                horizontal_e7,
                alt_m,
                ..
            } => {
                assert_eq!(horizontal_e7, None);
                assert_eq!(alt_m, 120.0);
            }
            k => panic!("{k:?}"),
        }
        // doJumpId 2 is the item at index 1.
        assert_eq!(
            items[4].kind,
            ItemKind::DoJump {
                target_seq: 1,
                repeat: 3
            }
        );
    }

    /// The same decoding as the MAVLink upload: each item equals `MissionItem::decode` of the
    /// MISSION_ITEM_INT numbers.
    #[test]
    fn items_equal_the_decoded_upload_fields() {
        for it in parse(PLAN).unwrap() {
            // Debug text: NaN parameters compare equal there.
            assert_eq!(
                format!("{:?}", MissionItem::decode(it.fields).unwrap()),
                format!("{it:?}")
            );
        }
    }

    const WPL: &str = "QGC WPL 110\n\
        0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.000000\t1\n\
        # the climb\n\
        1\t0\t3\t22\t15.0\t0\t0\tnan\t0\t0\t120.0\t1\n\
        \n\
        2\t0\t3\t16\t0.000000\t0.000000\t0.000000\t0.000000\t47.4067\t8.5456\t100.000000\t1\n\
        3 0 3 17 0 0 -150 0 47.4067 8.5589 100 1\n\
        4\t0\t2\t177\t2\t1\t0\t0\t0\t0\t0\t1\n";

    #[test]
    fn wpl_skips_the_home_line_and_shifts_jumps() {
        let items = parse(WPL).unwrap();
        assert_eq!(items.len(), 4);
        assert_eq!(items[0].fields.command, CMD_TAKEOFF);
        assert!(items[0].fields.params[3].is_nan());
        match items[2].kind {
            ItemKind::LoiterUnlim { point, radius } => {
                assert_eq!(point.lon_e7, 85_589_000);
                assert_eq!(radius.radius_m, Some(150.0));
                assert!(!radius.clockwise);
            }
            k => panic!("{k:?}"),
        }
        // param1 2 counts home as 0: the waypoint on line 6 is item 1 here.
        assert_eq!(
            items[3].kind,
            ItemKind::DoJump {
                target_seq: 1,
                repeat: 1
            }
        );
        // A file without a home line keeps every item and its jump numbers.
        let no_home = "QGC WPL 110\n1 0 3 16 0 0 0 0 47.4 8.5 100 1\n2 0 2 177 0 1 0 0 0 0 0 1\n";
        let items = parse(no_home).unwrap();
        assert_eq!(items.len(), 2);
        assert_eq!(
            items[1].kind,
            ItemKind::DoJump {
                target_seq: 0,
                repeat: 1
            }
        );
    }

    #[test]
    fn plan_and_wpl_of_the_same_mission_agree() {
        let plan = r#"{"fileType": "Plan", "version": 1, "mission": {"version": 2,
            "plannedHomePosition": [47.397742, 8.545594, 488], "items": [
            {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": true,
             "doJumpId": 1, "params": [0, 0, 0, 0, 47.4067, 8.5456, 100]},
            {"type": "SimpleItem", "command": 177, "frame": 2, "autoContinue": true,
             "doJumpId": 2, "params": [1, 2, 0, 0, 0, 0, 0]}]}}"#;
        let wpl = "QGC WPL 110\n0 1 0 16 0 0 0 0 47.397742 8.545594 488 1\n\
                   1 0 3 16 0 0 0 0 47.4067 8.5456 100 1\n2 0 2 177 1 2 0 0 0 0 0 1\n";
        assert_eq!(parse(plan).unwrap(), parse(wpl).unwrap());
    }

    #[test]
    fn refused_items_name_the_item_and_the_cause() {
        let speed_item = r#"{"autoContinue": true, "command": 178, "doJumpId": 3, "frame": 2,
       "params": [0, 40, -1, 0, 0, 0, 0], "type": "SimpleItem"}"#;
        assert!(PLAN.contains(speed_item));
        let complex = PLAN.replace(
            speed_item,
            r#"{"type": "ComplexItem", "complexItemType": "survey", "version": 5}"#,
        );
        let e = parse(&complex).unwrap_err().to_string();
        assert!(
            e.contains("mission.items[2]") && e.contains("survey"),
            "{e}"
        );
        // NAV_VTOL_LAND is not supported: the validation's own error, with the item.
        let land = PLAN.replace(r#""command": 20,"#, r#""command": 85,"#);
        let e = parse(&land).unwrap_err();
        assert_eq!(
            e,
            ParseError::Refused {
                at: "mission.items[5]".into(),
                cause: ItemError::UnsupportedCommand(85)
            }
        );
        assert!(e.to_string().contains("command 85 is not supported"), "{e}");
        // A waypoint without a position.
        let e = parse(&PLAN.replace("47.4067, 8.5456", "null, 8.5456"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mission.items[1]") && e.contains("latitude"),
            "{e}"
        );
        // A jump to a doJumpId nobody has.
        let e = parse(&PLAN.replace("[2, 3, 0, 0, 0, 0, 0]", "[9, 3, 0, 0, 0, 0, 0]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mission.items[4]") && e.contains("doJumpId 9"),
            "{e}"
        );
        // WPL: a refused frame names the line.
        let e = parse(&WPL.replace("3 0 3 17", "3 0 1 17"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 7") && e.contains("frame 1"), "{e}");
        // WPL: a jump to the home line.
        let e = parse(&WPL.replace("177\t2\t1", "177\t0\t1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 8") && e.contains("home"), "{e}");
    }

    #[test]
    fn malformed_files_are_refused_clearly() {
        for (text, want) in [
            ("", "not a mission file"),
            ("hello", "not a mission file"),
            ("{\"fileType\": \"Plan\",", "not valid JSON"),
            ("{\"fileType\": \"Mission\"}", "fileType"),
            (
                "{\"fileType\": \"Plan\", \"mission\": {\"version\": 1, \"items\": []}}",
                "version",
            ),
            (
                "{\"fileType\": \"Plan\", \"mission\": {\"version\": 2}}",
                "mission.items",
            ),
            ("QGC WPL 100\n", "QGC WPL 110"),
            ("QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 488\n", "11 columns"),
            (
                "QGC WPL 110\n0 1 0 16 0 0 0 0 47 8 488 1.0\n",
                "autocontinue",
            ),
            ("QGC WPL 110\n1 0 3 16 0 0 0 0 47 8 x 1\n", "line 2: z"),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
        let e = parse(&PLAN.replace("[15, 0, 0, null, 0, 0, 120]", "[15, 0, 0, 0, 120]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mission.items[0]") && e.contains("5 entries"),
            "{e}"
        );
        let e = parse(&PLAN.replace(
            "[15, 0, 0, null, 0, 0, 120]",
            "[15, \"a\", 0, 0, 0, 0, 120]",
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("params[1]"), "{e}");
        let e = parse(&PLAN.replace("\"command\": 22,", "\"command\": -1,"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mission.items[0]") && e.contains("command"),
            "{e}"
        );
        // Empty missions are valid (clear the mission).
        assert!(parse("QGC WPL 110\n").unwrap().is_empty());
    }

    #[test]
    fn load_names_the_file() {
        let e = load(Path::new("/nonexistent/m.plan"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/m.plan"), "{e}");
        let dir = std::env::temp_dir().join(format!("ndscd-plan-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.plan");
        std::fs::write(&p, "{\"fileType\": \"Plan\"}").unwrap();
        let e = load(&p).unwrap_err().to_string();
        assert!(e.contains("bad.plan") && e.contains("mission"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A plan holding one fixed-wing landing pattern written with QGroundControl's keys
    /// (`LandingComplexItem::_save` plus `FixedWingLandingComplexItem::save`), `extra` spliced
    /// into the complex item, which replaces `"KEY": value` pairs listed in `drop`.
    fn landing_plan(extra: &str, drop: &[&str]) -> String {
        let mut keys = vec![
            r#""altitudesAreRelative": true"#.to_string(),
            r#""complexItemType": "fwLandingPattern""#.to_string(),
            r#""landCoordinate": [47.397742, 8.549568, 0]"#.to_string(),
            r#""landingApproachCoordinate": [47.4004404, 8.5336719, 60]"#.to_string(),
            r#""loiterClockwise": true"#.to_string(),
            r#""loiterRadius": 75"#.to_string(),
            r#""stopTakingPhotos": false"#.to_string(),
            r#""stopVideoPhotos": false"#.to_string(),
            r#""type": "ComplexItem""#.to_string(),
            r#""useLoiterToAlt": true"#.to_string(),
            r#""valueSetIsDistance": false"#.to_string(),
            r#""version": 2"#.to_string(),
        ];
        keys.retain(|k| !drop.iter().any(|d| k.starts_with(&format!("\"{d}\""))));
        if !extra.is_empty() {
            keys.push(extra.to_string());
        }
        format!(
            r#"{{"fileType": "Plan", "version": 1,
  "geoFence": {{"circles": [], "polygons": [], "version": 2}},
  "rallyPoints": {{"points": [], "version": 2}},
  "mission": {{"version": 2, "firmwareType": 12, "vehicleType": 1,
    "plannedHomePosition": [47.397742, 8.545594, 488],
    "items": [
      {{"autoContinue": true, "command": 16, "doJumpId": 1, "frame": 3,
        "params": [0, 0, 0, null, 47.4067365, 8.5853345, 150], "type": "SimpleItem"}},
      {{{}}}
    ]}}}}"#,
            keys.join(", ")
        )
    }

    /// The fields QGroundControl uploads for the pattern of [`landing_plan`], written from its
    /// `appendMissionItems` / `_createFinalApproachItem` / `_createLandItem`.
    fn qgc_upload(frame: u8, approach: (u16, [f32; 4])) -> Vec<ItemFields> {
        vec![
            ItemFields {
                command: 189,
                frame: 2,
                autocontinue: true,
                params: [0.0; 4],
                x: 0,
                y: 0,
                z: 0.0,
            },
            ItemFields {
                command: approach.0,
                frame,
                autocontinue: true,
                params: approach.1,
                x: 474_004_404,
                y: 85_336_719,
                z: 60.0,
            },
            ItemFields {
                command: 21,
                frame,
                autocontinue: true,
                params: [0.0; 4],
                x: 473_977_420,
                y: 85_495_680,
                z: 0.0,
            },
        ]
    }

    fn landing_fields(text: &str) -> Vec<String> {
        parse(text)
            .unwrap()
            .iter()
            .skip(1)
            .map(|it| format!("{:?}", it.fields))
            .collect()
    }

    fn debug(fields: Vec<ItemFields>) -> Vec<String> {
        fields.iter().map(|f| format!("{f:?}")).collect()
    }

    #[test]
    fn a_fw_landing_pattern_expands_into_what_qgc_uploads() {
        // Loiter to altitude, clockwise (positive radius), relative altitudes.
        assert_eq!(
            landing_fields(&landing_plan("", &[])),
            debug(qgc_upload(3, (31, [1.0, 75.0, 0.0, 1.0])))
        );
        // Counter-clockwise: negative radius; absolute altitudes: frame GLOBAL.
        let ccw = landing_plan(
            r#""loiterClockwise": false, "altitudesAreRelative": false"#,
            &["loiterClockwise", "altitudesAreRelative"],
        );
        assert_eq!(
            landing_fields(&ccw),
            debug(qgc_upload(0, (31, [1.0, -75.0, 0.0, 1.0])))
        );
        // A waypoint instead of the loiter: params 0, 0, 0, NaN.
        let wp = landing_plan(r#""useLoiterToAlt": false"#, &["useLoiterToAlt"]);
        assert_eq!(
            landing_fields(&wp),
            debug(qgc_upload(3, (16, [0.0, 0.0, 0.0, f32::NAN])))
        );
        // Absent useLoiterToAlt and camera keys take QGroundControl's load defaults (loiter,
        // no camera items).
        let bare = landing_plan(
            "",
            &["useLoiterToAlt", "stopTakingPhotos", "stopVideoPhotos"],
        );
        assert_eq!(
            landing_fields(&bare),
            landing_fields(&landing_plan("", &[]))
        );
        // Version 1: `loiterCoordinate`, per-point relative flags (differing: both relative).
        let v1 = landing_plan(
            r#""version": 1, "loiterCoordinate": [47.4004404, 8.5336719, 60],
               "loiterAltitudeRelative": false, "landAltitudeRelative": true"#,
            &[
                "version",
                "landingApproachCoordinate",
                "altitudesAreRelative",
                "valueSetIsDistance",
            ],
        );
        assert_eq!(
            landing_fields(&v1),
            debug(qgc_upload(3, (31, [1.0, 75.0, 0.0, 1.0])))
        );
        // The mission decodes as a landing: the waypoint, DO_LAND_START, the loiter, NAV_LAND.
        let items = parse(&landing_plan("", &[])).unwrap();
        assert_eq!(items.len(), 4);
        assert!(matches!(
            items[1].kind,
            ItemKind::LandStart {
                horizontal_e7: None
            }
        ));
        assert!(matches!(items[3].kind, ItemKind::Land { .. }));
    }

    #[test]
    fn a_fw_landing_pattern_qgc_could_not_upload_here_is_refused_naming_the_cause() {
        let refused = |extra: &str, drop: &[&str], want: &str| {
            let e = parse(&landing_plan(extra, drop)).unwrap_err().to_string();
            assert!(e.starts_with("mission.items[1]"), "{e}");
            assert!(e.contains(want), "{e} (want {want})");
        };
        refused(
            r#""stopTakingPhotos": true"#,
            &["stopTakingPhotos"],
            "`stopTakingPhotos` is set",
        );
        refused(
            r#""stopVideoPhotos": true"#,
            &["stopVideoPhotos"],
            "`stopVideoPhotos` is set",
        );
        refused(
            r#""version": 3"#,
            &["version"],
            "version 3 is not supported",
        );
        refused(
            "",
            &["landCoordinate"],
            "`landCoordinate` must be [lat, lon, alt]",
        );
        refused(
            r#""landingApproachCoordinate": [47.4, 8.5]"#,
            &["landingApproachCoordinate"],
            "`landingApproachCoordinate` must be",
        );
        refused("", &["loiterRadius"], "`loiterRadius` must be a number");
        refused(
            "",
            &["altitudesAreRelative"],
            "`altitudesAreRelative` must be true or false",
        );
        refused("", &["valueSetIsDistance"], "`valueSetIsDistance`");
        // A landing point the validation refuses names the expanded item.
        refused(
            r#""landCoordinate": [95, 8.5, 0]"#,
            &["landCoordinate"],
            "(fwLandingPattern item 2)",
        );
    }

    #[test]
    fn the_bundled_circuit_plan_lands_as_the_bundled_waypoints_file_does() {
        // configs/missions/airfield_circuit.plan holds the landing of runway_landing.waypoints
        // (a file QGroundControl's upload was written out to) as a fwLandingPattern.
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/missions");
        let plan = load(&root.join("airfield_circuit.plan")).unwrap();
        let wpl = load(&root.join("runway_landing.waypoints")).unwrap();
        assert_eq!(plan.len(), 6);
        assert_eq!(wpl.len(), 6);
        for k in 3..6 {
            assert_eq!(
                format!("{:?}", plan[k].fields),
                format!("{:?}", wpl[k].fields),
                "{k}"
            );
        }
        for k in 0..3 {
            let (p, w) = (&plan[k].fields, &wpl[k].fields);
            assert_eq!(
                (p.command, p.frame, p.x, p.y, p.z),
                (w.command, w.frame, w.x, w.y, w.z)
            );
        }
    }

    #[test]
    fn bundled_fixtures_parse_to_the_same_mission() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/missions");
        let plan = load(&root.join("square.plan")).unwrap();
        let wpl = load(&root.join("square.waypoints")).unwrap();
        assert_eq!(format!("{plan:?}"), format!("{wpl:?}"));
        assert_eq!(plan.len(), 6);
    }
}
