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

/// Writes the header on creation, then rows of the base columns plus `extra` values (and
/// `text` cells, when the header has text columns).
pub struct CsvWriter<W: Write> {
    out: W,
    extra: usize,
    text: usize,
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
        if extra.len() != self.extra || text.len() != self.text {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "csv row has {} extra values and {} text cells, header has {} and {}",
                    extra.len(),
                    text.len(),
                    self.extra,
                    self.text
                ),
            ));
        }
        if let Some(bad) = text.iter().find(|c| c.contains([',', '"', '\n', '\r'])) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("csv text cell {bad:?} needs quoting"),
            ));
        }
        write!(self.out, "{}", base.t_s)?;
        for v in [
            &base.pos_ned_m,
            &base.pos_ref_ned_m,
            &base.vel_ned_mps,
            &base.vel_ref_ned_mps,
            &base.u_n_ned_mps2,
        ] {
            write!(self.out, ",{},{},{}", v[0], v[1], v[2])?;
        }
        for v in extra {
            write!(self.out, ",{v}")?;
        }
        for c in text {
            write!(self.out, ",{c}")?;
        }
        self.out.write_all(b"\n")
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
