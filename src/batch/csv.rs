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

impl BaseRow {
    /// The values in [`BASE_COLUMNS`]' order.
    pub fn values(&self) -> [f64; BASE_COLUMNS.len()] {
        let [p, pr, v, vr, u] = [
            &self.pos_ned_m,
            &self.pos_ref_ned_m,
            &self.vel_ned_mps,
            &self.vel_ref_ned_mps,
            &self.u_n_ned_mps2,
        ];
        [
            self.t_s, p.x, p.y, p.z, pr.x, pr.y, pr.z, v.x, v.y, v.z, vr.x, vr.y, vr.z, u.x, u.y,
            u.z,
        ]
    }

    /// The row whose [`BaseRow::values`] are `v`.
    fn from_values(v: &[f64; BASE_COLUMNS.len()]) -> Self {
        let v3 = |j: usize| Vector3::new(v[j], v[j + 1], v[j + 2]);
        Self {
            t_s: v[0],
            pos_ned_m: v3(1),
            pos_ref_ned_m: v3(4),
            vel_ned_mps: v3(7),
            vel_ref_ned_mps: v3(10),
            u_n_ned_mps2: v3(13),
        }
    }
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

    fn row_cells<'a>(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        n_text: usize,
        cells: impl Iterator<Item = Cell<'a>> + Clone,
    ) -> io::Result<()> {
        check_row(self.extra, self.text, extra.len(), n_text, cells.clone())?;
        let line = &mut self.line;
        line.clear();
        for (i, &v) in base.values().iter().enumerate() {
            if i > 0 {
                line.push(b',');
            }
            push_f64(line, v);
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

/// Where a batch's rows go: a [`CsvWriter`] that formats each row as it comes, or a
/// [`BackgroundCsv`] that formats them on a thread of its own. Both write the same bytes.
pub trait RowSink {
    /// One row with text-column cells that may be numbers ([`Cell`]); as many as the header has
    /// of each.
    fn row_with_cells(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        cells: &[Cell<'_>],
    ) -> io::Result<()>;
}

impl<W: Write> RowSink for CsvWriter<W> {
    fn row_with_cells(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        cells: &[Cell<'_>],
    ) -> io::Result<()> {
        self.row_cells(base, extra, cells.len(), cells.iter().copied())
    }
}

/// Rows handed to the writer thread at a time: a hand-over (and the writer's wake-up) per
/// `CHUNK_ROWS` rows, not per row.
const CHUNK_ROWS: usize = 256;
/// Chunks in circulation: one filled by the caller while the writer formats the others. All are
/// made up front and recycled, so rows allocate nothing.
const CHUNKS: usize = 3;
/// Bytes of text cells reserved per row (mode names are under 20 bytes, three cells a row).
const CHUNK_TEXT_PER_ROW: usize = 96;

/// A text cell in a [`Chunk`]: its bytes' range in `Chunk::text`.
#[derive(Clone, Copy, Debug)]
enum ChunkCell {
    Num(f64),
    Text { start: usize, end: usize },
}

/// Rows copied for the writer thread: every row's base columns and extras in `nums`
/// (`BASE_COLUMNS.len() + extra` values each), its cells in `cells`, their text in `text`.
#[derive(Debug, Default)]
struct Chunk {
    nums: Vec<f64>,
    cells: Vec<ChunkCell>,
    text: Vec<u8>,
    rows: usize,
}

impl Chunk {
    fn with_capacity(per_row_nums: usize, per_row_cells: usize) -> Self {
        Self {
            nums: Vec::with_capacity(CHUNK_ROWS * per_row_nums),
            cells: Vec::with_capacity(CHUNK_ROWS * per_row_cells),
            text: Vec::with_capacity(CHUNK_ROWS * CHUNK_TEXT_PER_ROW),
            rows: 0,
        }
    }

    fn clear(&mut self) {
        self.nums.clear();
        self.cells.clear();
        self.text.clear();
        self.rows = 0;
    }

    /// Formats the rows with `w`, in order.
    fn write_to<W: Write>(&self, w: &mut CsvWriter<W>) -> io::Result<()> {
        let per_row = BASE_COLUMNS.len() + w.extra;
        let n_text = w.text;
        for i in 0..self.rows {
            let nums = self
                .nums
                .get(i * per_row..(i + 1) * per_row)
                .ok_or_else(|| io::Error::other("csv chunk: row values missing"))?;
            let (b, extra) = nums.split_at(BASE_COLUMNS.len());
            let b: &[f64; BASE_COLUMNS.len()] = b
                .try_into()
                .map_err(|_| io::Error::other("csv chunk: row values missing"))?;
            let base = BaseRow::from_values(b);
            let cells = self
                .cells
                .get(i * n_text..(i + 1) * n_text)
                .ok_or_else(|| io::Error::other("csv chunk: row cells missing"))?;
            let cell = |c: &ChunkCell| match *c {
                ChunkCell::Num(v) => Cell::Num(v),
                ChunkCell::Text { start, end } => Cell::Text(
                    self.text
                        .get(start..end)
                        .and_then(|t| std::str::from_utf8(t).ok())
                        .unwrap_or_default(),
                ),
            };
            w.row_cells(&base, extra, n_text, cells.iter().map(cell))?;
        }
        Ok(())
    }
}

/// The chunks between the caller and the writer thread: filled ones for the writer, empty ones
/// back. Both queues have room for every chunk from the start, and a mutex and a condition
/// variable do the waiting, so a hand-over never allocates (a channel's blocking receive may, the
/// first time a thread waits, which would make the count depend on timing).
struct Handoff {
    state: std::sync::Mutex<HandoffState>,
    changed: std::sync::Condvar,
}

struct HandoffState {
    full: std::collections::VecDeque<Chunk>,
    empty: std::collections::VecDeque<Chunk>,
    /// The caller has handed over its last chunk.
    closed: bool,
    /// The writer has stopped: at the end, or on an error (which its join returns).
    stopped: bool,
}

impl Handoff {
    fn lock(&self) -> std::sync::MutexGuard<'_, HandoffState> {
        // A panic while holding the lock leaves plain queues behind: still usable.
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn wait<'a>(
        &self,
        guard: std::sync::MutexGuard<'a, HandoffState>,
    ) -> std::sync::MutexGuard<'a, HandoffState> {
        self.changed
            .wait(guard)
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The writer thread: formats every chunk handed over, in order, until the caller closes.
    fn serve<W: Write>(&self, w: &mut CsvWriter<W>) -> io::Result<()> {
        loop {
            let mut st = self.lock();
            while st.full.is_empty() && !st.closed {
                st = self.wait(st);
            }
            let Some(mut chunk) = st.full.pop_front() else {
                return Ok(()); // closed, and nothing left
            };
            drop(st);
            chunk.write_to(w)?;
            chunk.clear();
            self.lock().empty.push_back(chunk);
            self.changed.notify_all();
        }
    }

    fn stop(&self) {
        self.lock().stopped = true;
        self.changed.notify_all();
    }
}

/// A [`CsvWriter`] whose formatting and writes run on a thread of their own, as PX4's logger
/// runs in a task of its own: a row is checked and copied (about 50 values) into a chunk, and
/// full chunks go to the thread, which formats them with the same [`CsvWriter`], so the file is
/// byte for byte the one the writer would have written in place. A write error ends the thread;
/// the next row (or [`BackgroundCsv::finish`]) returns it.
pub struct BackgroundCsv<W: Write + Send + 'static> {
    extra: usize,
    text: usize,
    chunk: Chunk,
    handoff: std::sync::Arc<Handoff>,
    thread: Option<std::thread::JoinHandle<io::Result<CsvWriter<W>>>>,
}

impl<W: Write + Send + 'static> BackgroundCsv<W> {
    /// Moves `w` (its header already written) to a writer thread.
    pub fn spawn(mut w: CsvWriter<W>) -> io::Result<Self> {
        let (extra, text) = (w.extra, w.text);
        let per_row_nums = BASE_COLUMNS.len() + extra;
        let mut empty = std::collections::VecDeque::with_capacity(CHUNKS);
        for _ in 1..CHUNKS {
            empty.push_back(Chunk::with_capacity(per_row_nums, text));
        }
        let handoff = std::sync::Arc::new(Handoff {
            state: std::sync::Mutex::new(HandoffState {
                full: std::collections::VecDeque::with_capacity(CHUNKS),
                empty,
                closed: false,
                stopped: false,
            }),
            changed: std::sync::Condvar::new(),
        });
        let theirs = std::sync::Arc::clone(&handoff);
        let thread = std::thread::Builder::new()
            .name("csv-writer".into())
            .spawn(move || {
                let served = theirs.serve(&mut w).and_then(|()| w.out.flush());
                theirs.stop();
                served.map(|()| w)
            })?;
        Ok(Self {
            extra,
            text,
            chunk: Chunk::with_capacity(per_row_nums, text),
            handoff,
            thread: Some(thread),
        })
    }

    /// Closes the hand-over and waits for the thread: the writer, or the error it stopped on.
    fn join(&mut self) -> io::Result<CsvWriter<W>> {
        self.handoff.lock().closed = true;
        self.handoff.changed.notify_all();
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(io::Error::other("csv writer thread panicked")),
            None => Err(io::Error::other("csv writer thread stopped")),
        }
    }

    /// The writer thread's error once it has stopped (it stops early only on one).
    fn stopped(&mut self) -> io::Error {
        match self.join() {
            Err(e) => e,
            Ok(_) => io::Error::other("csv writer thread stopped"),
        }
    }

    /// Hands the full chunk over and takes an empty one, waiting for the writer if it has none.
    fn hand_over(&mut self) -> io::Result<()> {
        let h = std::sync::Arc::clone(&self.handoff);
        let mut st = h.lock();
        while st.empty.is_empty() && !st.stopped {
            st = h.wait(st);
        }
        let next = if st.stopped {
            None
        } else {
            st.empty.pop_front()
        };
        let Some(next) = next else {
            drop(st);
            return Err(self.stopped());
        };
        let full = std::mem::replace(&mut self.chunk, next);
        st.full.push_back(full);
        drop(st);
        h.changed.notify_all();
        Ok(())
    }

    /// Writes the rows still held, waits for the thread and returns the writer's output,
    /// flushed.
    pub fn finish(mut self) -> io::Result<W> {
        if self.chunk.rows > 0 {
            let last = std::mem::take(&mut self.chunk);
            self.handoff.lock().full.push_back(last);
        }
        self.join().map(|w| w.out)
    }
}

impl<W: Write + Send + 'static> RowSink for BackgroundCsv<W> {
    fn row_with_cells(
        &mut self,
        base: &BaseRow,
        extra: &[f64],
        cells: &[Cell<'_>],
    ) -> io::Result<()> {
        check_row(
            self.extra,
            self.text,
            extra.len(),
            cells.len(),
            cells.iter().copied(),
        )?;
        let c = &mut self.chunk;
        c.nums.extend_from_slice(&base.values());
        c.nums.extend_from_slice(extra);
        for cell in cells {
            c.cells.push(match *cell {
                Cell::Num(v) => ChunkCell::Num(v),
                Cell::Text(t) => {
                    let start = c.text.len();
                    c.text.extend_from_slice(t.as_bytes());
                    ChunkCell::Text {
                        start,
                        end: c.text.len(),
                    }
                }
            });
        }
        c.rows += 1;
        if c.rows >= CHUNK_ROWS {
            self.hand_over()?;
        }
        Ok(())
    }
}

impl<W: Write + Send + 'static> Drop for BackgroundCsv<W> {
    fn drop(&mut self) {
        // Dropped without finish (the run stopped on an error): let the thread end.
        if self.thread.is_some() {
            let _ = self.join();
        }
    }
}

/// The checks of a row against the header: counts, and text that would need quoting.
fn check_row<'a>(
    want_extra: usize,
    want_text: usize,
    n_extra: usize,
    n_text: usize,
    mut cells: impl Iterator<Item = Cell<'a>>,
) -> io::Result<()> {
    if n_extra != want_extra || n_text != want_text {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "csv row has {n_extra} extra values and {n_text} text cells, header has \
                 {want_extra} and {want_text}"
            ),
        ));
    }
    let needs_quoting = |c: &Cell<'_>| match c {
        Cell::Text(t) => t.contains([',', '"', '\n', '\r']),
        Cell::Num(_) => false,
    };
    if let Some(Cell::Text(bad)) = cells.find(needs_quoting) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("csv text cell {bad:?} needs quoting"),
        ));
    }
    Ok(())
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

    /// Row `i` of the background-writer tests: every column different, text and number cells.
    fn nth_row(i: usize) -> (BaseRow, [f64; 2], [Cell<'static>; 3]) {
        let x = i as f64;
        let v = |k: f64| Vector3::new(x * 0.1 + k, -x / 3.0 - k, x.sqrt() + k);
        let base = BaseRow {
            t_s: x * 0.004,
            pos_ned_m: v(1.0),
            pos_ref_ned_m: v(2.0),
            vel_ned_mps: v(3.0),
            vel_ref_ned_mps: v(4.0),
            u_n_ned_mps2: v(5.0),
        };
        let mode = ["MANUAL", "AUTO.MISSION", "", "OFFBOARD"][i % 4];
        (
            base,
            [x.sin(), 1e-9 * x],
            [Cell::Text(mode), Cell::Num(x - 7.0), Cell::Text("1")],
        )
    }

    #[test]
    fn background_writer_writes_the_bytes_the_writer_writes() {
        // Several chunks' worth, the last one partial, and an empty run.
        for rows in [
            0,
            1,
            CHUNK_ROWS - 1,
            CHUNK_ROWS,
            CHUNKS * CHUNK_ROWS * 3 + 17,
        ] {
            let header = |out| CsvWriter::with_text(out, &["a", "b"], &["mode", "n", "g"]);
            let mut inline = header(Vec::new()).unwrap();
            let mut bg = BackgroundCsv::spawn(header(Vec::new()).unwrap()).unwrap();
            for i in 0..rows {
                let (base, extra, cells) = nth_row(i);
                RowSink::row_with_cells(&mut inline, &base, &extra, &cells).unwrap();
                bg.row_with_cells(&base, &extra, &cells).unwrap();
            }
            let (a, b) = (inline.finish().unwrap(), bg.finish().unwrap());
            assert_eq!(a.iter().filter(|&&c| c == b'\n').count(), rows + 1);
            assert!(a == b, "{rows} rows: the background writer's bytes differ");
        }
    }

    #[test]
    fn background_writer_refuses_a_bad_row_and_writes_the_good_ones() {
        let w = CsvWriter::with_text(Vec::new(), &["a", "b"], &["mode", "n", "g"]).unwrap();
        let mut bg = BackgroundCsv::spawn(w).unwrap();
        let (base, extra, cells) = nth_row(3);
        bg.row_with_cells(&base, &extra, &cells).unwrap();
        let e = bg.row_with_cells(&base, &extra[..1], &cells).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        let quoted = [Cell::Text("a,b"), Cell::Num(1.0), Cell::Text("1")];
        let e = bg.row_with_cells(&base, &extra, &quoted).unwrap_err();
        assert!(e.to_string().contains("needs quoting"), "{e}");
        bg.row_with_cells(&base, &extra, &cells).unwrap();
        let text = String::from_utf8(bg.finish().unwrap()).unwrap();
        assert_eq!(text.lines().count(), 3, "{text}");
    }

    /// Accepts `left` bytes, then fails every write.
    #[derive(Debug)]
    struct FailAfter {
        left: usize,
    }

    impl Write for FailAfter {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if buf.len() > self.left {
                return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
            }
            self.left -= buf.len();
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn background_writer_reports_the_write_error() {
        // Fails within the first chunk: a later row or finish reports it, whichever comes first.
        let w = CsvWriter::with_text(FailAfter { left: 2000 }, &["a", "b"], &["mode", "n", "g"])
            .unwrap();
        let mut bg = BackgroundCsv::spawn(w).unwrap();
        let mut err = None;
        for i in 0..CHUNK_ROWS * (CHUNKS + 2) {
            let (base, extra, cells) = nth_row(i);
            if let Err(e) = bg.row_with_cells(&base, &extra, &cells) {
                err = Some(e);
                break;
            }
        }
        let e = match err {
            Some(e) => e,
            None => bg.finish().expect_err("the write error"),
        };
        assert_eq!(e.kind(), io::ErrorKind::StorageFull, "{e}");
        // Failing only at the end (in the last, partial chunk): finish reports it.
        let w = CsvWriter::with_text(FailAfter { left: 100 }, &["a", "b"], &["mode", "n", "g"])
            .unwrap();
        let mut bg = BackgroundCsv::spawn(w).unwrap();
        let (base, extra, cells) = nth_row(5);
        bg.row_with_cells(&base, &extra, &cells).unwrap();
        assert_eq!(bg.finish().unwrap_err().kind(), io::ErrorKind::StorageFull);
    }
}
