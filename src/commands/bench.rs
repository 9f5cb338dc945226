//! `stride bench push CONFIG`: the largest push the walking controller
//! recovers from, with step-timing adaptation on and off, sagittal and
//! lateral, at several phases of the gait. Each trial is a real `stride run`
//! (bridge and controller as separate processes, lockstep); the force of a
//! push of fixed duration is raised in steps until the first fall.

use crate::Failure;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;
use stride_core::config::load_run_config;

pub struct PushBenchOptions {
    pub config: PathBuf,
    pub out: PathBuf,
    /// When the pushes start [s] (walking must be steady by then).
    pub at_s: f64,
    /// Phases: offsets added to `at_s` [s] (spread over a step).
    pub offsets: Vec<f64>,
    pub duration_s: f64,
    /// Force increment and largest force tried [N].
    pub force_step: f64,
    pub max_force: f64,
    /// How long after the push the robot must stay up [s].
    pub settle_s: f64,
    /// `--set KEY=VALUE` overrides passed to every trial.
    pub overrides: Vec<String>,
    /// Rows (direction × phase × adapt_timing) swept at once.
    pub jobs: usize,
}

#[derive(Serialize)]
struct Row {
    direction: &'static str,
    adapt_timing: bool,
    push_at_s: f64,
    /// Largest recovered impulse [N·s], every smaller step recovered too (a lower bound when `at_limit`).
    max_impulse_ns: f64,
    at_limit: bool,
    /// Whether the walk without a push survived the same window.
    unpushed_survives: bool,
    trials: usize,
}

/// Index of the planner stage in the config (for `--set stages[i].params.adapt_timing`).
fn planner_index(config: &Path) -> Result<usize, Failure> {
    let loaded = load_run_config(config, &[]).map_err(|e| Failure::BadInput(e.to_string()))?;
    loaded
        .config
        .stages
        .iter()
        .position(|s| s.get_ref().stage == stride_core::control::StageKind::Planner)
        .ok_or_else(|| Failure::BadInput(format!("{}: no planner stage to switch adapt_timing on", config.display())))
}

/// One trial: did the robot walk on without falling?
fn recovers(o: &PushBenchOptions, planner: usize, adapt: bool, force: [f64; 3], at: f64, dir: &Path) -> Result<bool, Failure> {
    let port = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| Failure::Failed(e.to_string()))?.local_addr().map_err(|e| Failure::Failed(e.to_string()))?.port();
    let push = format!("scenario.push=[{{ at_s = {at}, force_n = [{}, {}, {}], duration_s = {} }}]", force[0], force[1], force[2], o.duration_s);
    let status = Command::new(std::env::current_exe().map_err(|e| Failure::Failed(e.to_string()))?)
        .args(["run", "--quiet", "--out"])
        .arg(dir)
        .arg(&o.config)
        .args(["--duration", &format!("{}", at + o.duration_s + o.settle_s)])
        .args(["--set", &push])
        .args(o.overrides.iter().flat_map(|kv| ["--set", kv.as_str()]))
        .args(["--set", &format!("stages[{planner}].params.adapt_timing={adapt}")])
        .args(["--set", &format!("transport.listen=[\"tcp/127.0.0.1:{port}\"]"), "--set", &format!("bridge.id=\"push-bench-{port}\"")])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| Failure::Failed(format!("cannot start a trial: {e}")))?;
    match status.code() {
        Some(0) => Ok(true),
        Some(1) => Ok(false),
        _ => Err(Failure::BadInput(format!("a trial was refused (bad config?): see {}", dir.display()))),
    }
}

/// What one row's sweep found.
struct Sweep {
    /// Largest force recovered from, every smaller step recovered too [N].
    max_force: f64,
    /// Whether `o.max_force` itself was recovered from.
    at_limit: bool,
    /// Whether the first trial, the same window without a push, survived.
    unpushed_survives: bool,
    trials: usize,
}

/// One row: the window without a push, then pushes of `o.force_step`, 2·`o.force_step`, … up to
/// `o.max_force`, until the first fall (walking is chaotic, so recoverability is not monotone in
/// the impulse and a bisection would report a lucky value). Trial folders are `<out>/<tag>-NN`,
/// removed after use.
fn sweep(o: &PushBenchOptions, planner: usize, adapt: bool, unit: [f64; 3], at: f64, tag: &str) -> Result<Sweep, Failure> {
    let steps = (o.max_force / o.force_step).floor().max(1.0) as usize;
    let mut max_force = 0.0;
    for k in 0..=steps {
        let f = o.force_step * k as f64;
        let dir = o.out.join(format!("{tag}-{k:02}"));
        let ok = recovers(o, planner, adapt, unit.map(|u| u * f), at, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        if !ok? {
            return Ok(Sweep { max_force, at_limit: false, unpushed_survives: k > 0, trials: k + 1 });
        }
        max_force = f;
    }
    Ok(Sweep { max_force, at_limit: true, unpushed_survives: true, trials: steps + 1 })
}

pub fn push(o: PushBenchOptions) -> Result<(), Failure> {
    if !(o.force_step > 0.0 && o.force_step.is_finite() && o.max_force >= o.force_step && o.max_force.is_finite() && o.duration_s > 0.0) {
        return Err(Failure::BadInput(format!("need 0 < --force-step ≤ --max-force and --push-duration > 0 (got {}, {}, {})", o.force_step, o.max_force, o.duration_s)));
    }
    let planner = planner_index(&o.config)?;
    std::fs::create_dir_all(&o.out).map_err(|e| Failure::Failed(e.to_string()))?;
    let mut jobs = Vec::new();
    for (direction, unit) in [("sagittal", [1.0, 0.0, 0.0]), ("lateral", [0.0, 1.0, 0.0])] {
        for &offset in &o.offsets {
            for adapt in [true, false] {
                jobs.push((direction, unit, o.at_s + offset, adapt));
            }
        }
    }
    // Rows are independent: `o.jobs` workers take them in order (each trial is a lockstep
    // run, so the results do not depend on how many run at once).
    // Each worker returns the rows it ran, with their index.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut done: Vec<(usize, Result<Row, Failure>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..o.jobs.max(1).min(jobs.len()))
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        let Some(&(direction, unit, at, adapt)) = jobs.get(i) else { break mine };
                        let row = sweep(&o, planner, adapt, unit, at, &format!("row{i:02}")).map(|sw| {
                            let row = Row { direction, adapt_timing: adapt, push_at_s: at, max_impulse_ns: sw.max_force * o.duration_s, at_limit: sw.at_limit, unpushed_survives: sw.unpushed_survives, trials: sw.trials };
                            eprintln!("{direction:>8} at {at:.2} s, adapt_timing {adapt:>5}: {:.1} N·s{}{}", row.max_impulse_ns, if row.at_limit { " (limit)" } else { "" }, if row.unpushed_survives { "" } else { " (falls without a push)" });
                            row
                        });
                        mine.push((i, row));
                    }
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().expect("a push-bench worker panicked")).collect()
    });
    done.sort_by_key(|(i, _)| *i);
    let rows = done.into_iter().map(|(_, r)| r).collect::<Result<Vec<Row>, Failure>>()?;
    let mut table = String::from("| direction | push at [s] | adapt_timing | max recovered impulse [N·s] | walk without a push | trials |\n|---|---|---|---|---|---|\n");
    for r in &rows {
        let unpushed = if r.unpushed_survives { "survives" } else { "falls" };
        table += &format!("| {} | {:.2} | {} | {:.1}{} | {unpushed} | {} |\n", r.direction, r.push_at_s, r.adapt_timing, r.max_impulse_ns, if r.at_limit { "+" } else { "" }, r.trials);
    }
    for direction in ["sagittal", "lateral"] {
        let worst = |adapt: bool| rows.iter().filter(|r| r.direction == direction && r.adapt_timing == adapt).map(|r| r.max_impulse_ns).fold(f64::INFINITY, f64::min);
        let (on, off) = (worst(true), worst(false));
        let ratio = if off > 0.0 { format!("ratio {:.2}", on / off) } else { "ratio undefined: fixed timing recovers nothing".to_string() };
        table += &format!("\n{direction}: worst case over phases {on:.1} N·s with timing adaptation, {off:.1} N·s without ({ratio})\n");
    }
    std::fs::write(o.out.join("push_sweep.md"), &table).map_err(|e| Failure::Failed(e.to_string()))?;
    std::fs::write(o.out.join("push_sweep.json"), serde_json::to_string_pretty(&rows).expect("json")).map_err(|e| Failure::Failed(e.to_string()))?;
    println!("{table}");
    let _ = Command::new(crate::run::bridge::python(None)).arg("tools/push_plot.py").arg(o.out.join("push_sweep.json")).status();
    Ok(())
}
