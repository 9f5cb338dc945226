//! stride's side of `scripts/bench_dynamics.sh`: median and 99th percentile
//! time per call of each dynamics algorithm, as JSON, timed exactly like
//! `core/benches/pinocchio/bench.cpp` (batches of calls long enough to dwarf
//! the clock's cost; median and p99 over the batches).
//!
//! `cargo run --release -p stride-core --example bench_dynamics -- ROBOT_DIR [--state-out FILE] [--batches N]`
//!
//! `--profile CASE N` instead calls one case N times, untimed, for
//! `valgrind --tool=callgrind` (instruction counts do not suffer from a
//! shared machine's noise).

#[path = "../benches/common/mod.rs"]
mod common;

use common::{Bench, CASES};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Calls per batch so that one batch takes at least `target`.
fn calibrate(bench: &mut Bench, run: fn(&mut Bench), target: Duration) -> usize {
    let mut reps = 1;
    loop {
        let t = Instant::now();
        for _ in 0..reps {
            run(bench);
        }
        if t.elapsed() >= target || reps >= 1 << 20 {
            return reps;
        }
        reps *= 2;
    }
}

/// `(median, p99)` over the batches of the time per call, in ns.
fn time_ns(bench: &mut Bench, run: fn(&mut Bench), batches: usize) -> (f64, f64) {
    bench.prepare();
    // Warm up (caches, branch predictors, CPU frequency).
    let warm = Instant::now();
    while warm.elapsed() < Duration::from_millis(50) {
        run(bench);
    }
    let reps = calibrate(bench, run, Duration::from_micros(20));
    let mut per_call: Vec<f64> = (0..batches)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..reps {
                run(bench);
            }
            t.elapsed().as_nanos() as f64 / reps as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    (per_call[per_call.len() / 2], per_call[per_call.len() * 99 / 100])
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut dir = None;
    let mut state_out = None;
    let mut batches = 2000;
    let mut profile = None;
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--state-out" => state_out = Some(PathBuf::from(args.next().expect("--state-out FILE"))),
            "--profile" => {
                let case = args.next().expect("--profile CASE N");
                let n: usize = args.next().and_then(|n| n.parse().ok()).expect("--profile CASE N");
                profile = Some((case, n));
            }
            "--batches" => batches = args.next().and_then(|n| n.parse().ok()).expect("--batches N"),
            _ => dir = Some(PathBuf::from(arg)),
        }
    }
    let dir = dir.unwrap_or_else(|| {
        eprintln!("usage: bench_dynamics ROBOT_DIR [--state-out FILE] [--batches N]");
        std::process::exit(2)
    });
    let mut bench = Bench::new(&dir);
    if let Some(path) = state_out {
        std::fs::write(&path, bench.state_text()).expect("write state");
    }
    if let Some((case, n)) = profile {
        let &(_, run) = CASES.iter().find(|(name, _)| *name == case).unwrap_or_else(|| panic!("no case {case:?}"));
        bench.prepare();
        for _ in 0..n {
            run(&mut bench);
        }
        return;
    }
    let mut medians = serde_json::Map::new();
    let mut p99s = serde_json::Map::new();
    for &(name, run) in CASES {
        let (median, p99) = time_ns(&mut bench, run, batches);
        medians.insert(name.to_string(), median.into());
        p99s.insert(name.to_string(), p99.into());
    }
    // Cross-check for the script: the same robot at the same state as pinocchio.
    let com = stride_core::algorithms::center_of_mass(&bench.model, &mut bench.data, &bench.q, None);
    let tau_norm = stride_core::algorithms::rnea(&bench.model, &mut bench.data, &bench.q, &bench.v, &bench.a).norm();
    let out = serde_json::json!({
        "library": "stride",
        "robot": bench.name,
        "nq": bench.model.nq,
        "nv": bench.model.nv,
        "contact_frame": bench.contact_frame_name(),
        "median_ns": medians,
        "p99_ns": p99s,
        "check": { "com": [com.x, com.y, com.z], "tau_norm": tau_norm },
    });
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
}
