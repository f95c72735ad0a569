//! MAVLink's checksum, CRC-16/MCRF4XX (the "X.25" CRC of MAVLink's `checksum.h`): initial value
//! 0xFFFF, reflected polynomial 0x8408 (0x1021 bit-reversed), no final xor; the check value of
//! the ASCII string "123456789" is 0x6F91 (the CRC RevEng catalogue, entry CRC-16/MCRF4XX).
//!
//! Why our own: `mavlink::calculate_crc` goes through `crc_any`'s bit-at-a-time loop, which was
//! the largest single item in the lockstep profile (docs/PERFORMANCE.md). This one is the
//! table-driven byte-wise form of the same register (Sarwate, "Computation of cyclic redundancy
//! checks via table look-up", CACM 31(8), 1988), eight bytes per step with eight tables
//! ("slicing-by-8", Kounavis and Berry, Intel, 2005), all built at compile time from the
//! bitwise definition: one step has eight independent look-ups instead of a chain of eight.

// Every index below is a byte (or a counter below 256) into a 256-entry table.
#![allow(clippy::indexing_slicing)]

/// Reflected polynomial (x^16 + x^12 + x^5 + 1, 0x1021, bit-reversed).
const POLY: u16 = 0x8408;

/// `TABLES[0][b]`: the register after shifting the byte `b` through eight rounds of the bitwise
/// algorithm from zero. `TABLES[k][b]`: the same followed by `k` zero bytes, so that a byte `k`
/// places before the end of an 8-byte block can be looked up directly.
const TABLES: [[u16; 256]; 8] = {
    let mut t = [[0u16; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u16;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { (c >> 1) ^ POLY } else { c >> 1 };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    let mut k = 1;
    while k < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[k - 1][i];
            t[k][i] = (prev >> 8) ^ t[0][(prev & 0xFF) as usize];
            i += 1;
        }
        k += 1;
    }
    t
};

/// Initial value of the register.
pub const INIT: u16 = 0xFFFF;

/// Feeds one byte into the register.
#[inline]
fn step(crc: u16, b: u8) -> u16 {
    (crc >> 8) ^ TABLES[0][((crc as u8) ^ b) as usize]
}

/// Feeds `data` into the register `crc`.
#[inline]
pub fn accumulate(mut crc: u16, data: &[u8]) -> u16 {
    let mut blocks = data.chunks_exact(8);
    for b in &mut blocks {
        let &[b0, b1, b2, b3, b4, b5, b6, b7] = b else {
            break; // chunks_exact: always 8
        };
        // The register (16 bits) meets the first two bytes; the other six only shift it out.
        let x0 = (crc as u8) ^ b0;
        let x1 = ((crc >> 8) as u8) ^ b1;
        crc = TABLES[7][x0 as usize]
            ^ TABLES[6][x1 as usize]
            ^ TABLES[5][b2 as usize]
            ^ TABLES[4][b3 as usize]
            ^ TABLES[3][b4 as usize]
            ^ TABLES[2][b5 as usize]
            ^ TABLES[1][b6 as usize]
            ^ TABLES[0][b7 as usize];
    }
    for &b in blocks.remainder() {
        crc = step(crc, b);
    }
    crc
}

/// The checksum of a MAVLink frame: `data` is the frame from the byte after the magic to the end
/// of the payload, `extra` the message's CRC_EXTRA seed byte (same as `mavlink::calculate_crc`).
#[inline]
pub fn frame_crc(data: &[u8], extra: u8) -> u16 {
    step(accumulate(INIT, data), extra)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// MAVLink's `crc_accumulate` from `checksum.h`, transcribed: the independent reference.
    fn accumulate_ref(crc: u16, b: u8) -> u16 {
        let mut tmp = b ^ (crc & 0xFF) as u8;
        tmp ^= tmp << 4;
        let tmp = tmp as u16;
        (crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)
    }

    #[test]
    fn check_value_of_123456789() {
        assert_eq!(accumulate(INIT, b"123456789"), 0x6F91);
        assert_eq!(
            b"123456789".iter().fold(INIT, |c, &b| accumulate_ref(c, b)),
            0x6F91
        );
    }

    #[test]
    fn empty_input_leaves_the_register() {
        assert_eq!(accumulate(INIT, &[]), INIT);
        assert_eq!(accumulate(0x1234, &[]), 0x1234);
    }

    proptest! {
        #[test]
        fn equals_mavlinks_own(data in proptest::collection::vec(any::<u8>(), 0..300), extra: u8) {
            prop_assert_eq!(frame_crc(&data, extra), mavlink::calculate_crc(&data, extra));
            let r = data.iter().chain([extra].iter()).fold(INIT, |c, &b| accumulate_ref(c, b));
            prop_assert_eq!(frame_crc(&data, extra), r);
        }
    }
}
