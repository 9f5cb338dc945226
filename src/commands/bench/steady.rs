//! The rows of a robot that does not step (the wheel-legged humanoid on its wheels): its
//! unpushed run's `steps` counter never moves, so there is no touchdown to push after, no stance
//! foot to push towards and no step timing to adapt (`adapt_timing` is not swept: the table says
//! so). Each push starts at `--at`, a fixed time into steady motion: standing, and driving
//! straight at `--velocity`; in the heading frame forward, backward, left and right.
//!
//! Recovered means more than staying up ([`Recovery`]): the robot must also be back upright at
//! the commanded speed by `--settle` after the push, which the trial's telemetry tells.

use super::{Direction, PushBenchOptions, RowKey, Setting, references, telemetry_columns};
use crate::Failure;
use serde::{Deserialize, Serialize};
use std::path::Path;
use stride_core::config::load_run_config;

/// Largest |mean forward speed − mean commanded forward speed| of a recovered push [m/s].
pub const SPEED_TOLERANCE: f64 = 0.1;
/// Largest mean |pitch| and mean |roll| of a recovered push [°].
pub const TILT_TOLERANCE_DEG: f64 = 10.0;
/// Length of the window the means are taken over, ending `--settle` after the push [s].
pub const WINDOW_S: f64 = 0.5;

/// The test of a push recovered, besides staying up: over `window_s` after the push's end, the
/// base's mean forward speed (world velocity along its heading) within `speed_tolerance` [m/s] of
/// the mean commanded one (`cmd_vx`), and its mean |pitch| and mean |roll| below
/// `tilt_tolerance_deg`. The sideways speed is reported, not tested: a wheeled robot's planner
/// ignores a sideways command, and after a sideways push its base sways over the wheels (roll).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recovery {
    /// [from, to] after the push's end [s].
    pub window_s: [f64; 2],
    pub speed_tolerance: f64,
    pub tilt_tolerance_deg: f64,
}

/// What the [`Recovery`] test sees over a window of a run: means over its ticks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settled {
    /// Forward speed less the commanded one [m/s].
    pub speed_error: f64,
    /// Sideways speed (heading frame, to the left) [m/s].
    pub sideways_speed: f64,
    /// Mean |pitch| and |roll| [°] (Z-Y-X angles of the base's quaternion).
    pub pitch_deg: f64,
    pub roll_deg: f64,
    /// Heading (the base's yaw) [rad].
    pub heading: f64,
}

impl Settled {
    /// The means over the ticks at `[from, to]` s of a run's `telemetry.csv`.
    pub fn over(telemetry: &Path, from: f64, to: f64) -> Result<Settled, Failure> {
        let names = ["t", "cmd_vx", "base_vx", "base_vy", "base_qx", "base_qy", "base_qz", "base_qw"];
        let names: Vec<String> = names.map(str::to_string).into();
        let rows = telemetry_columns(telemetry, &names, "for the test of recovery")?;
        let window: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] >= from && r[0] <= to).collect();
        if window.is_empty() {
            let last = rows.last().map_or(0.0, |r| r[0]);
            return Err(Failure::Failed(format!(
                "{}: no tick at [{from:.3}, {to:.3}] s (the log ends at {last:.3} s)",
                telemetry.display()
            )));
        }
        let n = window.len() as f64;
        let mean = |f: &dyn Fn(&[f64]) -> f64| window.iter().map(|r| f(r)).sum::<f64>() / n;
        let angles = |r: &[f64]| {
            let (x, y, z, w) = (r[4], r[5], r[6], r[7]);
            let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
            let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
            let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
            (roll, pitch, yaw)
        };
        let along = |r: &[f64], left: bool| {
            let (s, c) = angles(r).2.sin_cos();
            if left { -s * r[2] + c * r[3] } else { c * r[2] + s * r[3] }
        };
        Ok(Settled {
            speed_error: mean(&|r| along(r, false) - r[1]),
            sideways_speed: mean(&|r| along(r, true)),
            pitch_deg: mean(&|r| angles(r).1.abs()).to_degrees(),
            roll_deg: mean(&|r| angles(r).0.abs()).to_degrees(),
            heading: mean(&|r| angles(r).2.sin()).atan2(mean(&|r| angles(r).2.cos())),
        })
    }
}

impl Recovery {
    /// The test with this module's tolerances, over the last [`WINDOW_S`] of `settle_s` after the push.
    pub fn new(settle_s: f64) -> Recovery {
        Recovery {
            window_s: [settle_s - WINDOW_S, settle_s],
            speed_tolerance: SPEED_TOLERANCE,
            tilt_tolerance_deg: TILT_TOLERANCE_DEG,
        }
    }

    /// Whether the numbers make a test of a push ending at `push_end` [s] in a run of `duration` [s].
    pub fn check(&self, push_end: f64, duration: f64) -> Result<(), String> {
        let [from, to] = self.window_s;
        let finite = [from, to, self.speed_tolerance, self.tilt_tolerance_deg].iter().all(|x| x.is_finite());
        if !(finite && from >= 0.0 && from < to && self.speed_tolerance > 0.0 && self.tilt_tolerance_deg > 0.0) {
            return Err("needs 0 ≤ window_s[0] < window_s[1] and tolerances > 0".into());
        }
        // The run's last tick is at its duration, up to rounding.
        if push_end + to > duration + 1e-6 {
            return Err(format!("the window ends at {:.3} s, after the run's {duration} s", push_end + to));
        }
        Ok(())
    }

    /// What the test sees in `telemetry` after a push ending at `push_end` [s].
    pub fn settled(&self, telemetry: &Path, push_end: f64) -> Result<Settled, Failure> {
        Settled::over(telemetry, push_end + self.window_s[0], push_end + self.window_s[1])
    }

    /// What of `s` fails the test (nothing: it passes).
    pub fn failures(&self, s: &Settled) -> Vec<String> {
        let mut failed = Vec::new();
        // NaN (no telemetry value) fails.
        if s.speed_error.is_nan() || s.speed_error.abs() > self.speed_tolerance {
            // Three decimals: a miss by a millimetre per second must not read as within 0.10.
            failed.push(format!("forward speed {:+.3} m/s off the command", s.speed_error));
        }
        for (what, deg) in [("pitch", s.pitch_deg), ("roll", s.roll_deg)] {
            if deg.is_nan() || deg >= self.tilt_tolerance_deg {
                failed.push(format!("{what} {deg:.1}°"));
            }
        }
        failed
    }

    pub fn holds(&self, s: &Settled) -> bool {
        self.failures(s).is_empty()
    }

    /// The test in words, for the table.
    pub fn describe(&self) -> String {
        format!(
            "no fall, and over [{:.1}, {:.1}] s after the push's end the base's mean forward speed within {} m/s of the command's and its mean |pitch| and |roll| below {}° (the sideways speed is not tested)",
            self.window_s[0], self.window_s[1], self.speed_tolerance, self.tilt_tolerance_deg
        )
    }
}

/// A row's motion in words: `standing`, `driving at 1.00 m/s`.
pub fn motion(velocity: f64) -> String {
    if velocity == 0.0 { "standing".to_string() } else { format!("driving at {velocity:.2} m/s") }
}

/// The overrides of a motion: straight at `velocity` [m/s] from the walk phase on, no velocity
/// or height changes (after the options' overrides, so the row is what its label says).
fn motion_overrides(velocity: f64) -> Vec<String> {
    vec![
        format!("scenario.walk.velocity=[{velocity:?}, 0.0, 0.0]"),
        "scenario.walk.changes=[]".to_string(),
        "scenario.height.changes=[]".to_string(),
    ]
}

/// The rows of a robot that does not step: standing, and driving straight at `--velocity` (by
/// default the config's forward velocity; no driving row when that is 0), each pushed at `--at`.
/// The unpushed runs must be in steady motion by then ([`Recovery`]'s test over the
/// [`WINDOW_S`] before the push), and their heading there is the push's.
pub(super) fn settings(o: &PushBenchOptions) -> Result<Vec<Setting>, Failure> {
    if o.settle_s <= WINDOW_S {
        return Err(Failure::BadInput(format!(
            "--settle {} s: a robot that does not step must be back at the commanded speed by then, averaged over the last {WINDOW_S} s: needs more than {WINDOW_S} s",
            o.settle_s
        )));
    }
    let velocity = match o.velocity {
        Some(v) => v,
        None => {
            let loaded = load_run_config(&o.config, &o.overrides).map_err(|e| Failure::BadInput(e.to_string()))?;
            loaded.config.scenario.walk.velocity[0]
        }
    };
    if !velocity.is_finite() {
        return Err(Failure::BadInput(format!("--velocity must be finite (got {velocity})")));
    }
    let velocities: Vec<f64> = if velocity == 0.0 { vec![0.0] } else { vec![0.0, velocity] };
    eprintln!(
        "the robot does not step (its unpushed run to {:.1} s counts no step): pushes start at {:.3} s into steady motion, not at a gait phase (--offsets do not apply), and step-timing adaptation does not apply (not swept)",
        o.at_s + 0.5,
        o.at_s
    );
    let recovery = Recovery::new(o.settle_s);
    let settings: Vec<(String, Vec<String>)> =
        velocities.iter().map(|&v| (format!("unpushed run, {}", motion(v)), motion_overrides(v))).collect();
    let (at, duration) = (o.at_s, o.at_s + o.duration_s + o.settle_s);
    let references = references(o, "unpushed runs", &settings, duration, Some(&recovery), |log| {
        Settled::over(log, at - WINDOW_S, at)
    })?;
    for (&v, (survives, steady)) in velocities.iter().zip(&references) {
        eprintln!(
            "{:>20}: before the push, heading {:.3} rad, forward speed {:+.3} m/s off the command, pitch {:.2}°, roll {:.2}°; the unpushed run {}",
            motion(v),
            steady.heading,
            steady.speed_error,
            steady.pitch_deg,
            steady.roll_deg,
            if *survives { "passes the test of recovery" } else { "fails the test of recovery" }
        );
        let failed = recovery.failures(steady);
        if !failed.is_empty() {
            return Err(Failure::Failed(format!(
                "{}: the unpushed run is not in steady motion over the {WINDOW_S} s before --at {at} s ({}): push later",
                motion(v),
                failed.join(", ")
            )));
        }
    }
    Ok(velocities
        .iter()
        .zip(&references)
        .map(|(&v, (survives, steady))| Setting {
            row: RowKey {
                direction: Direction::Forward,
                adapt_timing: None,
                after_touchdown_s: None,
                velocity: Some(v),
                push_at_s: at,
                unpushed_survives: *survives,
            },
            extra: motion_overrides(v),
            yaw: steady.heading,
            stance_side: 0.0,
            recovery: Some(recovery.clone()),
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::super::takes_steps;
    use super::super::tests::{scratch, write_log};
    use super::*;
    use stride_core::robot::Robot;

    /// A log of the wheel-legged humanoid driving along `yaw` = 0.4 rad, commanded 1 m/s, its
    /// step counter still: at 1 m/s and 2° of pitch until 5 s, then 0.85 m/s (and 0.05 m/s to
    /// the left) and from 7 s pitched 12° forward.
    fn drive_log(path: &Path) {
        let robot = Robot::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/wheel_legged_humanoid")).unwrap();
        let yaw = 0.4f64;
        write_log(&robot, path, |t, set| {
            let (forward, left) = if t < 5.0 { (1.0, 0.0) } else { (0.85, 0.05) };
            let pitch = if t < 7.0 { 2f64.to_radians() } else { 12f64.to_radians() };
            let (s, c) = yaw.sin_cos();
            set("cmd_vx", 1.0);
            set("base_vx", c * forward - s * left);
            set("base_vy", s * forward + c * left);
            // Yaw about z, then pitch about the turned y axis.
            let ((sz, cz), (sy, cy)) = ((yaw / 2.0).sin_cos(), (pitch / 2.0).sin_cos());
            for (name, x) in [("base_qw", cz * cy), ("base_qx", -sz * sy), ("base_qy", cz * sy), ("base_qz", sz * cy)] {
                set(name, x);
            }
        });
    }

    /// The window's means are the base's speed along its heading against the command, and its
    /// tilt; the test passes or fails on them, and says which of them failed.
    #[test]
    fn the_test_of_recovery_reads_speed_and_tilt_from_the_log() {
        let dir = scratch("steady");
        let log = dir.join("telemetry.csv");
        drive_log(&log);
        assert!(!takes_steps(&log).unwrap(), "a drive's step counter does not move");
        let recovery = Recovery::new(3.0);
        assert_eq!(recovery.window_s, [2.5, 3.0]);
        // Pushed from 1.0 to 1.1 s: the window is [3.6, 4.1] s, at the command.
        let s = recovery.settled(&log, 1.1).unwrap();
        assert!(s.speed_error.abs() < 1e-9 && s.sideways_speed.abs() < 1e-9, "{s:?}");
        assert!((s.pitch_deg - 2.0).abs() < 1e-9 && s.roll_deg.abs() < 1e-9 && (s.heading - 0.4).abs() < 1e-9, "{s:?}");
        assert!(recovery.holds(&s));
        // [5.5, 6.0] s: 0.15 m/s slow (the sideways 0.05 m/s is reported, not tested).
        let s = recovery.settled(&log, 3.0).unwrap();
        assert!((s.speed_error + 0.15).abs() < 1e-9 && (s.sideways_speed - 0.05).abs() < 1e-9, "{s:?}");
        assert_eq!(recovery.failures(&s), ["forward speed -0.150 m/s off the command"]);
        // [7.0, 7.5] s: tilted too.
        let s = recovery.settled(&log, 4.5).unwrap();
        assert_eq!(recovery.failures(&s), ["forward speed -0.150 m/s off the command", "pitch 12.0°"]);
        // A window past the log's end is an error, not a pass.
        let e = recovery.settled(&log, 6.0);
        assert!(matches!(&e, Err(Failure::Failed(m)) if m.contains("no tick at [8.500, 9.000] s")), "{e:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_motion_is_standing_or_driving_straight() {
        assert_eq!(motion(0.0), "standing");
        assert_eq!(motion(1.0), "driving at 1.00 m/s");
        assert_eq!(
            motion_overrides(-0.5),
            ["scenario.walk.velocity=[-0.5, 0.0, 0.0]", "scenario.walk.changes=[]", "scenario.height.changes=[]"]
        );
        assert!(Recovery::new(3.0).check(6.1, 9.1).is_ok());
        assert!(Recovery::new(3.0).check(6.1, 9.0).is_err());
    }
}
