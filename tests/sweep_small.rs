//! A small sweep regenerated in process: every law on both plants, short runs. Checks the
//! summary's columns and that its values are sane (docs/REPRODUCTION.md runs the full sweeps).

use std::path::PathBuf;

use ndscd::batch::csv::BASE_COLUMNS;
use ndscd::sweep::{
    airframes, run_cases, write_summary, Perturbation, SweepConfig, SUMMARY_COLUMNS,
};

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ndscd_sweep_small_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("runs")).unwrap();
    d
}

fn read_summary(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect::<Vec<_>>())
        .collect();
    (header, rows)
}

fn col<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    &row[i]
}

fn num(header: &[String], row: &[String], name: &str) -> f64 {
    col(header, row, name).parse().unwrap()
}

/// Columns that must be finite in every non-crashed row (settle_s may be "nan": never settled).
const FINITE: [&str; 12] = [
    "rms3_m",
    "max3_m",
    "rms_pn",
    "rms_vn",
    "peak_un_n",
    "tv_un_n",
    "max_jerk",
    "sat_un_share",
    "sat_thr",
    "eps_rate_peak",
    "eta_broken_share",
    "sim_duration_s",
];

fn run(name: &str, text: &str) -> (PathBuf, Vec<String>, Vec<Vec<String>>) {
    let cfg = SweepConfig::parse(text).unwrap();
    let cases = cfg.cases().unwrap();
    let out = out_dir(name);
    let results = run_cases(&cfg, &cases, &out, cfg.log_rate_hz, 2, false).unwrap();
    assert_eq!(results.len(), cases.len());
    let summary = out.join("summary.csv");
    write_summary(&summary, &cfg, &results).unwrap();
    let (header, rows) = read_summary(&summary);
    assert_eq!(header, SUMMARY_COLUMNS.map(String::from).to_vec());
    assert_eq!(rows.len(), cases.len());
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{r:?}");
        if col(&header, r, "crashed") == "0" {
            for c in FINITE {
                let v = num(&header, r, c);
                assert!(v.is_finite() && v >= 0.0, "{c} = {v} in {r:?}");
            }
        }
        // The per-run CSV starts with the batch's fixed columns.
        let csv = out.join(col(&header, r, "csv"));
        let first = std::fs::read_to_string(&csv).unwrap();
        let head = first.lines().next().unwrap();
        assert!(head.starts_with(&BASE_COLUMNS.join(",")), "{head}");
        assert!(first.lines().count() > 10);
    }
    (out, header, rows)
}

/// The settling time and the max jerk of one run recomputed from its per-run CSV (logged at
/// the control rate), by the definitions docs/REPRODUCTION.md states, independently of
/// `src/metrics.rs`: settling = the time of the first row after the last one with
/// `|p - p_ref| >= 5 m` (the first row if none; None if the last row is outside); max jerk =
/// max over rows and axes of `|u_k - u_k-1| / dt`, with `u_-1 = 0` one period `dt` before the
/// first row (the command flown before engage).
fn from_csv(
    out: &std::path::Path,
    header: &[String],
    row: &[String],
    dt: f64,
) -> (Option<f64>, f64) {
    let text = std::fs::read_to_string(out.join(col(header, row, "csv"))).unwrap();
    let mut lines = text.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |n: &str| h.iter().position(|c| *c == n).unwrap();
    let (t, p, r, u) = (
        at("t"),
        [at("pn"), at("pe"), at("pd")],
        [at("pn_ref"), at("pe_ref"), at("pd_ref")],
        [at("un_n"), at("un_e"), at("un_d")],
    );
    let mut settle = None;
    let mut prev: Option<(f64, [f64; 3])> = None;
    let mut max_jerk = 0.0f64;
    for line in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        let ti = v[t];
        let e = (0..3)
            .map(|c| (v[p[c]] - v[r[c]]).powi(2))
            .sum::<f64>()
            .sqrt();
        if e >= 5.0 {
            settle = None;
        } else if settle.is_none() {
            settle = Some(ti);
        }
        let ui = [v[u[0]], v[u[1]], v[u[2]]];
        let (t0, u0) = prev.unwrap_or((ti - dt, [0.0; 3]));
        for c in 0..3 {
            max_jerk = max_jerk.max((ui[c] - u0[c]).abs() / (ti - t0));
        }
        prev = Some((ti, ui));
    }
    (settle, max_jerk)
}

/// Fastest possible entry into the 5 m band from the helix's start, for any law: the north
/// error is 60 m with no relative velocity, and the relative acceleration per axis is at most
/// `u_max` (4.5 m/s^2) plus the reference's centripetal 2.5 m/s^2, so covering 55 m takes at
/// least `sqrt(2 * 55 / 7)` = 3.96 s.
const FASTEST_ENTRY_S: f64 = 3.96;

fn find<'a>(header: &[String], rows: &'a [Vec<String>], law: &str) -> &'a [String] {
    rows.iter()
        .find(|r| col(header, r, "controller") == law)
        .unwrap_or_else(|| panic!("no {law} row"))
}

#[test]
fn nominal_sweep_rows_are_sane_and_bsc_converges() {
    let (out, h, rows) = run(
        "nominal",
        r#"
name = "small_nominal"
plant = "nominal"
scenarios = ["configs/scenarios/helix.toml"]
controllers = ["ndsc", "dsc", "bsc"]
tau_s = [0.05, 0.5]
duration_s = 40.0
steady_from_s = 30.0
log_rate_hz = 250.0
"#,
    );
    // NDSC and DSC at two taus, BSC once.
    assert_eq!(rows.len(), 5);
    let bsc = find(&h, &rows, "bsc");
    // Every row's settling time and max jerk are what its own CSV says (at the control rate,
    // so exactly), and no law enters the band faster than physics allows.
    for r in &rows {
        let (settle, jerk) = from_csv(&out, &h, r, 0.004);
        let s = settle.expect("every law settles within 40 s on the nominal plant");
        assert_eq!(num(&h, r, "settle_s"), s, "{r:?}");
        assert!(s > FASTEST_ENTRY_S, "{s}");
        assert!(
            (num(&h, r, "max_jerk") - jerk).abs() <= 1e-9 * jerk,
            "{r:?}"
        );
    }
    // BSC's first command is at the 4.5 m/s^2 limit of the north axis (the 60 m offset
    // saturates it, see below), a step from the zero flown before engage: u_max / dt.
    assert!((num(&h, bsc, "max_jerk") - 4.5 / 0.004).abs() < 1e-6);
    let rms = num(&h, bsc, "rms3_m");
    assert!(rms > 0.0 && rms < 0.01, "{rms}");
    assert_eq!(col(&h, bsc, "success"), "1");
    // Every law saturates u_n at the start (60 m offset): peak = the 4.5 m/s^2 limit.
    for r in &rows {
        assert!((num(&h, r, "peak_un_n") - 4.5).abs() < 1e-9, "{r:?}");
        let rms = num(&h, r, "rms3_m");
        assert!(rms > 0.0 && rms < 1.0, "{rms}");
        assert_eq!(col(&h, r, "crashed"), "0");
    }
    // NDSC breaks Assumption 1 at engage (docs/CONTROL_LAWS.md: 588 m/s^2 at tau 0.05); BSC
    // has no filter.
    let ndsc = find(&h, &rows, "ndsc");
    assert!(num(&h, ndsc, "eps_rate_peak") > 100.0);
    assert_eq!(num(&h, bsc, "eps_rate_peak"), 0.0);
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn aircraft_sweep_rows_are_sane() {
    let (out, h, rows) = run(
        "aircraft",
        r#"
name = "small_aircraft"
plant = "aircraft"
scenarios = ["configs/scenarios/helix.toml"]
controllers = ["ndsc", "dsc", "bsc"]
duration_s = 30.0
steady_from_s = 20.0
log_rate_hz = 250.0
"#,
    );
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert_eq!(col(&h, r, "crashed"), "0");
        assert_eq!(col(&h, r, "mapping"), "coordinated");
        assert_eq!(col(&h, r, "turbulence"), "none");
        let rms = num(&h, r, "rms3_m");
        // DSC/BSC are still overshooting at 30 s (docs/CASCADE.md: captured near 60 s).
        assert!(rms > 0.0 && rms < 200.0, "{rms}");
        assert!((num(&h, r, "sim_duration_s") - 30.0).abs() < 1e-6);
    }
    // NDSC's settling time is what its CSV says, and no faster than physics allows; DSC and
    // BSC are still outside the band at 30 s (their capture is after ~60 s: nan).
    let ndsc = find(&h, &rows, "ndsc");
    for r in &rows {
        let (settle, jerk) = from_csv(&out, &h, r, 0.004);
        let s = num(&h, r, "settle_s");
        match settle {
            Some(t) => assert_eq!(s, t, "{r:?}"),
            None => assert!(s.is_nan(), "{r:?}"),
        }
        assert!(
            (num(&h, r, "max_jerk") - jerk).abs() <= 1e-9 * jerk,
            "{r:?}"
        );
    }
    let settle = num(&h, ndsc, "settle_s");
    assert!(settle > FASTEST_ENTRY_S && settle < 30.0, "{settle}");
    assert!(num(&h, ndsc, "rms3_m") < 1.0);
    assert_eq!(col(&h, ndsc, "success"), "1");
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn monte_carlo_perturbs_the_simulator_only_and_is_reproducible() {
    let text = r#"
name = "small_mc"
plant = "aircraft"
scenarios = ["configs/scenarios/helix.toml"]
controllers = ["ndsc"]
turbulence = ["light"]
duration_s = 15.0
steady_from_s = 12.0
log_rate_hz = 5.0
[monte_carlo]
samples = 2
seed = 3
mass = 0.2
inertia = 0.2
aero = 0.2
wind_max_mps = 10.0
"#;
    let (out, h, rows) = run("mc", text);
    let (out2, _, rows2) = run("mc2", text);
    assert_eq!(rows.len(), 2);
    for (a, b) in rows.iter().zip(&rows2) {
        for c in ["rms3_m", "max3_m", "mass_f", "wind_n", "seed"] {
            assert_eq!(col(&h, a, c), col(&h, b, c), "{c} not reproducible");
        }
        let m = num(&h, a, "mass_f");
        assert!((0.8..1.2).contains(&m) && m != 1.0, "{m}");
        assert_eq!(col(&h, a, "turbulence"), "light");
    }
    assert_ne!(col(&h, &rows[0], "mass_f"), col(&h, &rows[1], "mass_f"));
    assert_eq!(col(&h, &rows[0], "seed"), "3");
    assert_eq!(col(&h, &rows[1], "seed"), "4");
    // The simulator only: each row's draw scales the airframe the simulator flies, and the
    // controller's nominal model is the file's airframe, unscaled.
    let cfg = SweepConfig::parse(text).unwrap();
    let mc = cfg.monte_carlo.as_ref().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let file = ndsc_sim::Airframe::load(&root.join("configs/airframes/cessna182.toml")).unwrap();
    for (i, r) in rows.iter().enumerate() {
        let p = Perturbation::draw(mc, i as u32);
        assert_eq!(num(&h, r, "mass_f"), p.mass, "row {i} is not draw {i}");
        let (truth, believed) = airframes(Some(&p), file.clone());
        assert_eq!(
            believed.as_ref(),
            Some(&file),
            "the controller's model was perturbed"
        );
        assert!((truth.mass.mass_kg / file.mass.mass_kg - p.mass).abs() < 1e-12);
        assert_ne!(truth, file);
    }
    // Without a draw the controller believes in what the simulator flies.
    assert_eq!(airframes(None, file.clone()), (file, None));
    std::fs::remove_dir_all(out).unwrap();
    std::fs::remove_dir_all(out2).unwrap();
}

#[test]
fn a_failing_case_stops_the_sweep_and_names_the_case() {
    let cfg = SweepConfig::parse(
        r#"
name = "bad"
plant = "nominal"
scenarios = ["configs/scenarios/helix.toml", "configs/scenarios/no_such_file.toml"]
controllers = ["bsc"]
duration_s = 1.0
log_rate_hz = 0.0
"#,
    )
    .unwrap();
    let cases = cfg.cases().unwrap();
    assert_eq!(cases.len(), 2);
    let out = out_dir("bad");
    let e = run_cases(&cfg, &cases, &out, 0.0, 2, false).unwrap_err();
    let msg = format!("{e:#}");
    assert!(
        msg.contains("case c0001") && msg.contains("no_such_file"),
        "{msg}"
    );
    std::fs::remove_dir_all(out).unwrap();
}
