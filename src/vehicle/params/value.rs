//! Parameter types and values as MAVLink carries them, and PX4's bytewise encoding.
//!
//! MAVLink's PARAM_VALUE / PARAM_SET carry every value in one 4-byte `float` field. ndscd
//! advertises `MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE` (as PX4 does): an INT32
//! parameter travels as its int32 bit pattern in those 4 bytes (not as a float cast), a REAL32
//! one as the IEEE-754 float itself. QGroundControl decodes PX4 parameters this way; an
//! integer sent as a cast float would be read as garbage. The link hands us, and takes from
//! us, the field's 4 bytes as a `u32` ([`ParamValue::to_bits`], [`ParamValue::from_bits`]);
//! `f32::from_bits`/`to_bits` move them in and out of rust-mavlink's `f32` field unchanged.

use std::fmt;

use ndsc_link::mav;

/// The two parameter types ndscd declares (MAV_PARAM_TYPE_INT32 = 6, MAV_PARAM_TYPE_REAL32 = 9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamType {
    /// 32-bit signed integer (enums, ids, counts, odd exponents).
    Int32,
    /// 32-bit IEEE-754 float.
    Real32,
}

impl ParamType {
    /// The MAV_PARAM_TYPE number.
    pub fn mav_param_type(self) -> u8 {
        match self {
            ParamType::Int32 => MAV_PARAM_TYPE_INT32,
            ParamType::Real32 => MAV_PARAM_TYPE_REAL32,
        }
    }

    /// Name as in the reference (`INT32`, `REAL32`).
    pub fn as_str(self) -> &'static str {
        match self {
            ParamType::Int32 => "INT32",
            ParamType::Real32 => "REAL32",
        }
    }
}

/// MAV_PARAM_TYPE_UINT8.
pub const MAV_PARAM_TYPE_UINT8: u8 = mav::MavParamType::MAV_PARAM_TYPE_UINT8 as u8;
/// MAV_PARAM_TYPE_INT8.
pub const MAV_PARAM_TYPE_INT8: u8 = mav::MavParamType::MAV_PARAM_TYPE_INT8 as u8;
/// MAV_PARAM_TYPE_UINT16.
pub const MAV_PARAM_TYPE_UINT16: u8 = mav::MavParamType::MAV_PARAM_TYPE_UINT16 as u8;
/// MAV_PARAM_TYPE_INT16.
pub const MAV_PARAM_TYPE_INT16: u8 = mav::MavParamType::MAV_PARAM_TYPE_INT16 as u8;
/// MAV_PARAM_TYPE_UINT32.
pub const MAV_PARAM_TYPE_UINT32: u8 = mav::MavParamType::MAV_PARAM_TYPE_UINT32 as u8;
/// MAV_PARAM_TYPE_INT32.
pub const MAV_PARAM_TYPE_INT32: u8 = mav::MavParamType::MAV_PARAM_TYPE_INT32 as u8;
/// MAV_PARAM_TYPE_REAL32.
pub const MAV_PARAM_TYPE_REAL32: u8 = mav::MavParamType::MAV_PARAM_TYPE_REAL32 as u8;

/// A typed value, as MAVLink carries it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    /// An INT32 value.
    Int32(i32),
    /// A REAL32 value.
    Real32(f32),
}

impl ParamValue {
    /// Its type.
    pub fn ty(self) -> ParamType {
        match self {
            ParamValue::Int32(_) => ParamType::Int32,
            ParamValue::Real32(_) => ParamType::Real32,
        }
    }

    /// The 4 bytes of the MAVLink `param_value` field, bytewise encoding (module doc).
    pub fn to_bits(self) -> u32 {
        match self {
            ParamValue::Int32(i) => i as u32,
            ParamValue::Real32(f) => f.to_bits(),
        }
    }

    /// Decodes the 4 bytes of the `param_value` field as a value of type `ty`.
    pub fn from_bits(bits: u32, ty: ParamType) -> Self {
        match ty {
            ParamType::Int32 => ParamValue::Int32(bits as i32),
            ParamType::Real32 => ParamValue::Real32(f32::from_bits(bits)),
        }
    }

    /// The value as f64; a REAL32 goes through its shortest decimal form (see
    /// [`f32_to_f64_decimal`]) so that `0.1f32` reads as `0.1`, not `0.10000000149`.
    pub fn as_f64(self) -> f64 {
        match self {
            ParamValue::Int32(i) => i as f64,
            ParamValue::Real32(f) => f32_to_f64_decimal(f),
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Int32(i) => write!(f, "{i}"),
            ParamValue::Real32(x) => write!(f, "{x}"),
        }
    }
}

/// `f32 -> f64` through the shortest decimal that reads back as the same f32 (Rust's `Display`
/// for floats). The controller's defaults are short decimals in TOML (`tau_s = 0.1`); a REAL32
/// parameter holding them must hand back exactly those f64 numbers, not their f32 neighbours,
/// or a parameter snapshot would perturb the tuned cascade by 1e-8 relative.
pub fn f32_to_f64_decimal(v: f32) -> f64 {
    if !v.is_finite() {
        return v as f64;
    }
    v.to_string().parse::<f64>().unwrap_or(v as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn int32_travels_as_its_bit_pattern() {
        // 1030 as int32 is 0x0000_0406; as a cast float it would be 0x4480_C000.
        assert_eq!(ParamValue::Int32(1030).to_bits(), 0x0000_0406);
        assert_eq!(ParamValue::Int32(-1).to_bits(), 0xFFFF_FFFF);
        assert_eq!(
            ParamValue::from_bits(0xFFFF_FFFF, ParamType::Int32),
            ParamValue::Int32(-1)
        );
    }

    #[test]
    fn real32_travels_as_ieee754() {
        assert_eq!(ParamValue::Real32(1.0).to_bits(), 0x3F80_0000);
        assert_eq!(
            ParamValue::from_bits(0x3F80_0000, ParamType::Real32),
            ParamValue::Real32(1.0)
        );
    }

    #[test]
    fn decimal_widening_keeps_short_decimals() {
        assert_eq!(f32_to_f64_decimal(0.1), 0.1);
        assert_eq!(f32_to_f64_decimal(0.05), 0.05);
        assert_eq!(f32_to_f64_decimal(500.0), 500.0);
        assert_ne!(0.1f32 as f64, 0.1);
        assert!(f32_to_f64_decimal(f32::NAN).is_nan());
    }
}
