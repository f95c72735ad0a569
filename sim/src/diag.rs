//! Diagnostics: the `tracing` subscriber both binaries (`ndsc-sim` and `ndscd`) install at
//! start, so the library's `tracing::warn!`/`error!` reach stderr. User-facing output (status
//! lines, summaries, figures) is printed directly and is not affected.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

/// The level filter used when `RUST_LOG` is unset or does not parse: warnings and errors.
pub const DEFAULT_FILTER: &str = "warn";

/// The filter for a `RUST_LOG` value (`None`: unset): the value's directives, or
/// [`DEFAULT_FILTER`] when unset or invalid.
pub fn env_filter(rust_log: Option<&str>) -> EnvFilter {
    rust_log
        .and_then(|v| EnvFilter::try_new(v).ok())
        .unwrap_or_else(|| EnvFilter::new(DEFAULT_FILTER))
}

/// Installs the fmt subscriber on stderr with the filter from `RUST_LOG` (warnings by
/// default); colours only on a terminal. A second call (or another subscriber already set)
/// changes nothing.
pub fn install_subscriber() {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| env_filter(None));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warnings_by_default_and_rust_log_when_valid() {
        assert_eq!(env_filter(None).to_string(), "warn");
        assert_eq!(env_filter(Some("debug")).to_string(), "debug");
        assert_eq!(env_filter(Some("ndscd=info")).to_string(), "ndscd=info");
        // A value that does not parse falls back to the default rather than silencing.
        assert_eq!(env_filter(Some("ndscd=notalevel")).to_string(), "warn");
    }
}
