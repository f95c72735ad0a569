//! The parameter registry (pure except [`persist`]'s two file functions): every gain and
//! limit of the controller, guidance and failsafes, plus the read-only PX4 parameters ground
//! stations check, each declared once in [`decl::PARAMS`].
//!
//! - [`value`]: INT32 / REAL32 values and MAVLink's bytewise encoding;
//! - [`decl`]: the declarations;
//! - [`store`]: values, get/set by name or index, validation;
//! - [`flight`]: snapshots for the cascade, guidance and failsafes;
//! - [`persist`]: the atomic parameter file;
//! - [`doc`]: the generated reference, docs/PARAMETERS.md.
//!
//! The MAVLink parameter protocol on top of it is `crate::protocol::params`.

pub mod decl;
pub mod doc;
pub mod flight;
pub mod persist;
pub mod safety;
pub mod store;
pub mod value;

pub use decl::{find, Group, ParamDecl, PARAMS};
pub use doc::reference_markdown;
pub use flight::{DatalinkLossAction, FailsafeParams, GuidanceParams};
pub use persist::{load_file, load_startup, save_file, LoadIssue, Persister};
pub use safety::{FenceAction, OffboardLossAction, RtlType, SafetyParams};
pub use store::{ParamStore, StoreError};
pub use value::{ParamType, ParamValue};
