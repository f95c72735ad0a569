//! Persistence: the values that differ from their defaults, in a small TOML file, written
//! atomically (temporary file in the same directory, fsync, rename, fsync of the directory),
//! so that a crash leaves either the old or the new file, never a mix.
//!
//! Loading never fails on content: a syntax error, an unknown name, a value of the wrong kind
//! or a refused value is reported as a [`LoadIssue`] and skipped; what remains is applied as
//! one batch (so p/q pairs load together). A torn file (a crash of something other than
//! ndscd while editing, a full disk) is read line by line after a syntax error, keeping every
//! complete `NAME = value` line.
//!
//! The text functions are pure; [`load_file`] and [`save_file`] are the only I/O, to be
//! called by the daemon outside the control tick.
// Untrusted bytes (network, files) must never panic here.
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::fs;
use std::io::{self, Write};
use std::path::Path;

use super::store::{ParamError, ParamStore};
use super::value::ParamValue;

/// First lines of the file.
pub const HEADER: &str =
    "# ndscd parameters that differ from their defaults (docs/PARAMETERS.md).\n\
# Written atomically by ndscd on every accepted change; edit only while ndscd is stopped.\n";

/// Something in the file that was not applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadIssue {
    /// The file is not valid TOML (it is then read line by line).
    #[error("parameter file is not valid TOML ({0}); reading it line by line")]
    Syntax(String),
    /// A line that is not `NAME = number`.
    #[error("parameter file line {line}: skipped, not `NAME = number`: {text}")]
    BadLine {
        /// 1-based line number.
        line: usize,
        /// The line (truncated to 60 characters).
        text: String,
    },
    /// A value that is not an integer or a float.
    #[error("parameter file: {name} skipped, not a number")]
    NotANumber {
        /// Key.
        name: String,
    },
    /// The file is not valid UTF-8 (read with replacement characters).
    #[error("parameter file is not valid UTF-8; reading what is legible")]
    NotUtf8,
    /// Unknown name or refused value.
    #[error("parameter file: {0}")]
    Refused(ParamError),
}

/// The file's text for `store`: only values that differ from their defaults, in table order.
pub fn to_toml(store: &ParamStore) -> String {
    let mut out = String::from(HEADER);
    out.push_str("[params]\n");
    for (d, v) in store.non_default() {
        match v {
            ParamValue::Int32(i) => out.push_str(&format!("{} = {i}\n", d.name)),
            ParamValue::Real32(x) => {
                // Shortest decimal of the f32, always with a '.' so TOML reads a float.
                let s = format!("{x:?}");
                out.push_str(&format!("{} = {s}\n", d.name));
            }
        }
    }
    out
}

fn value_of(name: &str, v: &toml::Value) -> Result<ParamValue, LoadIssue> {
    match v {
        toml::Value::Integer(i) => Ok(ParamValue::Int32(i32::try_from(*i).unwrap_or(if *i < 0 {
            i32::MIN
        } else {
            i32::MAX
        }))),
        toml::Value::Float(f) => Ok(ParamValue::Real32(*f as f32)),
        _ => Err(LoadIssue::NotANumber {
            name: name.to_string(),
        }),
    }
}

/// Parses the file's text into `(name, value)` entries and the issues met.
pub fn parse(text: &str) -> (Vec<(String, ParamValue)>, Vec<LoadIssue>) {
    let mut items = Vec::new();
    let mut issues = Vec::new();
    match toml::from_str::<toml::Table>(text) {
        Ok(table) => {
            for (key, value) in &table {
                match (key.as_str(), value) {
                    ("params", toml::Value::Table(t)) => {
                        for (name, v) in t {
                            match value_of(name, v) {
                                Ok(pv) => items.push((name.clone(), pv)),
                                Err(e) => issues.push(e),
                            }
                        }
                    }
                    (name, v) => match value_of(name, v) {
                        // A top-level `NAME = value` (hand-written file without the table).
                        Ok(pv) => items.push((name.to_string(), pv)),
                        Err(e) => issues.push(e),
                    },
                }
            }
        }
        Err(e) => {
            issues.push(LoadIssue::Syntax(e.message().to_string()));
            for (n, line) in text.lines().enumerate() {
                let t = line.trim();
                if t.is_empty() || t.starts_with('#') || t == "[params]" {
                    continue;
                }
                match toml::from_str::<toml::Table>(t) {
                    Ok(one) if one.len() == 1 => {
                        let Some((name, v)) = one.iter().next() else {
                            continue;
                        };
                        match value_of(name, v) {
                            Ok(pv) => items.push((name.clone(), pv)),
                            Err(e) => issues.push(e),
                        }
                    }
                    _ => issues.push(LoadIssue::BadLine {
                        line: n + 1,
                        text: t.chars().take(60).collect(),
                    }),
                }
            }
        }
    }
    (items, issues)
}

/// Applies the file's text to `store` (one batch); returns what was skipped.
pub fn load_str(store: &mut ParamStore, text: &str) -> Vec<LoadIssue> {
    let (items, mut issues) = parse(text);
    issues.extend(store.set_batch(&items).into_iter().map(LoadIssue::Refused));
    issues
}

/// Loads `path` into `store`. A missing file is not an error (nothing saved yet); content
/// never is (invalid UTF-8 included: reported, the legible lines used); only a file that
/// cannot be read at all (permissions, a directory) is an `Err`, which the daemon reports
/// before going on with the values it has.
pub fn load_file(store: &mut ParamStore, path: &Path) -> io::Result<Vec<LoadIssue>> {
    match fs::read(path) {
        Ok(bytes) => match String::from_utf8(bytes) {
            Ok(text) => Ok(load_str(store, &text)),
            Err(e) => {
                let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
                let mut issues = vec![LoadIssue::NotUtf8];
                issues.extend(load_str(store, &text));
                Ok(issues)
            }
        },
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(e),
    }
}

/// The start-up sequence: declared defaults, overlaid by the `[controller]` section, overlaid
/// by the parameter file at `path` (if given). Every problem is returned as a message for the
/// log; none stops the start.
pub fn load_startup(
    controller: &crate::flight::CascadeConfig,
    path: Option<&Path>,
) -> (ParamStore, Vec<String>) {
    let (mut store, errors) = ParamStore::from_cascade_config(controller);
    let mut messages: Vec<String> = errors
        .into_iter()
        .map(|e| format!("[controller]: {e}"))
        .collect();
    if let Some(path) = path {
        match load_file(&mut store, path) {
            Ok(issues) => messages.extend(issues.into_iter().map(|i| i.to_string())),
            Err(e) => messages.push(format!("parameter file {}: {e}", path.display())),
        }
    }
    (store, messages)
}

/// Saves the store when it changed since the last save (by [`ParamStore::generation`]); the
/// daemon calls [`save_if_changed`](Self::save_if_changed) after handling ground messages,
/// outside the control tick.
#[derive(Clone, Debug)]
pub struct Persister {
    path: std::path::PathBuf,
    saved_generation: u64,
}

impl Persister {
    /// For `path`, with `store` as it was loaded (nothing to save yet).
    pub fn new(path: impl Into<std::path::PathBuf>, store: &ParamStore) -> Self {
        Self {
            path: path.into(),
            saved_generation: store.generation(),
        }
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the file if `store` changed since the last successful write; `Ok(true)` when
    /// it wrote. A failed write is retried on the next call.
    pub fn save_if_changed(&mut self, store: &ParamStore) -> io::Result<bool> {
        if store.generation() == self.saved_generation {
            return Ok(false);
        }
        save_file(store, &self.path)?;
        self.saved_generation = store.generation();
        Ok(true)
    }
}

/// Writes `store`'s non-default values to `path` atomically.
pub fn save_file(store: &ParamStore, path: &Path) -> io::Result<()> {
    write_atomic(path, to_toml(store).as_bytes())
}

/// Write to a temporary file in the same directory, fsync it, rename it over `path`, fsync
/// the directory (so the rename itself is durable).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "no file name"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        #[cfg(unix)]
        fs::File::open(&dir)?.sync_all()?;
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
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
    fn only_changed_values_are_written_and_read_back() {
        let mut s = ParamStore::new();
        assert_eq!(to_toml(&s), format!("{HEADER}[params]\n"));
        s.set("NAV_ACC_RAD", ParamValue::Real32(70.0)).unwrap();
        s.set("NDSC_POS_GAMMA", ParamValue::Real32(0.06)).unwrap();
        s.set("NAV_DLL_ACT", ParamValue::Int32(2)).unwrap();
        let text = to_toml(&s);
        assert!(text.contains("NAV_ACC_RAD = 70.0\n"), "{text}");
        assert!(text.contains("NDSC_POS_GAMMA = 0.06\n"), "{text}");
        assert!(text.contains("NAV_DLL_ACT = 2\n"), "{text}");
        let mut back = ParamStore::new();
        assert!(load_str(&mut back, &text).is_empty());
        assert_eq!(back.cascade_config(), s.cascade_config());
        assert_eq!(
            back.non_default().collect::<Vec<_>>(),
            s.non_default().collect::<Vec<_>>()
        );
    }

    #[test]
    fn bad_entries_are_reported_and_skipped() {
        let text = "[params]\nNAV_ACC_RAD = 70.0\nBOGUS = 1\nPOS_TAU = \"fast\"\nNDSC_POS_P = 8\n\
                    SYS_AUTOSTART = 4001\n";
        let mut s = ParamStore::new();
        let issues = load_str(&mut s, text);
        assert_eq!(issues.len(), 4, "{issues:?}");
        assert!(issues
            .iter()
            .any(|i| i.to_string().contains("unknown param: BOGUS")));
        assert!(issues
            .iter()
            .any(|i| i.to_string().contains("POS_TAU skipped")));
        assert!(issues.iter().any(|i| i.to_string().contains("must be odd")));
        assert!(issues.iter().any(|i| i.to_string().contains("read-only")));
        assert_eq!(s.get("NAV_ACC_RAD"), Some(ParamValue::Real32(70.0)));
        assert_eq!(s.get("SYS_AUTOSTART"), Some(ParamValue::Int32(1030)));
    }

    #[test]
    fn a_torn_file_keeps_its_complete_lines() {
        let text = "[params]\nNAV_ACC_RAD = 70.0\nNDSC_POS_GAMMA = 0.0";
        let full = format!("{text}6\nPOS_K1 = 0.3\n");
        // Torn in the middle of a line, then garbage.
        let torn = format!("{}\x00\x00garb = = age\n", &full[..full.len() - 10]);
        let mut s = ParamStore::new();
        let issues = load_str(&mut s, &torn);
        assert!(matches!(issues[0], LoadIssue::Syntax(_)), "{issues:?}");
        assert_eq!(s.get("NAV_ACC_RAD"), Some(ParamValue::Real32(70.0)));
        assert_eq!(s.get("NDSC_POS_GAMMA"), Some(ParamValue::Real32(0.06)));
        assert_eq!(
            s.get("POS_K1"),
            Some(ParamValue::Real32(0.2)),
            "torn line applied"
        );
    }

    #[test]
    fn pure_garbage_leaves_the_defaults() {
        let mut s = ParamStore::new();
        let issues = load_str(&mut s, "\u{1}\u{2}not toml at all [[[\n===\n");
        assert!(!issues.is_empty());
        assert_eq!(s, ParamStore::new());
    }
}
