//! One line of a push-sweep plan, and `stride bench trial LINE`: one sweep of one row of the
//! table, the push's force raised step by step until the first trial not recovered (a fall; for
//! a robot that does not step, also one not back upright at the commanded speed in time).
//!
//! A line is one JSON object on one line, self-contained: it names the config, every `--set`
//! override of the run, the push and the folder the sweep writes to, so a scheduler on any host
//! with the same checkout (and working directory: the paths are as `stride bench push` was
//! given them) can run it. The sweep writes its result to `<out>/sweep.json`, which
//! `stride bench collect` reads.

use super::Direction;
use super::steady::{Recovery, Settled, motion};
use crate::Failure;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The version of the line format, in every line's `format`: a line of another version is refused.
pub const FORMAT: u32 = 1;

/// One sweep of a plan: one row (direction × phase × timing, or direction × motion for a robot
/// that does not step) at one of its perturbations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trial {
    /// [`FORMAT`].
    pub format: u32,
    /// This sweep's place in the plan (0-based) and the plan's number of sweeps; the sweeps of a
    /// row are `variants` consecutive ones (row `index / variants`, perturbation `index % variants`).
    pub index: usize,
    pub sweeps: usize,
    pub variants: usize,
    /// The table row this sweep belongs to.
    pub row: RowKey,
    /// Every trial of the sweep: `stride run --quiet --no-report --out <out>/NN CONFIG --duration S --set
    /// scenario.push=… --set <overrides>…`.
    pub run: RunCommand,
    pub push: PushSweep,
    /// For a robot that does not step (and only then), what recovered means besides staying up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recovery: Option<Recovery>,
    /// The sweep's folder: trial runs in `<out>/NN` (removed after use), the result in `<out>/sweep.json`.
    pub out: PathBuf,
}

/// What identifies a row of the table, and what it reports besides the sweeps' limits. A row of
/// a robot that steps has `adapt_timing` and `after_touchdown_s`; one of a robot that does not,
/// `velocity` instead ([`RowKey::kind`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowKey {
    pub direction: Direction,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adapt_timing: Option<bool>,
    /// Push start after the pushed step's touchdown [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after_touchdown_s: Option<f64>,
    /// The commanded forward speed [m/s]: 0 standing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
    /// Push start in the run [s] (unperturbed).
    pub push_at_s: f64,
    /// Whether the run of this setting without a push passed the trials' test; if not, the sweep
    /// runs no trial.
    pub unpushed_survives: bool,
}

/// What a row's pushes are set by besides their direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowKind {
    /// A robot that steps: the step timing's adaptation and the phase.
    Step { adapt_timing: bool, after_touchdown_s: f64 },
    /// A robot that does not: its motion.
    Steady { velocity: f64 },
}

impl RowKey {
    /// The row's kind; none when its fields are of neither (or its direction is of the other).
    pub fn kind(&self) -> Option<RowKind> {
        match (self.adapt_timing, self.after_touchdown_s, self.velocity) {
            (Some(adapt_timing), Some(after_touchdown_s), None) if self.direction.steps() => {
                Some(RowKind::Step { adapt_timing, after_touchdown_s })
            }
            (None, None, Some(velocity)) if !self.direction.steps() => Some(RowKind::Steady { velocity }),
            _ => None,
        }
    }
}

/// A `stride run` of the sweep, without the push.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunCommand {
    pub config: PathBuf,
    /// Run length [s] (`--duration`).
    pub duration_s: f64,
    /// `--set KEY=VALUE` overrides, in order, after the push's.
    pub overrides: Vec<String>,
}

/// The pushes of a sweep: `force_step`, 2·`force_step`, … up to `max_force` [N] along `unit` (world
/// frame) from `at_s` [s] for `duration_s` [s], until the first fall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSweep {
    pub at_s: f64,
    pub unit: [f64; 3],
    pub duration_s: f64,
    pub force_step: f64,
    pub max_force: f64,
}

impl PushSweep {
    /// Forces tried at most.
    pub fn steps(&self) -> usize {
        (self.max_force / self.force_step).floor().max(1.0) as usize
    }
}

/// What one sweep found.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// Largest force recovered from, every smaller step recovered too [N].
    pub max_force: f64,
    /// Whether the sweep's `max_force` itself was recovered from.
    pub at_limit: bool,
    pub trials: usize,
    /// With a [`Recovery`] test (a robot that does not step): the first trial not recovered, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_miss: Option<Miss>,
}

/// How one trial ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    Recovered,
    /// The run stopped early: a fall (or another fault: safe mode).
    Fell,
    /// Up to the end, but it failed the [`Recovery`] test: what the test saw.
    Unsettled(Settled),
}

/// A trial not recovered: its force [N] and, when it stayed up, what the [`Recovery`] test saw
/// (none: it fell).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Miss {
    pub force_n: f64,
    pub settled: Option<Settled>,
}

/// `<out>/sweep.json`: the sweep's line and what it found.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepResult {
    pub trial: Trial,
    pub sweep: Sweep,
}

/// The result file in a sweep's folder.
pub const RESULT: &str = "sweep.json";

/// Checks the numbers a sweep needs: 0 < `force_step` ≤ `max_force`, both finite, `duration_s` > 0.
pub fn check_forces(force_step: f64, max_force: f64, duration_s: f64) -> Result<(), Failure> {
    if force_step > 0.0
        && force_step.is_finite()
        && max_force >= force_step
        && max_force.is_finite()
        && duration_s > 0.0
    {
        Ok(())
    } else {
        Err(Failure::BadInput(format!(
            "need 0 < --force-step ≤ --max-force and --push-duration > 0 (got {force_step}, {max_force}, {duration_s})"
        )))
    }
}

impl Trial {
    /// The line as written to a plan: one JSON object, no newline.
    pub fn line(&self) -> String {
        serde_json::to_string(self).expect("a trial serialises")
    }

    /// A plan line, checked: a malformed one is a [`Failure::BadInput`] that says what is wrong.
    pub fn parse(line: &str) -> Result<Trial, Failure> {
        let bad = |what: String| Failure::BadInput(format!("not a trial line of `stride bench push --plan`: {what}"));
        let t: Trial = serde_json::from_str(line.trim()).map_err(|e| bad(e.to_string()))?;
        if t.format != FORMAT {
            return Err(bad(format!("format {} (this stride reads format {FORMAT})", t.format)));
        }
        if !(t.index < t.sweeps && t.variants >= 1 && t.sweeps.is_multiple_of(t.variants)) {
            return Err(bad(format!("index {} of {} sweeps in rows of {} variants", t.index, t.sweeps, t.variants)));
        }
        let p = &t.push;
        check_forces(p.force_step, p.max_force, p.duration_s).map_err(|_| {
            bad(format!(
                "push force_step {}, max_force {}, duration_s {}: need 0 < force_step ≤ max_force and duration_s > 0",
                p.force_step, p.max_force, p.duration_s
            ))
        })?;
        let Some(kind) = t.row.kind() else {
            return Err(bad(format!(
                "row {:?}: a row has a stepping direction, adapt_timing and after_touchdown_s, or one of the other directions and velocity",
                t.row
            )));
        };
        let setting = match kind {
            RowKind::Step { after_touchdown_s, .. } => after_touchdown_s,
            RowKind::Steady { velocity } => velocity,
        };
        let finite = [p.at_s, t.run.duration_s, setting, t.row.push_at_s].iter().all(|x| x.is_finite());
        if !(finite && p.unit.iter().all(|u| u.is_finite()) && p.at_s >= 0.0 && t.run.duration_s > p.at_s) {
            return Err(bad(format!(
                "the push at {} s along {:?} must be finite and start within the run's {} s",
                p.at_s, p.unit, t.run.duration_s
            )));
        }
        match (kind, &t.recovery) {
            (RowKind::Step { .. }, None) => {}
            (RowKind::Steady { .. }, Some(r)) => {
                r.check(p.at_s + p.duration_s, t.run.duration_s).map_err(|m| bad(format!("recovery {r:?}: {m}")))?
            }
            (RowKind::Step { .. }, Some(_)) => return Err(bad("a stepping row's line has a recovery test".into())),
            (RowKind::Steady { .. }, None) => return Err(bad("a row without steps needs its recovery test".into())),
        }
        Ok(t)
    }

    /// The sweep's name: `sagittal +0.02 s, adapt_timing  true, variant 0`, or for a robot that
    /// does not step `lateral, left, driving at 1.00 m/s, variant 0`.
    pub fn name(&self) -> String {
        let setting = match self.row.kind() {
            Some(RowKind::Step { adapt_timing, after_touchdown_s }) => {
                format!(" +{after_touchdown_s:.2} s, adapt_timing {adapt_timing:>5}")
            }
            Some(RowKind::Steady { velocity }) => format!(", {}", motion(velocity)),
            None => format!(" {:?}", self.row),
        };
        format!("{}{setting}, variant {}", self.row.direction.label(), self.index % self.variants)
    }

    /// The sweep's line in the log: its [`name`](Self::name) and the largest impulse recovered.
    pub fn describe(&self, sweep: &Sweep) -> String {
        let limit = if sweep.at_limit { " (limit)" } else { "" };
        format!("{}: {:.1} N·s{limit}", self.name(), sweep.max_force * self.push.duration_s)
    }

    /// Runs the sweep (none of its trials when the unpushed run fails) and writes its
    /// [`SweepResult`] to `<out>/sweep.json`, replacing an earlier one only once complete. `bar`
    /// shows the forces tried. Walking is chaotic, so recoverability is not monotone in the
    /// impulse and a bisection would report a lucky value: each force is tried in turn (on
    /// wheels too, so that both robots' limits mean the same: every smaller step recovered).
    pub fn run(&self, bar: &ProgressBar) -> Result<Sweep, Failure> {
        let p = &self.push;
        let steps = p.steps();
        bar.set_length(steps as u64);
        bar.set_position(0);
        let (tmp, path) = (self.out.join(format!("{RESULT}.part")), self.out.join(RESULT));
        let io = |e: std::io::Error| Failure::Failed(format!("{}: {e}", path.display()));
        std::fs::create_dir_all(&self.out).map_err(io)?;
        let mut sweep = Sweep { max_force: 0.0, at_limit: self.row.unpushed_survives, trials: 0, first_miss: None };
        if self.row.unpushed_survives {
            for k in 1..=steps {
                let f = p.force_step * k as f64;
                let dir = self.out.join(format!("{k:02}"));
                let force = p.unit.map(|u| u * f);
                let outcome = push_trial(&self.run, p.at_s, force, p.duration_s, self.recovery.as_ref(), &dir);
                let _ = std::fs::remove_dir_all(&dir);
                sweep.trials = k;
                bar.set_position(k as u64);
                let settled = match outcome? {
                    Outcome::Recovered => {
                        sweep.max_force = f;
                        continue;
                    }
                    Outcome::Fell => None,
                    Outcome::Unsettled(s) => Some(s),
                };
                sweep.at_limit = false;
                if self.recovery.is_some() {
                    sweep.first_miss = Some(Miss { force_n: f, settled });
                }
                break;
            }
        }
        let text = serde_json::to_string_pretty(&SweepResult { trial: self.clone(), sweep }).expect("json");
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, &path).map_err(io)?;
        Ok(sweep)
    }
}

/// One trial: `run` in `dir`, pushed with `force` [N] from `at` [s] for `duration` [s]. Whether the
/// robot stayed up (exit 0) or fell (exit 1), and when it stayed up and there is a `recovery`
/// test, whether its telemetry passes that; any other exit is a refused run.
pub fn push_trial(
    run: &RunCommand,
    at: f64,
    force: [f64; 3],
    duration: f64,
    recovery: Option<&Recovery>,
    dir: &Path,
) -> Result<Outcome, Failure> {
    let push = format!(
        "scenario.push=[{{ at_s = {at}, force_n = [{}, {}, {}], duration_s = {duration} }}]",
        force[0], force[1], force[2]
    );
    let status = Command::new(std::env::current_exe().map_err(|e| Failure::Failed(e.to_string()))?)
        .args(["run", "--quiet", "--no-report", "--out"])
        .arg(dir)
        .arg(&run.config)
        .args(["--duration", &format!("{}", run.duration_s)])
        .args(["--set", &push])
        .args(run.overrides.iter().flat_map(|kv| ["--set", kv.as_str()]))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| Failure::Failed(format!("cannot start a trial: {e}")))?;
    match (status.code(), recovery) {
        (Some(0), None) => Ok(Outcome::Recovered),
        (Some(0), Some(test)) => {
            let settled = test.settled(&dir.join("telemetry.csv"), at + duration)?;
            Ok(if test.holds(&settled) { Outcome::Recovered } else { Outcome::Unsettled(settled) })
        }
        (Some(1), _) => Ok(Outcome::Fell),
        _ => Err(Failure::BadInput(format!("a trial was refused (bad config?): see {}", dir.display()))),
    }
}

/// `stride bench trial LINE`: runs the sweep of one plan line, writes its result and prints its
/// log line on stderr.
pub fn trial(line: &str) -> Result<(), Failure> {
    let t = Trial::parse(line)?;
    let sweep = t.run(&ProgressBar::hidden())?;
    eprintln!("{}", t.describe(&sweep));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Trial {
        Trial {
            format: FORMAT,
            index: 3,
            sweeps: 6,
            variants: 2,
            row: RowKey {
                direction: Direction::TowardsStance,
                adapt_timing: Some(false),
                after_touchdown_s: Some(0.08),
                velocity: None,
                push_at_s: 6.1234567890123,
                unpushed_survives: true,
            },
            run: RunCommand {
                config: "configs/point_foot_walk.toml".into(),
                duration_s: 9.2,
                overrides: vec!["stages[0].params.adapt_timing=false".into()],
            },
            push: PushSweep {
                at_s: 6.1244567890123,
                unit: [0.1, -0.99, 0.0],
                duration_s: 0.1,
                force_step: 10.0,
                max_force: 35.0,
            },
            recovery: None,
            out: "bench-out/push/sweep-003".into(),
        }
    }

    /// A line of a robot that does not step: its row's motion and its test of recovery.
    fn steady_example() -> Trial {
        let t = example();
        Trial {
            row: RowKey {
                direction: Direction::Left,
                adapt_timing: None,
                after_touchdown_s: None,
                velocity: Some(1.0),
                push_at_s: 6.0,
                unpushed_survives: true,
            },
            run: RunCommand {
                config: "configs/wheel_legged_humanoid_drive.toml".into(),
                duration_s: 9.1,
                overrides: vec!["scenario.walk.velocity=[1.0, 0.0, 0.0]".into()],
            },
            push: PushSweep { at_s: 6.0, ..t.push.clone() },
            recovery: Some(Recovery::new(3.0)),
            ..t
        }
    }

    #[test]
    fn a_line_reads_back_as_written() {
        let t = example();
        let line = t.line();
        assert!(!line.contains('\n'), "{line}");
        assert_eq!(Trial::parse(&line).unwrap(), t);
        assert_eq!(t.push.steps(), 3);
        // A stepping line has no key of the other kind of row (lines of earlier builds still read).
        assert!(!line.contains("velocity") && !line.contains("recovery"), "{line}");
        assert_eq!(t.name(), "lateral, towards the stance foot +0.08 s, adapt_timing false, variant 1");
        let steady = steady_example();
        let line = steady.line();
        assert!(!line.contains("adapt_timing") && !line.contains("after_touchdown_s"), "{line}");
        assert_eq!(Trial::parse(&line).unwrap(), steady);
        assert_eq!(steady.name(), "lateral, left, driving at 1.00 m/s, variant 1");
    }

    /// A row is of one kind: a stepping direction with a timing and a phase and no test of
    /// recovery, or another direction with a motion and its test, whose window fits in the run.
    #[test]
    fn a_line_mixing_the_two_kinds_of_row_is_refused() {
        let step = example();
        let steady = steady_example();
        let mixed = [
            Trial { row: RowKey { velocity: Some(1.0), ..step.row.clone() }, ..step.clone() },
            Trial { row: RowKey { direction: Direction::Forward, ..step.row.clone() }, ..step.clone() },
            Trial { row: RowKey { adapt_timing: Some(true), ..steady.row.clone() }, ..steady.clone() },
            Trial { row: RowKey { direction: Direction::Sagittal, ..steady.row.clone() }, ..steady.clone() },
        ];
        for t in mixed {
            let e = Trial::parse(&t.line());
            assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("a row has a stepping direction")), "{e:?}");
        }
        let e = Trial::parse(&Trial { recovery: None, ..steady.clone() }.line());
        assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("needs its recovery test")), "{e:?}");
        let e = Trial::parse(&Trial { recovery: steady.recovery.clone(), ..step }.line());
        assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("has a recovery test")), "{e:?}");
        // The window ends 3 s after the push's end at 6.1 s: a 9.0 s run is too short for it.
        let short = Trial { run: RunCommand { duration_s: 9.0, ..steady.run.clone() }, ..steady.clone() };
        let e = Trial::parse(&short.line());
        assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("after the run's 9 s")), "{e:?}");
        let loose = Recovery { speed_tolerance: 0.0, ..Recovery::new(3.0) };
        let e = Trial::parse(&Trial { recovery: Some(loose), ..steady }.line());
        assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("tolerances > 0")), "{e:?}");
    }

    /// A malformed line is a bad-input error that says what is wrong, never a panic.
    #[test]
    fn a_malformed_line_is_a_clear_error() {
        let good = example().line();
        let cases: [(String, &str); 6] = [
            ("sagittal +0.02".into(), "expected value"),
            (good.replace("\"format\":1", "\"format\":7"), "format 7"),
            (good.replace("\"index\":3", "\"index\":6"), "index 6 of 6"),
            (good.replace("\"force_step\":10.0", "\"force_step\":0.0"), "force_step 0,"),
            (good.replace("\"towards_stance\"", "\"upwards\""), "unknown variant `upwards`"),
            (good.replace("\"variants\":2", "\"variants\":2,\"extra\":1"), "unknown field `extra`"),
        ];
        for (line, says) in cases {
            match Trial::parse(&line) {
                Err(Failure::BadInput(m)) => assert!(m.contains(says), "{line}: {m}"),
                other => panic!("{line}: {other:?}"),
            }
        }
        let late = example();
        let late = Trial { push: PushSweep { at_s: 9.5, ..late.push.clone() }, ..late };
        assert!(matches!(Trial::parse(&late.line()), Err(Failure::BadInput(m)) if m.contains("within the run")));
    }
}
