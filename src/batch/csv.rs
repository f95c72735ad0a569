//! The batch CSV: fixed leading columns shared by every batch, then per-run numeric extras,
//! then (optionally) text columns such as the aircraft's `mode`.

use std::io::{self, Write};

use nalgebra::Vector3;

/// The fixed leading columns (seconds; NED metres; m/s; m/s^2). Never rename these.
pub const BASE_COLUMNS: [&str; 16] = [
    "t", "pn", "pe", "pd", "pn_ref", "pe_ref", "pd_ref", "vn", "ve", "vd", "vn_ref", "ve_ref",
    "vd_ref", "un_n", "un_e", "un_d",
];

/// The values of the fixed columns for one row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseRow {
    /// Time [s].
    pub t_s: f64,
    /// Position NED [m].
    pub pos_ned_m: Vector3<f64>,
    /// Reference position NED [m].
    pub pos_ref_ned_m: Vector3<f64>,
    /// Velocity NED [m/s].
    pub vel_ned_mps: Vector3<f64>,
    /// Reference velocity NED [m/s].
    pub vel_ref_ned_mps: Vector3<f64>,
    /// Nominal command `u_n` NED [m/s^2] (as limited by the law).
    pub u_n_ned_mps2: Vector3<f64>,
}

/// A cell of the text columns: text as given, or a number printed like the numeric columns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell<'a> {
    /// Written as given (no commas, quotes or newlines).
    Text(&'a str),
    /// Written as [`push_f64`] prints it.
    Num(f64),
}

/// The shortest round-trip digits of `v` may be a tie between two candidates (`v` exactly
/// halfway between two 17-digit decimals), where `ryu` rounds half to even and `core::fmt`
/// half up (152421367830035.625: `...35.62` against `...35.63`). A tie needs `v`'s exact
/// decimal expansion to have 17 or 18 significant digits: with `v = m 2^-k`, `m` odd, that is
/// `m 5^k < 10^18`, so only a short binary mantissa with few fractional bits can tie (and an
/// integer from 2^53 on); computed flight quantities have neither. Conservative: true for
/// every `m 5^k` below 10^19.
fn may_tie(v: f64) -> bool {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    if biased == 0 && frac == 0 {
        return false; // zero
    }
    let (m, e) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), biased - 1075)
    };
    let tz = m.trailing_zeros();
    let (m, e) = (m >> tz, e + i64::from(tz));
    if e >= 0 {
        // An integer: below 2^53 it has at most 16 digits and prints exactly.
        return v.abs() >= 9_007_199_254_740_992.0;
    }
    // log2(m 5^k) >= bits(m) - 1 + k log2(5); 10^19 = 2^63.12.
    let bits_m = f64::from(64 - m.leading_zeros());
    const LOG2_5: f64 = 2.321_928_094_887_362;
    bits_m - 1.0 + (-e) as f64 * LOG2_5 < 63.2
}

/// Magnitudes that `ryu` surely prints without an exponent: it does for shortest digits
/// `d_1.d_2... 10^(kk-1)` with `-5 < kk <= 16`, i.e. from 1e-5 (a value just below may round
/// up to it, hence the margin) to below 1e16.
const PLAIN_MIN: f64 = 1.1e-5;
const PLAIN_MAX: f64 = 9e15;

/// Appends `v` exactly as `format!("{v}")` prints it (Rust's `Display` for f64: the shortest
/// digits that read back as `v`, never an exponent; `NaN`, `inf`, `-inf`, `-0`), built from
/// the digits of `ryu` (the same shortest round-trip digits, found about four times faster
/// than `core::fmt` finds them; `ryu` itself prints `1.0` and `1e-7` where `Display` prints
/// `1` and `0.0000001`). A value whose digits may be a tie ([`may_tie`]) goes through
/// `core::fmt`.
pub fn push_f64(out: &mut Vec<u8>, v: f64) {
    if v.is_finite() && may_tie(v) {
        // Writing to a Vec cannot fail.
        let _ = write!(out, "{v}");
        return;
    }
    if !v.is_finite() {
        out.extend_from_slice(if v.is_nan() {
            b"NaN"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(v).as_bytes();
    let a = v.abs();
    if (PLAIN_MIN..PLAIN_MAX).contains(&a) {
        // ryu's plain form (its decimal exponent k of the shortest digits has -5 < k <= 16):
        // `Display`'s but for the `.0` of an integral value.
        out.extend_from_slice(text.strip_suffix(b".0").unwrap_or(text));
        return;
    }
    let digits_and_exp = match text.split_first() {
        Some((b'-', rest)) => {
            out.push(b'-');
            rest
        }
        _ => text,
    };
    let Some(e) = digits_and_exp.iter().position(|&c| c == b'e') else {
        // ryu's plain form is `Display`'s but for the `.0` of an integral value.
        out.extend_from_slice(digits_and_exp.strip_suffix(b".0").unwrap_or(digits_and_exp));
        return;
    };
    // `d[.ddd]e[-]N`: the digits, the decimal point after the first times 10^N.
    let (mantissa, exp) = digits_and_exp.split_at(e);
    let exp: i64 = std::str::from_utf8(exp.get(1..).unwrap_or_default())
        .ok()
        .and_then(|x| x.parse().ok())
        .unwrap_or(0);
    let mut digits = [0u8; 20];
    let mut n = 0;
    for &c in mantissa.iter().filter(|c| c.is_ascii_digit()) {
        if let Some(d) = digits.get_mut(n) {
            *d = c;
            n += 1;
        }
    }
    let digits = digits.get(..n).unwrap_or_default();
    let point = 1 + exp; // digits before the decimal point
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-point) as usize, b'0');
        out.extend_from_slice(digits);
    } else if point as usize >= digits.len() {
        out.extend_from_slice(digits);
        out.resize(out.len() + (point as usize - digits.len()), b'0');
    } else {
        let (int, frac) = digits.split_at(point as usize);
        out.extend_from_slice(int);
        out.push(b'.');
        out.extend_from_slice(frac);
    }
}

/// Writes the header on creation, then rows of the base columns plus `extra` values (and
/// `text` cells, when the header has text columns). Each row is built in one reused buffer and
/// written with one call.
pub struct CsvWriter<W: Write> {
    out: W,
    extra: usize,
    text: usize,
    line: Vec<u8>,
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header: [`BASE_COLUMNS`] then `extra_columns`.
    pub fn new(out: W, extra_columns: &[&str]) -> io::Result<Self> {
        Self::with_text(out, extra_columns, &[])
    }

    /// Writes the header: [`BASE_COLUMNS`], `extra_columns` (numbers), then `text_columns`
    /// (cells written as given: no commas, quotes or newlines in them).
    pub fn with_text(
        mut out: W,
        extra_columns: &[&str],
        text_columns: &[&str],
    ) -> io::Result<Self> {
        let mut first = true;
        for name in BASE_COLUMNS.iter().chain(extra_columns).chain(text_columns) {
            if !first {
                out.write_all(b",")?;
            }
            out.write_all(name.as_bytes())?;
            first = false;
        }
        out.write_all(b"\n")?;
        Ok(Self {
            out,
            extra: extra_columns.len(),
            text: text_columns.len(),
            line: Vec::with_capacity(1024),
        })
    }

    /// One row; `extra` must have as many values as the header's extra columns (and the header
    /// must have no text columns).
    pub fn row(&mut self, base: &BaseRow, extra: &[f64]) -> io::Result<()> {
        self.row_with_text(base, extra, &[])
    }

    /// One row with text cells; as many as the header has of each.
    pub fn row_with_text(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        text: &[&str],
    ) -> io::Result<()> {
        self.row_cells(base, extra, text.len(), text.iter().map(|&t| Cell::Text(t)))
    }

    /// One row with text-column cells that may be numbers ([`Cell`]); as many as the header
    /// has of each.
    pub fn row_with_cells(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        cells: &[Cell<'_>],
    ) -> io::Result<()> {
        self.row_cells(base, extra, cells.len(), cells.iter().copied())
    }

    fn row_cells<'a>(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        n_text: usize,
        cells: impl Iterator<Item = Cell<'a>> + Clone,
    ) -> io::Result<()> {
        if extra.len() != self.extra || n_text != self.text {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "csv row has {} extra values and {} text cells, header has {} and {}",
                    extra.len(),
                    n_text,
                    self.extra,
                    self.text
                ),
            ));
        }
        let needs_quoting = |c: &Cell<'_>| match c {
            Cell::Text(t) => t.contains([',', '"', '\n', '\r']),
            Cell::Num(_) => false,
        };
        if let Some(Cell::Text(bad)) = cells.clone().find(needs_quoting) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("csv text cell {bad:?} needs quoting"),
            ));
        }
        let line = &mut self.line;
        line.clear();
        push_f64(line, base.t_s);
        for v in [
            &base.pos_ned_m,
            &base.pos_ref_ned_m,
            &base.vel_ned_mps,
            &base.vel_ref_ned_mps,
            &base.u_n_ned_mps2,
        ] {
            for x in v.iter() {
                line.push(b',');
                push_f64(line, *x);
            }
        }
        for &v in extra {
            line.push(b',');
            push_f64(line, v);
        }
        for c in cells {
            line.push(b',');
            match c {
                Cell::Text(t) => line.extend_from_slice(t.as_bytes()),
                Cell::Num(v) => push_f64(line, v),
            }
        }
        line.push(b'\n');
        self.out.write_all(line)
    }

    /// Flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn shown(v: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn floats_print_as_display_does() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            0.1,
            0.30000000000000004,
            1e-7,
            -1.5e-5,
            1e-5,
            123456.789,
            1e15,
            1e16,
            1.2345e22,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            std::f64::consts::PI,
        ] {
            assert_eq!(shown(v), format!("{v}"), "{v:e}");
        }
    }

    #[test]
    fn floats_at_the_plain_forms_edges_print_as_display_does() {
        // ryu switches to its exponent form at 1e-5 and 1e16; the fast path's bounds sit
        // inside: every value within a few thousand ulps of either edge, and of the bounds.
        for edge in [1e-5, PLAIN_MIN, PLAIN_MAX, 1e16, 1e-4, 1e15] {
            for sign in [1.0, -1.0] {
                let mut v = f64::from_bits(edge.to_bits() - 2000) * sign;
                for _ in 0..4000 {
                    assert_eq!(shown(v), format!("{v}"), "{v:e}");
                    v = if sign > 0.0 {
                        v.next_up()
                    } else {
                        v.next_down()
                    };
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn any_float_prints_as_display_does(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assert_eq!(shown(v), format!("{v}"));
        }

        #[test]
        fn short_mantissas_print_as_display_does(
            m in 1u64..1u64 << 53,
            shift in 0u32..53,
            e in -80i32..80,
            neg in any::<bool>(),
        ) {
            // Few significant bits, few fractional bits: where the ties are.
            let v = ((m >> shift).max(1) as f64) * 2f64.powi(e) * if neg { -1.0 } else { 1.0 };
            prop_assert_eq!(shown(v), format!("{v}"));
        }

        #[test]
        fn flight_sized_floats_print_as_display_does(v in -1e5f64..1e5) {
            prop_assert_eq!(shown(v), format!("{v}"));
        }
    }

    #[test]
    fn number_cells_print_like_the_numeric_columns() {
        let mut w = CsvWriter::with_text(Vec::new(), &[], &["mode", "seq", "brake"]).unwrap();
        let v = Vector3::zeros();
        let row = BaseRow {
            t_s: 0.004,
            pos_ned_m: v,
            pos_ref_ned_m: v,
            vel_ned_mps: v,
            vel_ref_ned_mps: v,
            u_n_ned_mps2: v,
        };
        w.row_with_cells(
            &row,
            &[],
            &[Cell::Text("LAND"), Cell::Num(-1.0), Cell::Num(0.25)],
        )
        .unwrap();
        assert!(w
            .row_with_cells(
                &row,
                &[],
                &[Cell::Text("a,b"), Cell::Num(1.0), Cell::Num(0.0)]
            )
            .is_err());
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[1], "0.004,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,LAND,-1,0.25");
        assert_eq!(lines.len(), 2);
    }

    #[test]
    fn header_and_row() {
        let mut w = CsvWriter::new(Vec::new(), &["s_n"]).unwrap();
        let v = Vector3::new(1.0, 2.0, 3.0);
        let row = BaseRow {
            t_s: 0.5,
            pos_ned_m: v,
            pos_ref_ned_m: v,
            vel_ned_mps: v,
            vel_ref_ned_mps: v,
            u_n_ned_mps2: v,
        };
        w.row(&row, &[9.0]).unwrap();
        assert!(w.row(&row, &[]).is_err());
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next().unwrap(),
            "t,pn,pe,pd,pn_ref,pe_ref,pd_ref,vn,ve,vd,vn_ref,ve_ref,vd_ref,un_n,un_e,un_d,s_n"
        );
        assert_eq!(lines.next().unwrap(), "0.5,1,2,3,1,2,3,1,2,3,1,2,3,1,2,3,9");
    }

    #[test]
    fn text_columns_come_last() {
        let mut w = CsvWriter::with_text(Vec::new(), &["x"], &["mode", "seq"]).unwrap();
        let v = Vector3::zeros();
        let row = BaseRow {
            t_s: 0.0,
            pos_ned_m: v,
            pos_ref_ned_m: v,
            vel_ned_mps: v,
            vel_ref_ned_mps: v,
            u_n_ned_mps2: v,
        };
        w.row_with_text(&row, &[1.0], &["AUTO.MISSION", "3"])
            .unwrap();
        assert!(w.row(&row, &[1.0]).is_err());
        assert!(w.row_with_text(&row, &[1.0], &["a,b", "3"]).is_err());
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].ends_with(",x,mode,seq"), "{}", lines[0]);
        assert!(lines[1].ends_with(",1,AUTO.MISSION,3"), "{}", lines[1]);
        assert_eq!(lines.len(), 2);
    }
}
