//! Statistics of a run, gathered from the telemetry stream, and the
//! `summary.json` they become.

use serde::Serialize;
use stride_core::config::run::PushConfig;
use stride_core::control::Phase;
use stride_core::scheduler::telemetry::TelemetrySample;

/// A phase of the scenario as it happened.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PhaseSpan {
    pub name: &'static str,
    pub start_s: f64,
    pub end_s: f64,
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Stand => "stand",
        Phase::StepInPlace => "step_in_place",
        Phase::Walk => "walk",
    }
}

/// Accumulated over the telemetry stream (on the consumer thread).
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    /// (t, base x, base y) at every tick.
    pub track: Vec<(f64, f64, f64)>,
    pub phases: Vec<PhaseSpan>,
    /// Times at which the step counter advanced.
    pub step_times: Vec<f64>,
    last_steps: u64,
    pub last_time: f64,
}

/// `min`, `mean`, `max` of a list.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Spread {
    pub min: f64,
    pub mean: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(xs: &[f64]) -> Option<Spread> {
        if xs.is_empty() {
            return None;
        }
        let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Spread { min, mean: xs.iter().sum::<f64>() / xs.len() as f64, max })
    }
}

/// Walking figures: over the last `window` seconds of walking.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WalkSummary {
    pub window_s: [f64; 2],
    /// Mean base velocity `[v_x, v_y]` (world) = displacement / time over the window.
    pub mean_velocity: [f64; 2],
    /// Largest lateral (world y) excursion from the window's start.
    pub lateral_drift_m: f64,
    pub steps: usize,
    pub step_duration_s: Option<Spread>,
    /// Every step's duration, in order: `[t_end, duration]`.
    pub step_durations: Vec<[f64; 2]>,
}

/// One scripted push and whether the robot recovered.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PushSummary {
    pub at_s: f64,
    pub force_n: [f64; 3],
    pub duration_s: f64,
    pub impulse_ns: f64,
    pub recovered: bool,
}

impl RunStats {
    pub fn record(&mut self, s: &TelemetrySample) {
        self.track.push((s.time, s.q[0], s.q[1]));
        let name = phase_name(s.phase);
        match self.phases.last_mut() {
            Some(p) if p.name == name => p.end_s = s.time,
            _ => self.phases.push(PhaseSpan { name, start_s: s.time, end_s: s.time }),
        }
        if s.steps > self.last_steps {
            self.step_times.push(s.time);
            self.last_steps = s.steps;
        }
        self.last_time = s.time;
    }

    /// Walking over the last `window` seconds of the walk phase (or of the run).
    pub fn walk(&self, window: f64) -> Option<WalkSummary> {
        let walk = self.phases.iter().rev().find(|p| p.name == "walk")?;
        let start = (walk.end_s - window).max(walk.start_s);
        let end = walk.end_s;
        let in_window: Vec<&(f64, f64, f64)> = self.track.iter().filter(|(t, _, _)| *t >= start && *t <= end).collect();
        let (first, last) = (in_window.first()?, in_window.last()?);
        let dt = (last.0 - first.0).max(1e-9);
        let lateral = in_window.iter().map(|(_, _, y)| (y - first.2).abs()).fold(0.0, f64::max);
        let durations: Vec<[f64; 2]> = self.step_times.windows(2).map(|w| [w[1], w[1] - w[0]]).collect();
        let in_walk: Vec<f64> = durations.iter().filter(|d| d[0] >= start && d[0] <= end).map(|d| d[1]).collect();
        Some(WalkSummary {
            window_s: [first.0, last.0],
            mean_velocity: [(last.1 - first.1) / dt, (last.2 - first.2) / dt],
            lateral_drift_m: lateral,
            steps: self.step_times.len(),
            step_duration_s: Spread::of(&in_walk),
            step_durations: durations,
        })
    }

    /// Each push, recovered when the robot had not fallen 2 s after it ended
    /// (or by the end of the run).
    pub fn pushes(&self, pushes: &[PushConfig], fall_time: Option<f64>) -> Vec<PushSummary> {
        pushes
            .iter()
            .map(|p| {
                let f = p.force_n;
                let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                let deadline = p.at_s + p.duration_s + 2.0;
                let recovered = self.last_time >= p.at_s + p.duration_s && fall_time.is_none_or(|t| t > deadline);
                PushSummary {
                    at_s: p.at_s,
                    force_n: f,
                    duration_s: p.duration_s,
                    impulse_ns: norm * p.duration_s,
                    recovered,
                }
            })
            .collect()
    }
}
