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
    /// The pushed step is the first to begin at or after this time [s] (walking must be steady by then).
    pub at_s: f64,
    /// Phases: push starts after that step's touchdown [s]. Each timing (adapted, fixed) is pushed
    /// at the same time after its own touchdown, so the two are compared at the same gait phase.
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

/// Push directions, in the heading frame of the pushed step. A sideways push towards the stance
/// foot asks for a narrower next step (bounded by `w_min`: the legs must not cross); one away from
/// it, for a wider one (bounded by `w_max`).
#[derive(Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
enum Direction {
    Sagittal,
    TowardsStance,
    AwayFromStance,
}

impl Direction {
    const ALL: [Direction; 3] = [Direction::Sagittal, Direction::TowardsStance, Direction::AwayFromStance];

    fn label(self) -> &'static str {
        match self {
            Direction::Sagittal => "sagittal",
            Direction::TowardsStance => "lateral, towards the stance foot",
            Direction::AwayFromStance => "lateral, away from the stance foot",
        }
    }

    /// Unit force in the world frame for a step walking towards `step.yaw` on the left (`left_stance`) or right foot.
    fn unit(self, step: &Touchdown) -> [f64; 3] {
        let (s, c) = step.yaw.sin_cos();
        let left = [-s, c, 0.0];
        let towards = if step.left_stance { 1.0 } else { -1.0 };
        match self {
            Direction::Sagittal => [c, s, 0.0],
            Direction::TowardsStance => left.map(|x| towards * x),
            Direction::AwayFromStance => left.map(|x| -towards * x),
        }
    }
}

#[derive(Serialize)]
struct Row {
    direction: Direction,
    adapt_timing: bool,
    /// Push start after the touchdown [s], and in the run [s].
    after_touchdown_s: f64,
    push_at_s: f64,
    /// Largest recovered impulse [N·s], every smaller step recovered too (a lower bound when `at_limit`).
    max_impulse_ns: f64,
    at_limit: bool,
    /// Whether the walk without a push survived the same window.
    unpushed_survives: bool,
    trials: usize,
}

/// The step that is pushed, found in the unpushed reference run's telemetry.
#[derive(Clone, Copy)]
struct Touchdown {
    time: f64,
    left_stance: bool,
    /// Walking direction before the touchdown [rad].
    yaw: f64,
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

/// The first touchdown at or after `at` in a run's `telemetry.csv`: the tick where the planner's
/// `steps` counter moves on, with the stance foot (`left_foot_stance`) there. The heading is the
/// direction the CoM travelled over the gait cycle (two steps) before it: the base's own yaw
/// wobbles with every swing.
fn first_touchdown(telemetry: &Path, at: f64) -> Result<Touchdown, Failure> {
    let bad = |e: &dyn std::fmt::Display| Failure::Failed(format!("{}: {e}", telemetry.display()));
    let mut reader = csv::Reader::from_path(telemetry).map_err(|e| bad(&e))?;
    let header = reader.headers().map_err(|e| bad(&e))?.clone();
    let column = |name: &str| header.iter().position(|c| c == name).ok_or_else(|| bad(&format!("no `{name}` column")));
    let cols: Vec<usize> = ["t", "steps", "left_foot_stance", "com_x", "com_y"].map(column).into_iter().collect::<Result<_, _>>()?;
    let mut last_steps = None;
    // CoM at the last two touchdowns, oldest first.
    let mut earlier: [Option<[f64; 2]>; 2] = [None, None];
    for record in reader.records() {
        let record = record.map_err(|e| bad(&e))?;
        let v: Vec<f64> = cols.iter().map(|&i| record.get(i).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN)).collect();
        let (t, steps, com) = (v[0], v[1], [v[3], v[4]]);
        if last_steps.is_some_and(|l| steps > l) {
            if t >= at {
                let Some(from) = earlier[0] else { return Err(bad(&format!("fewer than two steps before {t} s"))) };
                let yaw = (com[1] - from[1]).atan2(com[0] - from[0]);
                return Ok(Touchdown { time: t, left_stance: v[2] > 0.5, yaw });
            }
            earlier = [earlier[1], Some(com)];
        }
        last_steps = Some(steps);
    }
    Err(bad(&format!("no touchdown after {at} s: does the config walk by then?")))
}

/// One trial: did the robot walk `duration` seconds without falling, pushed with `force` from `at`?
fn recovers(o: &PushBenchOptions, planner: usize, adapt: bool, force: [f64; 3], at: f64, duration: f64, dir: &Path) -> Result<bool, Failure> {
    let port = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| Failure::Failed(e.to_string()))?.local_addr().map_err(|e| Failure::Failed(e.to_string()))?.port();
    let push = format!("scenario.push=[{{ at_s = {at}, force_n = [{}, {}, {}], duration_s = {} }}]", force[0], force[1], force[2], o.duration_s);
    let status = Command::new(std::env::current_exe().map_err(|e| Failure::Failed(e.to_string()))?)
        .args(["run", "--quiet", "--out"])
        .arg(dir)
        .arg(&o.config)
        .args(["--duration", &format!("{duration}")])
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

/// The unpushed walk of one timing (`adapt`): whether it survives every trial's window, and the
/// step the trials push. Its folder is `<out>/reference-<adapt>`, removed after use.
fn reference(o: &PushBenchOptions, planner: usize, adapt: bool) -> Result<(bool, Touchdown), Failure> {
    // Long enough for the latest push: a step (at most 0.5 s) to reach the touchdown, then the offset.
    let last_offset = o.offsets.iter().copied().fold(0.0, f64::max);
    let duration = o.at_s + 0.5 + last_offset + o.duration_s + o.settle_s;
    let dir = o.out.join(format!("reference-{adapt}"));
    let survives = recovers(o, planner, adapt, [0.0; 3], o.at_s, duration, &dir);
    let step = first_touchdown(&dir.join("telemetry.csv"), o.at_s);
    let _ = std::fs::remove_dir_all(&dir);
    Ok((survives?, step?))
}

/// What one row's sweep found.
struct Sweep {
    /// Largest force recovered from, every smaller step recovered too [N].
    max_force: f64,
    /// Whether `o.max_force` itself was recovered from.
    at_limit: bool,
    trials: usize,
}

/// One row: pushes of `o.force_step`, 2·`o.force_step`, … up to `o.max_force` at `at`, until the
/// first fall (walking is chaotic, so recoverability is not monotone in the impulse and a
/// bisection would report a lucky value). Trial folders are `<out>/<tag>-NN`, removed after use.
fn sweep(o: &PushBenchOptions, planner: usize, adapt: bool, unit: [f64; 3], at: f64, tag: &str) -> Result<Sweep, Failure> {
    let steps = (o.max_force / o.force_step).floor().max(1.0) as usize;
    let mut max_force = 0.0;
    for k in 1..=steps {
        let f = o.force_step * k as f64;
        let dir = o.out.join(format!("{tag}-{k:02}"));
        let ok = recovers(o, planner, adapt, unit.map(|u| u * f), at, at + o.duration_s + o.settle_s, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        if !ok? {
            return Ok(Sweep { max_force, at_limit: false, trials: k });
        }
        max_force = f;
    }
    Ok(Sweep { max_force, at_limit: true, trials: steps })
}

/// Runs `work(i)` for `i in 0..n` on `jobs` scoped threads, results in index order.
fn parallel<T: Send>(n: usize, jobs: usize, work: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut done: Vec<(usize, T)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs.max(1).min(n))
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        if i >= n {
                            break mine;
                        }
                        mine.push((i, work(i)));
                    }
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().expect("a push-bench worker panicked")).collect()
    });
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

pub fn push(o: PushBenchOptions) -> Result<(), Failure> {
    if !(o.force_step > 0.0 && o.force_step.is_finite() && o.max_force >= o.force_step && o.max_force.is_finite() && o.duration_s > 0.0) {
        return Err(Failure::BadInput(format!("need 0 < --force-step ≤ --max-force and --push-duration > 0 (got {}, {}, {})", o.force_step, o.max_force, o.duration_s)));
    }
    if o.offsets.iter().any(|t| !(t.is_finite() && *t >= 0.0)) {
        return Err(Failure::BadInput(format!("--offsets are times after a touchdown, ≥ 0 s (got {:?})", o.offsets)));
    }
    let planner = planner_index(&o.config)?;
    std::fs::create_dir_all(&o.out).map_err(|e| Failure::Failed(e.to_string()))?;
    // Rows and references are independent lockstep runs: the results do not depend on how many run at once.
    let references = parallel(2, o.jobs, |i| reference(&o, planner, i == 0)).into_iter().collect::<Result<Vec<_>, _>>()?;
    for (adapt, (survives, step)) in [true, false].iter().zip(&references) {
        eprintln!("adapt_timing {adapt:>5}: pushed step begins at {:.3} s on the {} foot, heading {:.3} rad; the unpushed walk {}", step.time, if step.left_stance { "left" } else { "right" }, step.yaw, if *survives { "survives" } else { "falls" });
    }
    let mut jobs = Vec::new();
    for direction in Direction::ALL {
        for &offset in &o.offsets {
            for (adapt, reference) in [true, false].into_iter().zip(&references) {
                jobs.push((direction, offset, adapt, *reference));
            }
        }
    }
    let rows = parallel(jobs.len(), o.jobs, |i| {
        let (direction, offset, adapt, (survives, step)) = jobs[i];
        let at = step.time + offset;
        let sw = if survives { sweep(&o, planner, adapt, direction.unit(&step), at, &format!("row{i:02}"))? } else { Sweep { max_force: 0.0, at_limit: false, trials: 0 } };
        let row = Row { direction, adapt_timing: adapt, after_touchdown_s: offset, push_at_s: at, max_impulse_ns: sw.max_force * o.duration_s, at_limit: sw.at_limit, unpushed_survives: survives, trials: sw.trials };
        eprintln!("{} +{offset:.2} s, adapt_timing {adapt:>5}: {:.1} N·s{}{}", direction.label(), row.max_impulse_ns, if row.at_limit { " (limit)" } else { "" }, if survives { "" } else { " (falls without a push)" });
        Ok(row)
    })
    .into_iter()
    .collect::<Result<Vec<Row>, Failure>>()?;
    let table = report(&rows);
    std::fs::write(o.out.join("push_sweep.md"), &table).map_err(|e| Failure::Failed(e.to_string()))?;
    std::fs::write(o.out.join("push_sweep.json"), serde_json::to_string_pretty(&rows).expect("json")).map_err(|e| Failure::Failed(e.to_string()))?;
    println!("{table}");
    let _ = Command::new(crate::run::bridge::python(None)).arg("tools/push_plot.py").arg(o.out.join("push_sweep.json")).status();
    Ok(())
}

/// The table, and per direction the adapted/fixed ratio at each phase and over the worst phase.
fn report(rows: &[Row]) -> String {
    let mut table = String::from("| direction | push after touchdown [s] | adapt_timing | push at [s] | max recovered impulse [N·s] | walk without a push | trials |\n|---|---|---|---|---|---|---|\n");
    for r in rows {
        let unpushed = if r.unpushed_survives { "survives" } else { "falls" };
        table += &format!("| {} | {:.2} | {} | {:.3} | {:.1}{} | {unpushed} | {} |\n", r.direction.label(), r.after_touchdown_s, r.adapt_timing, r.push_at_s, r.max_impulse_ns, if r.at_limit { "+" } else { "" }, r.trials);
    }
    let ratio = |on: f64, off: f64| if off > 0.0 { format!("{:.2}", on / off) } else { "undefined (fixed timing recovers nothing)".to_string() };
    for direction in Direction::ALL {
        let sel = |adapt: bool| rows.iter().filter(move |r| r.direction == direction && r.adapt_timing == adapt);
        let phases: Vec<String> = sel(true).zip(sel(false)).map(|(a, f)| format!("+{:.2} s: {}", a.after_touchdown_s, ratio(a.max_impulse_ns, f.max_impulse_ns))).collect();
        let worst = |adapt: bool| sel(adapt).map(|r| r.max_impulse_ns).fold(f64::INFINITY, f64::min);
        // Walking is chaotic: one phase's first fall can be early or late by luck, the mean over phases less so.
        let mean = |adapt: bool| sel(adapt).map(|r| r.max_impulse_ns).sum::<f64>() / sel(adapt).count().max(1) as f64;
        let (on, off) = (worst(true), worst(false));
        let (mean_on, mean_off) = (mean(true), mean(false));
        table += &format!(
            "\n{}: mean over phases {mean_on:.1} N·s with timing adaptation, {mean_off:.1} N·s without (ratio {}); worst phase {on:.1} against {off:.1} N·s (ratio {}); ratio per phase {}\n",
            direction.label(),
            ratio(mean_on, mean_off),
            ratio(on, off),
            phases.join(", ")
        );
    }
    table
}
