//! Local NED <-> geodetic: the origin type and its tangent-plane conversions live once, in the
//! `ndsc-geo` crate, shared with the simulator (which publishes GLOBAL_POSITION_INT through the
//! same [`GeoOrigin::to_geodetic`]), so a latitude/longitude the simulator reports maps back to
//! the NED position it came from (to rounding). Re-exported here under the path guidance and
//! the protocol code use.

pub use ndsc_geo::GeoOrigin;
