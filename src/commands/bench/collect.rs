//! `stride bench collect DIR`: the sweeps' results (`DIR/*/sweep.json`) merged into the table
//! (`push_sweep.md`, also printed), `push_sweep.json` and the plot. The in-process
//! `stride bench push` ends here too.

use super::Direction;
use super::trial::{RESULT, RowKey, Sweep, SweepResult};
use crate::Failure;
use serde::Serialize;
use std::path::Path;
use std::process::Command;

/// A row of the table: one direction, phase and timing, over its perturbed sweeps.
#[derive(Debug, PartialEq, Serialize)]
pub struct Row {
    pub direction: Direction,
    pub adapt_timing: bool,
    /// Push start after the touchdown [s], and in the run [s].
    pub after_touchdown_s: f64,
    pub push_at_s: f64,
    /// Largest recovered impulse [N·s], every smaller step recovered too (a lower bound when
    /// `at_limit`): the mean over the row's perturbed sweeps, each one's in `variant_impulses_ns`.
    pub max_impulse_ns: f64,
    pub variant_impulses_ns: Vec<f64>,
    /// Every sweep recovered the largest force tried.
    pub at_limit: bool,
    /// Whether the walk without a push survived the same window.
    pub unpushed_survives: bool,
    /// Trials run, over all sweeps.
    pub trials: usize,
}

impl Row {
    /// The row `key` of `sweeps` (one per perturbation) of pushes lasting `duration_s`.
    pub fn new(key: &RowKey, sweeps: &[Sweep], duration_s: f64) -> Row {
        let variant_impulses_ns: Vec<f64> = sweeps.iter().map(|s| s.max_force * duration_s).collect();
        Row {
            direction: key.direction,
            adapt_timing: key.adapt_timing,
            after_touchdown_s: key.after_touchdown_s,
            push_at_s: key.push_at_s,
            max_impulse_ns: variant_impulses_ns.iter().sum::<f64>() / variant_impulses_ns.len().max(1) as f64,
            variant_impulses_ns,
            at_limit: !sweeps.is_empty() && sweeps.iter().all(|s| s.at_limit),
            unpushed_survives: key.unpushed_survives,
            trials: sweeps.iter().map(|s| s.trials).sum(),
        }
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
            if let Some(other) =
                row.iter().find(|r| r.trial.row != t.row || r.trial.push.duration_s != t.push.duration_s)
            {
                return Err(bad(format!(
                    "sweeps {} and {} of one row disagree on the row: results of two plans",
                    t.index, other.trial.index
                )));
            }
            let sweeps: Vec<Sweep> = row.iter().map(|r| r.sweep).collect();
            Ok(Row::new(&t.row, &sweeps, t.push.duration_s))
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

/// The table, and per direction the adapted/fixed ratio at each phase and over the worst phase.
fn report(rows: &[Row]) -> String {
    let mut table = String::from(
        "| direction | push after touchdown [s] | adapt_timing | push at [s] | max recovered impulse [N·s] | walk without a push | trials |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let unpushed = if r.unpushed_survives { "survives" } else { "falls" };
        let variants = if r.variant_impulses_ns.len() > 1 {
            format!(" ({})", r.variant_impulses_ns.iter().map(|v| format!("{v:.1}")).collect::<Vec<_>>().join(", "))
        } else {
            String::new()
        };
        table += &format!(
            "| {} | {:.2} | {} | {:.3} | {:.1}{}{variants} | {unpushed} | {} |\n",
            r.direction.label(),
            r.after_touchdown_s,
            r.adapt_timing,
            r.push_at_s,
            r.max_impulse_ns,
            if r.at_limit { "+" } else { "" },
            r.trials
        );
    }
    let ratio = |on: f64, off: f64| {
        if off > 0.0 { format!("{:.2}", on / off) } else { "undefined (fixed timing recovers nothing)".to_string() }
    };
    for direction in Direction::ALL {
        let sel = |adapt: bool| rows.iter().filter(move |r| r.direction == direction && r.adapt_timing == adapt);
        let phases: Vec<String> = sel(true)
            .zip(sel(false))
            .map(|(a, f)| format!("+{:.2} s: {}", a.after_touchdown_s, ratio(a.max_impulse_ns, f.max_impulse_ns)))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::bench::trial::{FORMAT, PushSweep, RunCommand, Trial};

    fn key(direction: Direction, adapt_timing: bool) -> RowKey {
        RowKey { direction, adapt_timing, after_touchdown_s: 0.02, push_at_s: 6.04, unpushed_survives: true }
    }

    #[test]
    fn a_row_is_the_mean_of_its_perturbed_sweeps() {
        let sweeps = [
            Sweep { max_force: 110.0, at_limit: false, trials: 12 },
            Sweep { max_force: 80.0, at_limit: false, trials: 9 },
            Sweep { max_force: 200.0, at_limit: true, trials: 20 },
        ];
        let row = Row::new(&key(Direction::AwayFromStance, true), &sweeps, 0.1);
        assert!((row.max_impulse_ns - 13.0).abs() < 1e-12, "{row:?}");
        assert_eq!(row.variant_impulses_ns.len(), 3);
        assert!((row.variant_impulses_ns[1] - 8.0).abs() < 1e-12);
        assert!(!row.at_limit, "one sweep at the limit is not the row at the limit");
        assert_eq!(row.trials, 41);
        let limited = Row::new(&key(Direction::Sagittal, false), &sweeps[2..], 0.1);
        assert!(limited.at_limit && (limited.max_impulse_ns - 20.0).abs() < 1e-12);
    }

    /// Writes the result of sweep `index` of a plan of `sweeps` (two variants a row) into `dir`.
    fn result(dir: &Path, index: usize, sweeps: usize, max_force: f64) {
        let direction = Direction::ALL[index / 4 % 3];
        let trial = Trial {
            format: FORMAT,
            index,
            sweeps,
            variants: 2,
            row: key(direction, (index / 2).is_multiple_of(2)),
            run: RunCommand { config: "c.toml".into(), duration_s: 9.0, overrides: vec![] },
            push: PushSweep { at_s: 6.0, unit: [1.0, 0.0, 0.0], duration_s: 0.1, force_step: 10.0, max_force: 50.0 },
            out: dir.join(format!("sweep-{index:03}")),
        };
        let sweep = Sweep { max_force, at_limit: false, trials: 1 + (max_force / 10.0) as usize };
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
        assert!(rows[0].adapt_timing && !rows[1].adapt_timing);
        result(&dir, 5, 6, 0.0);
        let e = super::rows(&dir);
        assert!(matches!(&e, Err(Failure::BadInput(m)) if m.contains("two plans")), "{e:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
