//! How a path written inside a file (scenario, sweep, daemon configuration) is resolved: relative
//! to the directory of the file that names it, so a command works from any directory.
//!
//! - An absolute path is used as written.
//! - A relative path is joined to the naming file's directory (`.` and `..` folded lexically, so
//!   `configs/sweeps/../scenarios/helix.toml` reads `configs/scenarios/helix.toml`).
//! - Inputs only ([`resolve_input`]): when nothing exists there but the path exists relative to
//!   the current directory, that is used, with a note on stderr. Before this rule, paths in the
//!   bundled files were written from the repository root; older files keep loading when run from
//!   there. Output directories ([`resolve_output`]) have no such fallback.

use std::path::{Component, Path, PathBuf};

/// `p` as named inside `file`, for something that must already exist (a scenario, an airframe,
/// a mission, a key file).
pub fn resolve_input(file: &Path, p: &Path) -> PathBuf {
    let beside = resolve_output(file, p);
    if p.is_relative() && !beside.exists() && p.exists() {
        tracing::warn!(
            "{} (named in {}) is not next to that file; using it relative to the current \
             directory. Paths inside files are relative to the file that names them.",
            p.display(),
            file.display()
        );
        return p.to_path_buf();
    }
    beside
}

/// `p` as named inside `file`, for something that may not exist yet (a log or state directory):
/// always relative to the file's directory.
pub fn resolve_output(file: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        return p.to_path_buf();
    }
    let dir = file.parent().unwrap_or(Path::new(""));
    normalize(&dir.join(p))
}

/// Folds `.` and `..` lexically (a leading `..` that cannot be folded is kept). An empty result
/// is `.`.
pub fn normalize(p: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            _ => out.push(c),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_are_beside_the_file() {
        let f = Path::new("configs/sweeps/smoke.toml");
        assert_eq!(
            resolve_output(f, Path::new("../scenarios/helix.toml")),
            PathBuf::from("configs/scenarios/helix.toml")
        );
        assert_eq!(
            resolve_output(Path::new("/a/b/c.toml"), Path::new("./d/../e.toml")),
            PathBuf::from("/a/b/e.toml")
        );
        assert_eq!(
            resolve_output(Path::new("c.toml"), Path::new("../x")),
            PathBuf::from("../x")
        );
        assert_eq!(
            resolve_output(Path::new("c.toml"), Path::new("logs")),
            PathBuf::from("logs")
        );
        assert_eq!(
            resolve_output(f, Path::new("/abs/x")),
            PathBuf::from("/abs/x")
        );
        assert_eq!(normalize(Path::new("/../a")), PathBuf::from("/a"));
        assert_eq!(normalize(Path::new("a/..")), PathBuf::from("."));
    }

    #[test]
    fn an_input_missing_beside_the_file_falls_back_to_the_current_directory() {
        // The test runs in the crate directory, where Cargo.toml exists.
        let f = Path::new("/nonexistent-dir-for-test/file.toml");
        assert_eq!(
            resolve_input(f, Path::new("Cargo.toml")),
            PathBuf::from("Cargo.toml")
        );
        assert_eq!(
            resolve_input(f, Path::new("no-such-file")),
            PathBuf::from("/nonexistent-dir-for-test/no-such-file")
        );
    }
}
