//! The headless batch allocates nothing per control tick: a counting global allocator sees the
//! same number of allocations for a 300 s helix as for a 30 s one (pilot, cascade, 6-DOF
//! simulator, metrics and the CSV at 50 Hz into a sink), i.e. everything it allocates is set-up.
//! A count, not a timing. The runway mission is counted the same way (its touchdown history
//! fills and then only recycles). The CSV written on its own thread (`ndscd batch`'s
//! `BackgroundCsv`) is counted over every thread of the process.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use ndsc_sim::{Airframe, Scenario};
use ndscd::batch::aircraft::{csv_writer, load_config, simulate, AircraftRun};
use ndscd::batch::csv::BackgroundCsv;
use ndscd::control::LawKind;

struct Counting;

thread_local! {
    /// Allocations (alloc, alloc_zeroed, realloc) made by this thread.
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

/// Allocations made by every thread (the one test of this file runs alone in its process but
/// for the harness's own thread, which waits for it).
static ALL_ALLOCS: AtomicU64 = AtomicU64::new(0);

fn count() {
    ALLOCS.with(|c| c.set(c.get() + 1));
    ALL_ALLOCS.fetch_add(1, Ordering::Relaxed);
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counter is a
// const-initialised thread-local Cell and an atomic, which neither allocate nor lock.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Allocations made by one batch run of `duration_s` (everything loaded before counting).
/// The second count is of the same run with the CSV on its own thread, all threads counted.
fn allocations(scenario: &str, mission: Option<&str>, duration_s: f64) -> (u64, u64) {
    let sc = Scenario::load(&root().join(scenario)).unwrap();
    let af = Airframe::load(&sc.airframe).unwrap();
    let run = AircraftRun {
        config: load_config(None).unwrap(),
        law: Some(LawKind::Ndsc),
        tau_s: None,
        rate_hz: 250.0,
        duration_s,
        nominal_airframe: None,
        mission: mission.map(|m| ndscd::batch::load_plan(&root().join(m)).unwrap().0),
        plan_geo: Default::default(),
        params: Vec::new(),
    };
    let before = ALLOCS.with(Cell::get);
    let mut csv = csv_writer(std::io::sink()).unwrap();
    let s = simulate(&sc, af.clone(), &run, Some(&mut csv)).unwrap();
    csv.finish().unwrap();
    let n = ALLOCS.with(Cell::get) - before;
    assert!(!s.crashed);
    // The same run with the CSV formatted on its own thread, counted over all threads.
    let before_all = ALL_ALLOCS.load(Ordering::Relaxed);
    let mut csv = BackgroundCsv::spawn(csv_writer(std::io::sink()).unwrap()).unwrap();
    let s = simulate(&sc, af, &run, Some(&mut csv)).unwrap();
    csv.finish().unwrap();
    let n_background = ALL_ALLOCS.load(Ordering::Relaxed) - before_all;
    assert!(!s.crashed);
    (n, n_background)
}

#[test]
fn a_batch_allocates_nothing_per_tick_after_set_up() {
    let helix = "configs/scenarios/helix.toml";
    let (short, long) = (
        allocations(helix, None, 30.0),
        allocations(helix, None, 300.0),
    );
    println!("helix: {short:?} allocations in 30 s, {long:?} in 300 s (67 500 more ticks)");
    assert!(short.0 > 0 && short.1 > 0, "the counters count");
    assert_eq!(long.0, short.0, "the extra ticks allocated");
    assert_eq!(
        long.1, short.1,
        "the extra ticks allocated (CSV on its own thread)"
    );
    // The runway mission: take-off, circuit, landing, roll-out; its allocations stop once the
    // touchdown history has filled (60 s of airborne samples), so count from 250 s on.
    let (field, mission) = (
        "configs/scenarios/airfield.toml",
        Some("configs/missions/runway_landing.waypoints"),
    );
    let (a, b) = (
        allocations(field, mission, 420.0),
        allocations(field, mission, 600.0),
    );
    println!("runway mission: {a:?} allocations in 420 s, {b:?} in 600 s");
    assert_eq!(b.0, a.0, "the extra ticks on the ground allocated");
    assert_eq!(
        b.1, a.1,
        "the extra ticks on the ground allocated (CSV on its own thread)"
    );
}
