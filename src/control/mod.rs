//! The control laws of the paper (eqs. 3-8), pure and allocation-free over fixed-size nalgebra
//! vectors: an N-th order strict-feedback chain of D-vectors, driven by [`StrictFeedbackLaw`] as
//! BSC (eq. 5), DSC (eq. 6) or NDSC (eqs. 7-8).
//!
//! Files, one idea each:
//!
//! | file | what |
//! |---|---|
//! | `frac.rs` | `sig(x, a)` and the odd-root powers of `p/q` |
//! | `filter.rs` | [`FirstOrderFilter`], exactly discretised, and its [`DerivativeEstimate`] |
//! | `switching.rs` | [`Switching`]: `sign`, `sat(s/phi)`, `tanh(s/phi)` for the robust term |
//! | `params.rs` | [`LawKind`], [`LawParams`] and their validation; [`ParamError`] names the parameter and the rule |
//! | `bsc.rs` | one backstepping layer, eq. (5) |
//! | `dsc.rs` | one dynamic-surface layer, eq. (6) |
//! | `ndsc.rs` | one nonsingular dynamic-surface layer, eqs. (7)-(8) |
//! | `law.rs` | [`StrictFeedbackLaw`]: the chain, anti-windup, output limits, [`Internals`], [`LawFault`] |

pub mod bsc;
pub mod dsc;
pub mod filter;
pub mod frac;
pub mod law;
pub mod ndsc;
pub mod params;
pub mod switching;

pub use filter::{DerivativeEstimate, FirstOrderFilter};
pub use law::{ChainInput, Internals, LawFault, StrictFeedbackLaw};
pub use params::{LawKind, LawParams, ParamError};
pub use switching::Switching;
