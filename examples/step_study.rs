//! The physics step's accuracy study (docs/SIMULATOR.md, "Choosing the physics step"): the
//! headless batch (`ndscd batch`: pilot, cascade, 6-DOF simulator) flown at candidate RK4 steps
//! against a fine-step reference, on the helix (300 s, the three laws) and on the runway
//! mission (airfield scenario, `runway_landing.waypoints`, calm and in light turbulence with the
//! scenario's seed). Each run's position and attitude are compared with the reference's at
//! every control tick (250 Hz); the table gives the largest differences and the run's own
//! acceptance figures.
//!
//!     cargo run --release --example step_study                 # the table in the docs
//!     cargo run --release --example step_study -- --steps-ms 1,2,4,8 --reference-ms 0.1
//!
//! The turbulence is drawn on a fixed 4 ms grid (`[physics] turbulence_step_s`) in every run,
//! reference included, so that one seed gives every step the same gust.
use std::path::Path;

use anyhow::Context;
use nalgebra::{UnitQuaternion, Vector3};
use ndsc_sim::scenario::Turbulence;
use ndsc_sim::{Airframe, Scenario};
use ndscd::batch::aircraft::{
    csv_writer, load_config, simulate_observed, touchdown_text, AircraftRun, AircraftSummary,
    STEADY_FROM_S,
};
use ndscd::control::LawKind;
use ndscd::record::NoSink;

/// Control rate of every run [Hz] (the batch's default).
const RATE_HZ: f64 = 250.0;
/// The turbulence's grid in every run [s].
const GUST_STEP_S: f64 = 0.004;
/// The runway mission's length [s]: touchdown near 398 s, stopped before 450 s.
const RUNWAY_S: f64 = 450.0;

/// One flown case.
struct Case {
    name: &'static str,
    scenario: &'static str,
    mission: Option<&'static str>,
    law: LawKind,
    turbulence: Turbulence,
    duration_s: f64,
}

/// Position [m, NED] and attitude at every control tick, and the run's summary.
struct Track {
    pos: Vec<Vector3<f64>>,
    att: Vec<UnitQuaternion<f64>>,
    summary: AircraftSummary,
    wall_s: f64,
}

fn fly(case: &Case, step_s: f64, ground_step_s: Option<f64>) -> anyhow::Result<Track> {
    let mut scenario = Scenario::load(Path::new(case.scenario))?;
    scenario.wind.turbulence = case.turbulence;
    scenario.physics.step_s = step_s;
    scenario.physics.turbulence_step_s = Some(GUST_STEP_S);
    scenario.physics.ground_step_s = ground_step_s;
    let airframe = Airframe::load(&scenario.airframe)?;
    let run = AircraftRun {
        config: load_config(None)?,
        law: Some(case.law),
        tau_s: None,
        rate_hz: RATE_HZ,
        duration_s: case.duration_s,
        nominal_airframe: None,
        mission: match case.mission {
            Some(p) => Some(ndscd::batch::load_plan(Path::new(p))?.0),
            None => None,
        },
        plan_geo: Default::default(),
        params: Vec::new(),
    };
    let mut bytes = Vec::new();
    let wall = std::time::Instant::now();
    let summary = {
        let mut csv = csv_writer(&mut bytes)?;
        simulate_observed(
            &scenario,
            airframe,
            &run,
            Some(&mut csv),
            RATE_HZ,
            &mut NoSink,
        )?
    };
    let wall_s = wall.elapsed().as_secs_f64();
    let text = String::from_utf8(bytes)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("empty CSV")?.split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .with_context(|| format!("no column {name}"))
    };
    let ix = [
        col("pn")?,
        col("pe")?,
        col("pd")?,
        col("phi")?,
        col("theta")?,
        col("psi")?,
    ];
    let mut track = Track {
        pos: Vec::new(),
        att: Vec::new(),
        summary,
        wall_s,
    };
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let v = ix
            .iter()
            .map(|&i| {
                cells
                    .get(i)
                    .context("short row")?
                    .parse::<f64>()
                    .map_err(Into::into)
            })
            .collect::<anyhow::Result<Vec<f64>>>()?;
        track.pos.push(Vector3::new(v[0], v[1], v[2]));
        track
            .att
            .push(UnitQuaternion::from_euler_angles(v[3], v[4], v[5]));
    }
    Ok(track)
}

/// The differences of a run from the reference over their common ticks.
struct Diff {
    /// Largest position difference [m] and its time [s].
    pos_max_m: f64,
    pos_max_t_s: f64,
    /// RMS position difference [m].
    pos_rms_m: f64,
    /// Largest position difference from [`STEADY_FROM_S`] on [m].
    pos_steady_m: f64,
    /// Largest attitude difference (rotation angle between the two attitudes) [deg], its time
    /// [s] and the RMS [deg].
    att_max_deg: f64,
    att_max_t_s: f64,
    att_rms_deg: f64,
}

fn compare(a: &Track, r: &Track) -> Diff {
    let n = a.pos.len().min(r.pos.len());
    let steady_from = (STEADY_FROM_S * RATE_HZ) as usize;
    let mut d = Diff {
        pos_max_m: 0.0,
        pos_max_t_s: 0.0,
        pos_rms_m: 0.0,
        pos_steady_m: 0.0,
        att_max_deg: 0.0,
        att_max_t_s: 0.0,
        att_rms_deg: 0.0,
    };
    let (mut sp, mut sa) = (0.0, 0.0);
    for k in 0..n {
        let t = k as f64 / RATE_HZ;
        let dp = (a.pos[k] - r.pos[k]).norm();
        let da = a.att[k].angle_to(&r.att[k]).to_degrees();
        if dp > d.pos_max_m {
            (d.pos_max_m, d.pos_max_t_s) = (dp, t);
        }
        if da > d.att_max_deg {
            (d.att_max_deg, d.att_max_t_s) = (da, t);
        }
        if k >= steady_from {
            d.pos_steady_m = d.pos_steady_m.max(dp);
        }
        sp += dp * dp;
        sa += da * da;
    }
    let n = n.max(1) as f64;
    d.pos_rms_m = (sp / n).sqrt();
    d.att_rms_deg = (sa / n).sqrt();
    d
}

fn figures(case: &Case, s: &AircraftSummary) -> String {
    if case.mission.is_some() {
        touchdown_text(&s.touchdown)
            .trim_start_matches("; ")
            .to_string()
    } else {
        format!(
            "rms {:.3} m, max {:.3} m (t >= 60 s)",
            s.rms_steady_m, s.max_steady_m
        )
    }
}

fn parse_ms_list(s: &str) -> anyhow::Result<Vec<f64>> {
    s.split(',')
        .map(|x| Ok(x.trim().parse::<f64>()? * 1e-3))
        .collect()
}

fn main() -> anyhow::Result<()> {
    let mut steps = vec![1e-3, 2e-3, 4e-3];
    let mut reference = 1e-4;
    let mut ground_step = Some(1e-3);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().with_context(|| format!("{a} needs a value"));
        match a.as_str() {
            "--steps-ms" => steps = parse_ms_list(&value()?)?,
            "--reference-ms" => reference = value()?.parse::<f64>()? * 1e-3,
            "--ground-step-ms" => ground_step = Some(value()?.parse::<f64>()? * 1e-3),
            "--no-ground-step" => ground_step = None,
            _ => anyhow::bail!(
                "usage: step_study [--steps-ms 1,2,4] [--reference-ms 0.1] \
                 [--ground-step-ms 1 | --no-ground-step]"
            ),
        }
    }
    let helix = |name, law| Case {
        name,
        scenario: "configs/scenarios/helix.toml",
        mission: None,
        law,
        turbulence: Turbulence::None,
        duration_s: 300.0,
    };
    let runway = |name, turbulence| Case {
        name,
        scenario: "configs/scenarios/airfield.toml",
        mission: Some("configs/missions/runway_landing.waypoints"),
        law: LawKind::Ndsc,
        turbulence,
        duration_s: RUNWAY_S,
    };
    let cases = [
        helix("helix, NDSC", LawKind::Ndsc),
        helix("helix, DSC", LawKind::Dsc),
        helix("helix, BSC", LawKind::Bsc),
        runway("runway mission, calm", Turbulence::None),
        runway("runway mission, light turbulence", Turbulence::Light),
    ];
    // Candidates: each step as the scenario gives it, and (where shorter than the step) with
    // the ground's own step.
    let mut candidates: Vec<(f64, Option<f64>)> = Vec::new();
    for &h in &steps {
        candidates.push((h, None));
        if let Some(g) = ground_step.filter(|&g| g < h) {
            candidates.push((h, Some(g)));
        }
    }
    println!(
        "reference: RK4 step {:.2} ms; turbulence grid {:.0} ms; control {RATE_HZ:.0} Hz",
        reference * 1e3,
        GUST_STEP_S * 1e3
    );
    println!();
    println!(
        "| case | step | position diff max [m] (at) | rms [m] | max from 60 s [m] | attitude diff max [deg] (at) | rms [deg] | figures | wall [s] |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for case in &cases {
        let r = fly(case, reference, None)?;
        println!(
            "| {} | {:.2} ms (reference) | | | | | | {} | {:.2} |",
            case.name,
            reference * 1e3,
            figures(case, &r.summary),
            r.wall_s
        );
        for &(h, g) in &candidates {
            let t = fly(case, h, g)?;
            let d = compare(&t, &r);
            let step = match g {
                Some(g) => format!("{:.0} ms, ground {:.0} ms", h * 1e3, g * 1e3),
                None => format!("{:.0} ms", h * 1e3),
            };
            println!(
                "| {} | {step} | {:.4} ({:.0} s) | {:.4} | {:.4} | {:.3} ({:.0} s) | {:.4} | {} | {:.2} |",
                case.name,
                d.pos_max_m,
                d.pos_max_t_s,
                d.pos_rms_m,
                d.pos_steady_m,
                d.att_max_deg,
                d.att_max_t_s,
                d.att_rms_deg,
                figures(case, &t.summary),
                t.wall_s
            );
        }
    }
    Ok(())
}
