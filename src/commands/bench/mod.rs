//! `stride bench push CONFIG`: the largest push the walking controller
//! recovers from, with step-timing adaptation on and off, sagittal and
//! lateral, at several phases of the gait. Each trial is a real `stride run`
//! in lockstep (MuJoCo in the run's process, or with `--backend zenoh` the
//! Python bridge as a separate process); the force of a push of fixed
//! duration is raised in steps until the first fall.
//!
//! The sweep is a plan of sweeps, one per row and perturbation ([`trial`]: a
//! line, and `stride bench trial LINE`), merged by [`collect`]. The force
//! search within a sweep is sequential, so a plan's unit of work is a sweep:
//! `stride bench push` runs the plan's lines on a worker pool, `--plan FILE`
//! writes them for another scheduler.

mod collect;
mod trial;

pub use collect::collect;
pub use trial::trial;

use crate::Failure;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use stride_core::config::load_run_config;
use stride_core::robot::Robot;
use stride_core::scheduler::robot_dir;
use trial::{PushSweep, RowKey, RunCommand, Trial};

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
    /// Sweeps (direction × phase × adapt_timing × variant) run at once.
    pub jobs: usize,
    /// Sweeps per row, each with the push slightly perturbed (the first `variants` of
    /// [`PERTURBATIONS`]); the row reports the mean of their limits.
    pub variants: usize,
    /// Write the plan (one trial line per sweep) to this file instead of running it.
    pub plan: Option<PathBuf>,
}

/// The perturbations of a row's repeated sweeps: the push's heading turned by `.0` [rad] and its
/// start moved by `.1` [s]. Near a row's limit, walking is chaotic: 11 N·s towards the stance foot
/// was recovered pushed at a heading of −0.0054 rad and felled the robot at −0.005 rad, so one
/// sweep's first fall is early or late by luck, and the mean over a few perturbed ones less so.
const PERTURBATIONS: [(f64, f64); 5] = [(0.0, 0.0), (0.01, 0.001), (-0.01, -0.001), (0.01, -0.001), (-0.01, 0.001)];

/// Push directions, in the heading frame of the pushed step. A sideways push towards the stance
/// foot asks for a narrower next step (bounded by `w_min`: the legs must not cross); one away from
/// it, for a wider one (bounded by `w_max`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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

    /// Unit force in the world frame for a step walking towards `step.yaw` with its stance
    /// contacts on the walker's left (`step.stance_side` > 0) or right, turned by `yaw_offset` [rad].
    fn unit(self, step: &Touchdown, yaw_offset: f64) -> [f64; 3] {
        let (s, c) = (step.yaw + yaw_offset).sin_cos();
        let left = [-s, c, 0.0];
        let towards = step.stance_side.signum();
        match self {
            Direction::Sagittal => [c, s, 0.0],
            Direction::TowardsStance => left.map(|x| towards * x),
            Direction::AwayFromStance => left.map(|x| -towards * x),
        }
    }
}

/// The step that is pushed, found in the unpushed reference run's telemetry.
#[derive(Clone, Debug, PartialEq)]
struct Touchdown {
    time: f64,
    /// The robot's contacts in stance at the touchdown (the pushed step's stance foot).
    stance: Vec<String>,
    /// Sideways position of the stance contacts (their mean) from the CoM at the touchdown, along
    /// the heading's left [m]: > 0 when the stance foot is on the walker's left.
    stance_side: f64,
    /// Walking direction before the touchdown [rad].
    yaw: f64,
}

/// Below this sideways distance [m] between the stance contacts and the CoM, "towards" and "away
/// from" the stance foot mean nothing (a contact under the CoM, a symmetric double support).
const MIN_STANCE_SIDE: f64 = 0.01;

/// The contact names of the config's robot (`robot.toml`), with `overrides` applied to the config.
fn contact_names(config: &Path, overrides: &[String]) -> Result<Vec<String>, Failure> {
    let loaded = load_run_config(config, overrides).map_err(|e| Failure::BadInput(e.to_string()))?;
    let robot = Robot::load(&robot_dir(&loaded)).map_err(|e| Failure::BadInput(e.to_string()))?;
    if robot.contacts.is_empty() {
        return Err(Failure::BadInput(format!("robot {} has no contacts: nothing takes steps", robot.name)));
    }
    Ok(robot.contacts.iter().map(|c| c.name.clone()).collect())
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
/// `steps` counter moves on, with the robot's `contacts` in stance there (their `<name>_stance`
/// columns) and where those are sideways of the CoM (`<name>_pos_x`, `<name>_pos_y`). The heading
/// is the direction the CoM travelled over the gait cycle (two steps) before it: the base's own
/// yaw wobbles with every swing.
fn first_touchdown(telemetry: &Path, at: f64, contacts: &[String]) -> Result<Touchdown, Failure> {
    let bad = |e: &dyn std::fmt::Display| Failure::Failed(format!("{}: {e}", telemetry.display()));
    let mut reader = csv::Reader::from_path(telemetry).map_err(|e| bad(&e))?;
    let header = reader.headers().map_err(|e| bad(&e))?.clone();
    let column = |name: &str| {
        header
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| bad(&format!("no `{name}` column for the robot's contacts")))
    };
    let mut names: Vec<String> = ["t", "steps", "com_x", "com_y"].map(str::to_string).into();
    for c in contacts {
        names.extend([format!("{c}_stance"), format!("{c}_pos_x"), format!("{c}_pos_y")]);
    }
    let cols: Vec<usize> = names.iter().map(|n| column(n)).collect::<Result<_, _>>()?;
    let mut last_steps = None;
    // CoM at the last two touchdowns, oldest first.
    let mut earlier: [Option<[f64; 2]>; 2] = [None, None];
    for record in reader.records() {
        let record = record.map_err(|e| bad(&e))?;
        let v: Vec<f64> =
            cols.iter().map(|&i| record.get(i).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN)).collect();
        let (t, steps, com) = (v[0], v[1], [v[2], v[3]]);
        if last_steps.is_some_and(|l| steps > l) {
            if t >= at {
                let Some(from) = earlier[0] else { return Err(bad(&format!("fewer than two steps before {t} s"))) };
                let yaw = (com[1] - from[1]).atan2(com[0] - from[0]);
                let in_stance: Vec<usize> = (0..contacts.len()).filter(|&k| v[4 + 3 * k] > 0.5).collect();
                if in_stance.is_empty() {
                    return Err(bad(&format!("no contact of {contacts:?} is in stance at the touchdown at {t} s")));
                }
                // The stance contacts' mean position from the CoM, along the heading's left.
                let (s, c) = yaw.sin_cos();
                let side =
                    in_stance.iter().map(|&k| -s * (v[5 + 3 * k] - com[0]) + c * (v[6 + 3 * k] - com[1])).sum::<f64>()
                        / in_stance.len() as f64;
                if !side.is_finite() {
                    return Err(bad(&format!("no contact position at the touchdown at {t} s")));
                }
                let stance = in_stance.iter().map(|&k| contacts[k].clone()).collect();
                return Ok(Touchdown { time: t, stance, stance_side: side, yaw });
            }
            earlier = [earlier[1], Some(com)];
        }
        last_steps = Some(steps);
    }
    Err(bad(&format!("no touchdown after {at} s: does the config walk by then?")))
}

/// The unpushed walk of one timing (`adapt`): whether it survives every trial's window, and the
/// step the trials push. Its folder is `<out>/reference-<adapt>`, removed after use.
fn reference(
    o: &PushBenchOptions,
    planner: usize,
    adapt: bool,
    contacts: &[String],
) -> Result<(bool, Touchdown), Failure> {
    // Long enough for the latest push: a step (at most 0.5 s) to reach the touchdown, then the offset.
    let last_offset = o.offsets.iter().copied().fold(0.0, f64::max);
    let duration = o.at_s + 0.5 + last_offset + o.duration_s + o.settle_s;
    let dir = o.out.join(format!("reference-{adapt}"));
    let survives = trial::recovers(&run_command(o, planner, adapt, duration), o.at_s, [0.0; 3], o.duration_s, &dir);
    let step = first_touchdown(&dir.join("telemetry.csv"), o.at_s, contacts);
    let _ = std::fs::remove_dir_all(&dir);
    Ok((survives?, step?))
}

/// The `stride run` of every trial of one timing (`adapt`), `duration` [s] long: the config, the
/// options' overrides, the planner's `adapt_timing`, and a free loopback port (trials run side by
/// side, so each takes an endpoint and an id of its own).
fn run_command(o: &PushBenchOptions, planner: usize, adapt: bool, duration: f64) -> RunCommand {
    let mut overrides = o.overrides.clone();
    overrides.push(format!("stages[{planner}].params.adapt_timing={adapt}"));
    overrides.push("transport.listen=[\"tcp/127.0.0.1:0\"]".to_string());
    RunCommand { config: o.config.clone(), duration_s: duration, overrides }
}

/// The sweep's plan: the two unpushed reference walks are run (they fix the pushed step, so the
/// push times and directions), then one [`Trial`] per sweep, row-major (direction, phase, timing)
/// with a row's variants consecutive. Earlier results in `o.out` (`sweep-*`) are removed.
fn plan(o: &PushBenchOptions) -> Result<Vec<Trial>, Failure> {
    trial::check_forces(o.force_step, o.max_force, o.duration_s)?;
    if !(1..=PERTURBATIONS.len()).contains(&o.variants) {
        return Err(Failure::BadInput(format!(
            "--variants is how many perturbed sweeps a row has, 1 to {} (got {})",
            PERTURBATIONS.len(),
            o.variants
        )));
    }
    if o.offsets.iter().any(|t| !(t.is_finite() && *t >= 0.0)) {
        return Err(Failure::BadInput(format!("--offsets are times after a touchdown, ≥ 0 s (got {:?})", o.offsets)));
    }
    let planner = planner_index(&o.config)?;
    let contacts = contact_names(&o.config, &o.overrides)?;
    let io = |e: std::io::Error| Failure::Failed(format!("{}: {e}", o.out.display()));
    std::fs::create_dir_all(&o.out).map_err(io)?;
    for entry in std::fs::read_dir(&o.out).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.is_dir() && path.file_name().is_some_and(|n| n.to_string_lossy().starts_with("sweep-")) {
            std::fs::remove_dir_all(&path).map_err(io)?;
        }
    }
    // Rows and references are independent lockstep runs: the results do not depend on how many run at once.
    let references = parallel(2, o.jobs, "unpushed walks", |i, worker| {
        worker.bar.set_message(format!("unpushed walk, adapt_timing {}", i == 0));
        worker.bar.set_length(1);
        worker.bar.set_position(0);
        reference(o, planner, i == 0, &contacts)
    })
    .into_iter()
    .collect::<Result<Vec<_>, _>>()?;
    for (adapt, (survives, step)) in [true, false].iter().zip(&references) {
        eprintln!(
            "adapt_timing {adapt:>5}: pushed step begins at {:.3} s in stance on {} ({:.3} m to the {} of the CoM), heading {:.3} rad; the unpushed walk {}",
            step.time,
            step.stance.join(" and "),
            step.stance_side.abs(),
            if step.stance_side > 0.0 { "left" } else { "right" },
            step.yaw,
            if *survives { "survives" } else { "falls" }
        );
        if step.stance_side.abs() < MIN_STANCE_SIDE {
            return Err(Failure::Failed(format!(
                "the pushed step's stance contacts ({}) are {:.3} m sideways of the CoM: towards and away from the stance foot are undefined",
                step.stance.join(", "),
                step.stance_side
            )));
        }
    }
    let sweeps = Direction::ALL.len() * o.offsets.len() * 2 * o.variants;
    let mut trials = Vec::with_capacity(sweeps);
    for direction in Direction::ALL {
        for &offset in &o.offsets {
            for (adapt, (survives, step)) in [true, false].into_iter().zip(&references) {
                let row = RowKey {
                    direction,
                    adapt_timing: adapt,
                    after_touchdown_s: offset,
                    push_at_s: step.time + offset,
                    unpushed_survives: *survives,
                };
                for &(yaw_offset, time_offset) in &PERTURBATIONS[..o.variants] {
                    let at = step.time + offset + time_offset;
                    let index = trials.len();
                    trials.push(Trial {
                        format: trial::FORMAT,
                        index,
                        sweeps,
                        variants: o.variants,
                        row: row.clone(),
                        run: run_command(o, planner, adapt, at + o.duration_s + o.settle_s),
                        push: PushSweep {
                            at_s: at,
                            unit: direction.unit(step, yaw_offset),
                            duration_s: o.duration_s,
                            force_step: o.force_step,
                            max_force: o.max_force,
                        },
                        out: o.out.join(format!("sweep-{index:03}")),
                    });
                }
            }
        }
    }
    Ok(trials)
}

/// A worker of [`parallel`]: its progress bar, and the log above the bars.
struct Worker {
    bar: ProgressBar,
    multi: MultiProgress,
}

impl Worker {
    /// Prints `line` on stderr above the progress bars.
    fn log(&self, line: &str) {
        self.multi.suspend(|| eprintln!("{line}"));
    }
}

/// Runs `work(i, worker)` for `i in 0..n` on `jobs` scoped threads, results in index order. The
/// progress (on stderr, where it is a terminal) is one bar per worker, which `work` sets, above a
/// total of the `n` items (`what`) done.
fn parallel<T: Send>(n: usize, jobs: usize, what: &str, work: impl Fn(usize, &Worker) -> T + Sync) -> Vec<T> {
    let multi = MultiProgress::new();
    let total = ProgressBar::new(n as u64)
        .with_style(
            ProgressStyle::with_template("{prefix:>9} [{bar:30}] {pos}/{len} {msg}, {elapsed} (eta {eta})")
                .expect("template")
                .progress_chars("=> "),
        )
        .with_prefix("total")
        .with_message(what.to_string());
    let total = multi.add(total);
    total.enable_steady_tick(std::time::Duration::from_secs(1));
    let worker_style = ProgressStyle::with_template("{prefix:>9} [{bar:20}] {pos:>2}/{len:2} {msg}")
        .expect("template")
        .progress_chars("=> ");
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut done: Vec<(usize, T)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs.max(1).min(n))
            .map(|k| {
                let bar = ProgressBar::new(1).with_style(worker_style.clone()).with_prefix(format!("worker {}", k + 1));
                let bar = multi.insert_before(&total, bar);
                let worker = Worker { bar, multi: multi.clone() };
                let (next, work, total) = (&next, &work, &total);
                scope.spawn(move || {
                    let mut mine = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        if i >= n {
                            worker.bar.finish_and_clear();
                            break mine;
                        }
                        mine.push((i, work(i, &worker)));
                        total.inc(1);
                    }
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().expect("a push-bench worker panicked")).collect()
    });
    total.finish_and_clear();
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, r)| r).collect()
}

/// `stride bench push`: with `o.plan`, the plan (one line per sweep) written to that file;
/// without, the plan's sweeps run here, `o.jobs` at once, each from its line as
/// `stride bench trial` runs it, then [`collect`]ed.
pub fn push(o: PushBenchOptions) -> Result<(), Failure> {
    let lines: Vec<String> = plan(&o)?.iter().map(Trial::line).collect();
    if let Some(file) = &o.plan {
        let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
        std::fs::write(file, text).map_err(|e| Failure::Failed(format!("{}: {e}", file.display())))?;
        eprintln!(
            "{} lines (one sweep each) in {}: run each with `stride bench trial LINE`, then `stride bench collect {}`",
            lines.len(),
            file.display(),
            o.out.display()
        );
        return Ok(());
    }
    parallel(lines.len(), o.jobs, "sweeps", |i, worker| {
        let trial = Trial::parse(&lines[i])?;
        worker.bar.set_message(trial.name());
        let sweep = trial.run(&worker.bar)?;
        worker.log(&trial.describe(&sweep));
        Ok(())
    })
    .into_iter()
    .collect::<Result<Vec<()>, Failure>>()?;
    collect(&o.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perturbed_pushes_turn_the_unit_force_about_z() {
        let step = Touchdown { time: 6.0, stance: vec!["right_foot".into()], stance_side: -0.1, yaw: 0.3 };
        for direction in Direction::ALL {
            let (u0, u1) = (direction.unit(&step, 0.0), direction.unit(&step, PERTURBATIONS[1].0));
            let dot: f64 = (0..3).map(|i| u0[i] * u1[i]).sum();
            let cross_z = u0[0] * u1[1] - u0[1] * u1[0];
            assert!((dot - 0.01f64.cos()).abs() < 1e-12 && (cross_z - 0.01f64.sin()).abs() < 1e-12, "{u0:?} {u1:?}");
        }
        // Away from the right stance foot is towards the walker's left.
        let away = Direction::AwayFromStance.unit(&step, 0.0);
        assert!((away[0] + 0.3f64.sin()).abs() < 1e-12 && (away[1] - 0.3f64.cos()).abs() < 1e-12, "{away:?}");
        assert_eq!(PERTURBATIONS[0], (0.0, 0.0), "one sweep is the unperturbed one");
    }

    /// The point-foot biped with its contacts renamed (`port_paw`, `starboard_paw`: no `left_foot`
    /// anywhere), loaded from a copy of its `robot.toml` in `dir`.
    fn renamed_biped(dir: &Path) -> Robot {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/point_foot");
        let text = std::fs::read_to_string(src.join("robot.toml")).unwrap();
        let text = text
            .replace("name = \"left_foot\"", "name = \"port_paw\"")
            .replace("name = \"right_foot\"", "name = \"starboard_paw\"")
            .replace("urdf = \"robot.urdf\"", &format!("urdf = {:?}", src.join("robot.urdf").display().to_string()))
            .replace("scene = \"scene.xml\"", &format!("scene = {:?}", src.join("scene.xml").display().to_string()));
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join("robot.toml"), text).unwrap();
        Robot::load(dir).unwrap()
    }

    /// A telemetry log with the run's own columns for `robot`, walking along `yaw` at 1 m/s: a
    /// step every 0.25 s, stance alternating between the first two contacts (or the only one), each
    /// contact `±0.1 m` sideways of the CoM, the first on the walker's left.
    fn walk_log(robot: &Robot, yaw: f64, path: &Path) {
        let names: Vec<String> = robot.contacts.iter().map(|c| c.name.clone()).collect();
        let header = crate::run::log::channels(robot, &["dynamics".to_string()]).csv;
        let col = |n: &str| header.iter().position(|h| h == n).unwrap();
        let (s, c) = yaw.sin_cos();
        let mut text = header.join(",") + "\n";
        for k in 0..8000 {
            let t = k as f64 * 1e-3;
            let step = (t / 0.25).floor();
            let mut row = vec![0.0; header.len()];
            row[col("t")] = t;
            row[col("steps")] = step;
            let com = [c * t, s * t];
            row[col("com_x")] = com[0];
            row[col("com_y")] = com[1];
            for (i, name) in names.iter().enumerate() {
                let side = if i == 0 { 0.1 } else { -0.1 };
                let stance = names.len() == 1 || (step as usize + i).is_multiple_of(2);
                row[col(&format!("{name}_stance"))] = if stance { 1.0 } else { 0.0 };
                row[col(&format!("{name}_pos_x"))] = com[0] - s * side;
                row[col(&format!("{name}_pos_y"))] = com[1] + c * side;
            }
            text += &row.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",");
            text += "\n";
        }
        std::fs::write(path, text).unwrap();
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("stride-bench-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// The pushed step's stance contact and its side come from the robot's own contacts and
    /// their positions, whatever they are called and whichever way the robot walks.
    #[test]
    fn the_stance_contact_of_the_pushed_step_comes_from_the_robots_contacts() {
        let dir = scratch("renamed");
        let robot = renamed_biped(&dir.join("robot"));
        let names: Vec<String> = robot.contacts.iter().map(|c| c.name.clone()).collect();
        assert_eq!(names, ["port_paw", "starboard_paw"]);
        for yaw in [0.0, 2.5, -1.2] {
            let log = dir.join("telemetry.csv");
            walk_log(&robot, yaw, &log);
            // Steps at 0.25 s intervals: the first at or after 6.0 s is step 24 (even: port_paw in stance).
            let step = first_touchdown(&log, 6.0, &names).unwrap();
            assert!((step.time - 6.0).abs() < 1e-9, "{step:?}");
            assert_eq!(step.stance, ["port_paw"]);
            assert!((step.stance_side - 0.1).abs() < 1e-9, "{step:?}");
            assert!((step.yaw - yaw).abs() < 1e-9, "{step:?}");
            // Towards the stance foot is to the walker's left here; away, to the right.
            let towards = Direction::TowardsStance.unit(&step, 0.0);
            assert!((towards[0] + yaw.sin()).abs() < 1e-12 && (towards[1] - yaw.cos()).abs() < 1e-12);
            let step = first_touchdown(&log, 6.1, &names).unwrap();
            assert!((step.time - 6.25).abs() < 1e-9, "{step:?}");
            assert_eq!(step.stance, ["starboard_paw"]);
            assert!((step.stance_side + 0.1).abs() < 1e-9, "{step:?}");
            let away = Direction::AwayFromStance.unit(&step, 0.0);
            assert!((away[0] + yaw.sin()).abs() < 1e-12 && (away[1] - yaw.cos()).abs() < 1e-12);
        }
        // A contact the log does not have is a clear error, not a wrong answer.
        let e = first_touchdown(&dir.join("telemetry.csv"), 6.0, &["left_foot".to_string()]);
        assert!(matches!(&e, Err(Failure::Failed(m)) if m.contains("`left_foot_stance`")), "{e:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The third-party hopper (one contact, `foot`): its log's columns are the robot's, and its
    /// stance contact is found by name.
    #[test]
    fn a_third_party_robots_contact_is_found_in_its_log() {
        let dir = scratch("hopper");
        let robot = Robot::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/third_party")).unwrap();
        let names: Vec<String> = robot.contacts.iter().map(|c| c.name.clone()).collect();
        assert_eq!(names, ["foot"]);
        let log = dir.join("telemetry.csv");
        walk_log(&robot, 0.7, &log);
        let step = first_touchdown(&log, 3.0, &names).unwrap();
        assert_eq!(step.stance, ["foot"]);
        assert!((step.time - 3.0).abs() < 1e-9 && (step.stance_side - 0.1).abs() < 1e-9, "{step:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
