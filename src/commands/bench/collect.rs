//! `stride bench collect DIR`: the sweeps' results (`DIR/*/sweep.json`) merged into the table
//! (`push_sweep.md`, also printed), `push_sweep.json` and the plot. The in-process
//! `stride bench push` ends here too.

use super::Direction;
use super::steady::{Recovery, Settled, motion};
use super::trial::{PushSweep, RESULT, RowKey, Sweep, SweepResult};
use crate::Failure;
use serde::Serialize;
use std::path::Path;
use std::process::Command;

/// A row of the table: one direction, phase and timing (or motion, for a robot that does not
/// step), over its perturbed sweeps.
#[derive(Debug, PartialEq, Serialize)]
pub struct Row {
    pub direction: Direction,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapt_timing: Option<bool>,
    /// Push start after the touchdown [s].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub after_touchdown_s: Option<f64>,
    /// The commanded forward speed [m/s] (0: standing).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
    /// Push start in the run [s].
    pub push_at_s: f64,
    /// Largest recovered impulse [N·s], every smaller step recovered too (a lower bound when
    /// `at_limit`): the mean over the row's perturbed sweeps, each one's in `variant_impulses_ns`.
    pub max_impulse_ns: f64,
    pub variant_impulses_ns: Vec<f64>,
    /// Every sweep recovered the largest force tried.
    pub at_limit: bool,
    /// Whether the run without a push passed the same test.
    pub unpushed_survives: bool,
    /// Trials run, over all sweeps.
    pub trials: usize,
    /// For a robot that does not step: what recovered means besides staying up, and each sweep's
    /// first trial not recovered (none: it recovered every force tried).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery: Option<Recovery>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub first_misses: Vec<Option<FirstMiss>>,
}

/// A sweep's first push not recovered: its impulse [N·s] and what the test saw (none: it fell).
#[derive(Debug, PartialEq, Serialize)]
pub struct FirstMiss {
    pub impulse_ns: f64,
    pub settled: Option<Settled>,
}

impl FirstMiss {
    /// `12.0 N·s: fell`, `12.0 N·s: forward speed -0.12 m/s off the command`.
    fn describe(&self, recovery: &Recovery) -> String {
        let why = match &self.settled {
            None => "fell".to_string(),
            Some(s) => recovery.failures(s).join(", "),
        };
        format!("{:.1} N·s: {why}", self.impulse_ns)
    }
}

impl Row {
    /// The row `key` of `sweeps` (one per perturbation) of `push`es, recovered by `recovery`'s test.
    pub fn new(key: &RowKey, sweeps: &[Sweep], push: &PushSweep, recovery: Option<&Recovery>) -> Row {
        let variant_impulses_ns: Vec<f64> = sweeps.iter().map(|s| s.max_force * push.duration_s).collect();
        Row {
            direction: key.direction,
            adapt_timing: key.adapt_timing,
            after_touchdown_s: key.after_touchdown_s,
            velocity: key.velocity,
            push_at_s: key.push_at_s,
            max_impulse_ns: variant_impulses_ns.iter().sum::<f64>() / variant_impulses_ns.len().max(1) as f64,
            variant_impulses_ns,
            at_limit: !sweeps.is_empty() && sweeps.iter().all(|s| s.at_limit),
            unpushed_survives: key.unpushed_survives,
            trials: sweeps.iter().map(|s| s.trials).sum(),
            recovery: recovery.cloned(),
            first_misses: match recovery {
                Some(_) => sweeps
                    .iter()
                    .map(|s| {
                        s.first_miss.map(|m| FirstMiss { impulse_ns: m.force_n * push.duration_s, settled: m.settled })
                    })
                    .collect(),
                None => Vec::new(),
            },
        }
    }

    /// The row's limit in the table: the mean, `+` when at the limit, and the variants' own.
    fn impulse(&self) -> String {
        let variants = if self.variant_impulses_ns.len() > 1 {
            format!(" ({})", self.variant_impulses_ns.iter().map(|v| format!("{v:.1}")).collect::<Vec<_>>().join(", "))
        } else {
            String::new()
        };
        format!("{:.1}{}{variants}", self.max_impulse_ns, if self.at_limit { "+" } else { "" })
    }
}

/// The rows of the results in `dir`'s sub-folders, in plan order. Every sweep of one plan must be
/// there exactly once; a missing, doubled or foreign one is an error that names it.
pub fn rows(dir: &Path) -> Result<Vec<Row>, Failure> {
    let bad = |what: String| Failure::BadInput(format!("{}: {what}", dir.display()));
    let entries = std::fs::read_dir(dir).map_err(|e| bad(e.to_string()))?;
    let mut results: Vec<SweepResult> = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| bad(e.to_string()))?.path().join(RESULT);
        if !path.is_file() {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
        results.push(serde_json::from_str(&text).map_err(|e| bad(format!("{}: {e}", path.display())))?);
    }
    let Some(first) = results.first() else {
        return Err(bad(format!("no sweep results (`*/{RESULT}`): run the plan's trials first")));
    };
    let (sweeps, variants) = (first.trial.sweeps, first.trial.variants);
    results.sort_by_key(|r| r.trial.index);
    let mut missing = Vec::new();
    let mut next = 0;
    for r in &results {
        let t = &r.trial;
        if (t.sweeps, t.variants) != (sweeps, variants) {
            return Err(bad(format!(
                "{} holds sweep {} of a plan of {} sweeps ({} variants), others of one of {sweeps} ({variants}): results of two plans",
                t.out.display(),
                t.index,
                t.sweeps,
                t.variants
            )));
        }
        if t.index < next {
            return Err(bad(format!("sweep {} has two results (one in {})", t.index, t.out.display())));
        }
        missing.extend(next..t.index);
        next = t.index + 1;
    }
    missing.extend(next..sweeps);
    if !missing.is_empty() {
        return Err(bad(format!(
            "{} of {sweeps} sweeps have no result yet (plan lines {}): run their trials",
            missing.len(),
            missing.iter().map(|i| (i + 1).to_string()).collect::<Vec<_>>().join(", ")
        )));
    }
    results
        .chunks(variants)
        .map(|row| {
            let t = &row[0].trial;
            if let Some(other) = row.iter().find(|r| {
                r.trial.row != t.row || r.trial.push.duration_s != t.push.duration_s || r.trial.recovery != t.recovery
            }) {
                return Err(bad(format!(
                    "sweeps {} and {} of one row disagree on the row: results of two plans",
                    t.index, other.trial.index
                )));
            }
            let sweeps: Vec<Sweep> = row.iter().map(|r| r.sweep).collect();
            Ok(Row::new(&t.row, &sweeps, &t.push, t.recovery.as_ref()))
        })
        .collect()
}

/// `stride bench collect DIR`: writes `DIR/push_sweep.md` and `DIR/push_sweep.json`, prints the
/// table and draws `DIR/push_sweep.png` (with `tools/push_plot.py`, where it runs).
pub fn collect(dir: &Path) -> Result<(), Failure> {
    let rows = rows(dir)?;
    let table = report(&rows);
    let io = |e: std::io::Error| Failure::Failed(format!("{}: {e}", dir.display()));
    std::fs::write(dir.join("push_sweep.md"), &table).map_err(io)?;
    std::fs::write(dir.join("push_sweep.json"), serde_json::to_string_pretty(&rows).expect("json")).map_err(io)?;
    println!("{table}");
    let _ = Command::new(crate::run::bridge::python(None))
        .arg("tools/push_plot.py")
        .arg(dir.join("push_sweep.json"))
        .status();
    Ok(())
}

/// The table of a robot that steps ([`stepping_report`]) or of one that does not ([`steady_report`]).
fn report(rows: &[Row]) -> String {
    match rows.iter().find_map(|r| r.recovery.as_ref()) {
        Some(recovery) => steady_report(rows, recovery),
        None => stepping_report(rows),
    }
}

/// The table, and per direction the adapted/fixed ratio at each phase and over the worst phase.
fn stepping_report(rows: &[Row]) -> String {
    let mut table = String::from(
        "| direction | push after touchdown [s] | adapt_timing | push at [s] | max recovered impulse [N·s] | walk without a push | trials |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let unpushed = if r.unpushed_survives { "survives" } else { "falls" };
        table += &format!(
            "| {} | {:.2} | {} | {:.3} | {} | {unpushed} | {} |\n",
            r.direction.label(),
            r.after_touchdown_s.unwrap_or(f64::NAN),
            r.adapt_timing.map_or("?", |a| if a { "true" } else { "false" }),
            r.push_at_s,
            r.impulse(),
            r.trials
        );
    }
    let ratio = |on: f64, off: f64| {
        if off > 0.0 { format!("{:.2}", on / off) } else { "undefined (fixed timing recovers nothing)".to_string() }
    };
    for direction in Direction::STEPPING {
        let sel = |adapt: bool| rows.iter().filter(move |r| r.direction == direction && r.adapt_timing == Some(adapt));
        let phases: Vec<String> = sel(true)
            .zip(sel(false))
            .map(|(a, f)| {
                format!(
                    "+{:.2} s: {}",
                    a.after_touchdown_s.unwrap_or(f64::NAN),
                    ratio(a.max_impulse_ns, f.max_impulse_ns)
                )
            })
            .collect();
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

/// The table of a robot that does not step: what its pushes are and what recovered means (no
/// timing adaptation: it has no steps to time), a row per direction and motion with each sweep's
/// first push not recovered and why, and per direction the limits standing and driving.
fn steady_report(rows: &[Row], recovery: &Recovery) -> String {
    let mut table = format!(
        "The robot does not step (its unpushed run counts no step): each push starts at a fixed time into steady motion, not at a gait phase, and step-timing adaptation does not apply (not swept). Recovered: {}.\n\n",
        recovery.describe()
    );
    table += "| direction | motion | push at [s] | max recovered impulse [N·s] | first push not recovered | run without a push | trials |\n|---|---|---|---|---|---|---|\n";
    for r in rows {
        let velocity = r.velocity.unwrap_or(f64::NAN);
        // The variants' first misses, the same ones once with their count.
        let mut misses: Vec<(String, usize)> = Vec::new();
        for m in &r.first_misses {
            let why = m.as_ref().map_or("none".to_string(), |m| m.describe(recovery));
            match misses.iter_mut().find(|(w, _)| *w == why) {
                Some((_, n)) => *n += 1,
                None => misses.push((why, 1)),
            }
        }
        let misses: Vec<String> =
            misses.into_iter().map(|(why, n)| if n > 1 { format!("{why} (×{n})") } else { why }).collect();
        let unpushed = if r.unpushed_survives { "recovers" } else { "fails the test" };
        table += &format!(
            "| {} | {} | {:.3} | {} | {} | {unpushed} | {} |\n",
            r.direction.label(),
            motion(velocity),
            r.push_at_s,
            r.impulse(),
            misses.join("; "),
            r.trials
        );
    }
    table += "\n";
    for direction in Direction::ROLLING {
        let limits: Vec<String> = rows
            .iter()
            .filter(|r| r.direction == direction)
            .map(|r| format!("{} {} N·s", motion(r.velocity.unwrap_or(f64::NAN)), r.impulse()))
            .collect();
        table += &format!("{}: {}\n", direction.label(), limits.join(", "));
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::bench::trial::{FORMAT, Miss, RunCommand, Trial};

    fn key(direction: Direction, adapt_timing: bool) -> RowKey {
        RowKey {
            direction,
            adapt_timing: Some(adapt_timing),
            after_touchdown_s: Some(0.02),
            velocity: None,
            push_at_s: 6.04,
            unpushed_survives: true,
        }
    }

    fn push() -> PushSweep {
        PushSweep { at_s: 6.0, unit: [1.0, 0.0, 0.0], duration_s: 0.1, force_step: 10.0, max_force: 50.0 }
    }

    fn sweep(max_force: f64, at_limit: bool, trials: usize) -> Sweep {
        Sweep { max_force, at_limit, trials, first_miss: None }
    }

    #[test]
    fn a_row_is_the_mean_of_its_perturbed_sweeps() {
        let sweeps = [sweep(110.0, false, 12), sweep(80.0, false, 9), sweep(200.0, true, 20)];
        let row = Row::new(&key(Direction::AwayFromStance, true), &sweeps, &push(), None);
        assert!((row.max_impulse_ns - 13.0).abs() < 1e-12, "{row:?}");
        assert_eq!(row.variant_impulses_ns.len(), 3);
        assert!((row.variant_impulses_ns[1] - 8.0).abs() < 1e-12);
        assert!(!row.at_limit, "one sweep at the limit is not the row at the limit");
        assert_eq!(row.trials, 41);
        let limited = Row::new(&key(Direction::Sagittal, false), &sweeps[2..], &push(), None);
        assert!(limited.at_limit && (limited.max_impulse_ns - 20.0).abs() < 1e-12);
        // A stepping row's JSON has the keys it always had, in their order, no more.
        assert_eq!(
            serde_json::to_string(&limited).unwrap(),
            r#"{"direction":"sagittal","adapt_timing":false,"after_touchdown_s":0.02,"push_at_s":6.04,"max_impulse_ns":20.0,"variant_impulses_ns":[20.0],"at_limit":true,"unpushed_survives":true,"trials":20}"#
        );
    }

    /// The table of a robot that does not step says why there is no timing adaptation and what
    /// recovered means, and each sweep's first push not recovered and why: a fall, or a test failed.
    #[test]
    fn a_table_without_steps_has_motions_and_first_misses() {
        let recovery = Recovery::new(3.0);
        let settled = Settled { speed_error: -0.12, sideways_speed: 0.05, pitch_deg: 0.1, roll_deg: 0.2, heading: 0.0 };
        let steady = |direction: Direction, velocity: f64| RowKey {
            direction,
            adapt_timing: None,
            after_touchdown_s: None,
            velocity: Some(velocity),
            push_at_s: 4.0,
            unpushed_survives: true,
        };
        let miss = |force_n: f64, settled: Option<Settled>| Some(Miss { force_n, settled });
        let sweeps = [
            Sweep { max_force: 100.0, at_limit: false, trials: 11, first_miss: miss(110.0, None) },
            Sweep { max_force: 120.0, at_limit: false, trials: 13, first_miss: miss(130.0, Some(settled)) },
            Sweep { max_force: 110.0, at_limit: false, trials: 12, first_miss: miss(120.0, None) },
            Sweep { max_force: 100.0, at_limit: false, trials: 11, first_miss: miss(110.0, None) },
        ];
        let rows = [
            Row::new(&steady(Direction::Forward, 0.0), &sweeps, &push(), Some(&recovery)),
            Row::new(&steady(Direction::Forward, 1.0), &[sweep(50.0, true, 5)], &push(), Some(&recovery)),
        ];
        assert_eq!(rows[0].first_misses.len(), 4);
        assert!((rows[0].max_impulse_ns - 10.75).abs() < 1e-12, "{:?}", rows[0]);
        let table = report(&rows);
        assert!(table.contains("step-timing adaptation does not apply (not swept)"), "{table}");
        assert!(table.contains("within 0.1 m/s") && table.contains("below 10°"), "{table}");
        assert!(!table.contains("adapt_timing |"), "{table}");
        assert!(
            table.contains("| sagittal, forward | standing | 4.000 | 10.8 (10.0, 12.0, 11.0, 10.0) | 11.0 N·s: fell (×2); 13.0 N·s: forward speed -0.120 m/s off the command; 12.0 N·s: fell | recovers | 47 |"),
            "{table}"
        );
        assert!(
            table.contains("| sagittal, forward | driving at 1.00 m/s | 4.000 | 5.0+ | none | recovers | 5 |"),
            "{table}"
        );
        assert!(
            table.contains(
                "sagittal, forward: standing 10.8 (10.0, 12.0, 11.0, 10.0) N·s, driving at 1.00 m/s 5.0+ N·s"
            ),
            "{table}"
        );
        let json = serde_json::to_value(&rows[0]).unwrap();
        assert!(json.get("adapt_timing").is_none() && json["velocity"] == 0.0, "{json}");
        assert_eq!(json["first_misses"][1]["impulse_ns"], 13.0, "{json}");
    }

    /// Writes the result of sweep `index` of a plan of `sweeps` (two variants a row) into `dir`.
    fn result(dir: &Path, index: usize, sweeps: usize, max_force: f64) {
        let direction = Direction::STEPPING[index / 4 % 3];
        let trial = Trial {
            format: FORMAT,
            index,
            sweeps,
            variants: 2,
            row: key(direction, (index / 2).is_multiple_of(2)),
            run: RunCommand { config: "c.toml".into(), duration_s: 9.0, overrides: vec![] },
            push: push(),
            recovery: None,
            out: dir.join(format!("sweep-{index:03}")),
        };
        let sweep = sweep(max_force, false, 1 + (max_force / 10.0) as usize);
        std::fs::create_dir_all(&trial.out).unwrap();
        let text = serde_json::to_string(&SweepResult { trial: trial.clone(), sweep }).unwrap();
        std::fs::write(trial.out.join(RESULT), text).unwrap();
    }

    /// Results are read in plan order whatever order they finished in; a missing sweep or one of
    /// another plan is an error that names it.
    #[test]
    fn collect_needs_every_sweep_of_one_plan() {
        let dir = std::env::temp_dir().join(format!("stride-bench-collect-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for i in [3, 0, 2] {
            result(&dir, i, 4, 10.0 * i as f64);
        }
        let e = rows(&dir);
        assert!(
            matches!(&e, Err(Failure::BadInput(m)) if m.contains("1 of 4 sweeps") && m.contains("(plan lines 2)")),
            "{e:?}"
        );
        result(&dir, 1, 4, 10.0);
        let rows = rows(&dir).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].variant_impulses_ns, [0.0, 1.0]);
        assert_eq!(rows[1].variant_impulses_ns, [2.0, 3.0]);
        assert_eq!((rows[0].adapt_timing, rows[1].adapt_timing), (Some(true), Some(false)));
        result(&dir, 5, 6, 0.0);
        let e = super::rows(&dir);
        assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("two plans")), "{e:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
