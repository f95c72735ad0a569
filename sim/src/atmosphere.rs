//! International Standard Atmosphere (ICAO Doc 7488/3, ISO 2533:1975): troposphere with a
//! constant lapse rate up to 11 km, isothermal above (to 20 km). Geopotential altitude.

// Standard gravity g0 [m/s^2], the one the ISA's hydrostatic equation uses.
use ndsc_geo::G0_MPS2;

/// Sea-level temperature T0 [K] (ISA).
pub const T0_K: f64 = 288.15;
/// Sea-level pressure p0 [Pa] (ISA).
pub const P0_PA: f64 = 101_325.0;
/// Troposphere lapse rate L [K/m] (ISA).
pub const LAPSE_KPM: f64 = 0.0065;
/// Specific gas constant of dry air R [J/(kg K)] (ISA: 287.05287).
pub const R_AIR: f64 = 287.052_87;
/// Sea-level density rho0 = p0 / (R T0) [kg/m^3] (1.2250 in the ISA tables).
pub const RHO0_KGPM3: f64 = P0_PA / (R_AIR * T0_K);
/// Tropopause altitude [m].
pub const TROPOPAUSE_M: f64 = 11_000.0;

/// Air density [kg/m^3] at geopotential altitude `alt_m` [m] (clamped to [-2 km, 20 km]).
pub fn density_kgpm3(alt_m: f64) -> f64 {
    let h = if alt_m.is_finite() {
        alt_m.clamp(-2_000.0, 20_000.0)
    } else {
        0.0
    };
    // Exponent of the troposphere's density ratio: g0 / (L R) - 1 = 4.2559.
    let n = G0_MPS2 / (LAPSE_KPM * R_AIR) - 1.0;
    if h <= TROPOPAUSE_M {
        RHO0_KGPM3 * (1.0 - LAPSE_KPM * h / T0_K).powf(n)
    } else {
        let t11 = T0_K - LAPSE_KPM * TROPOPAUSE_M;
        let rho11 = RHO0_KGPM3 * (t11 / T0_K).powf(n);
        rho11 * (-(h - TROPOPAUSE_M) * G0_MPS2 / (R_AIR * t11)).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // ISA table values by geopotential altitude (ICAO Doc 7488 / ISO 2533; the U.S. Standard
    // Atmosphere 1976 tabulates by geometric altitude, 15 km geometric = 14 965 m geopotential).
    #[test]
    fn matches_isa_table() {
        for (h, rho) in [
            (0.0, 1.2250),
            (1000.0, 1.11164),
            (1524.0, 1.0555),
            (5000.0, 0.73612),
            (11000.0, 0.36392),
            (15000.0, 0.19367),
        ] {
            let got = density_kgpm3(h);
            assert!((got - rho).abs() / rho < 2e-4, "h {h}: {got} vs {rho}");
        }
    }
}
