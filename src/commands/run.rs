//! `stride run CONFIG`: the controller against the MuJoCo bridge (started
//! here as a child process) or an external bridge, over zenoh, writing a run
//! folder: the effective config, the telemetry log, `summary.json`, the
//! bridge's log.
//!
//! The loop is the scheduler's tick: **read** the state (waiting at most the
//! watchdog time) → **update** (the controller's stages) → **write** the
//! command; telemetry leaves through a queue to another thread.

use crate::Failure;
use crate::run::{bridge::BridgeProcess, folder, log, registry, summary::RunStats};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use stride_core::config::run::{BridgeKind, BridgeMode, SessionMode, TransportConfig};
use stride_core::config::{LoadedConfig, load_run_config};
use stride_core::control::Stage;
use stride_core::scheduler::safety::Fault;
use stride_core::scheduler::telemetry::telemetry_queue;
use stride_core::scheduler::{Controller, Scenario, build_controller};
use stride_core::wire::{self, State};
use stride_zenoh::zenoh::Wait;
use stride_zenoh::{
    BridgeLink, CmdVelSubscriber, ConfigQueryable, Keys, TelemetryPublisher, TransportError,
    open_session_on_free_ports, wants_free_port,
};

/// Options of `stride run`.
pub struct RunOptions {
    pub config: PathBuf,
    pub overrides: Vec<String>,
    pub duration: Option<f64>,
    pub realtime: bool,
    pub viewer: bool,
    pub out: Option<PathBuf>,
    pub quiet: bool,
}

/// Why the loop ended.
enum End {
    Completed,
    Interrupted,
    Faulted,
}

pub fn run(opts: RunOptions) -> Result<(), Failure> {
    let mut overrides = opts.overrides.clone();
    if opts.realtime {
        overrides.push("bridge.mode=\"realtime\"".into());
    }
    if let Some(d) = opts.duration {
        overrides.push(format!("duration_s={d}"));
    }
    let loaded = load_run_config(&opts.config, &overrides).map_err(|e| Failure::BadInput(e.to_string()))?;
    let (mut controller, _loader) = build_controller(&loaded).map_err(|e| Failure::BadInput(e.to_string()))?;
    let dir = folder::create(opts.out.as_deref(), &opts.config)
        .map_err(|e| Failure::Failed(format!("cannot create the run folder: {e}")))?;
    std::fs::write(dir.join("config.toml"), &loaded.text)
        .map_err(|e| Failure::Failed(format!("cannot save the config: {e}")))?;
    let outcome = run_loop(&loaded, &mut controller, &dir, &opts);
    let (end, stats, extra) = match outcome {
        Ok(x) => x,
        Err(e) => {
            controller.enter_safe_mode(Fault {
                tick: controller.ticks,
                time_s: 0.0,
                source: "run".into(),
                message: e.clone(),
            });
            (End::Faulted, RunStats::default(), json!({}))
        }
    };
    controller.stop();
    let summary = summarize(&loaded, &controller, &stats, &extra);
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary).expect("json"))
        .map_err(|e| Failure::Failed(format!("cannot write summary.json: {e}")))?;
    write_report(&loaded, &dir, opts.quiet);
    if !opts.quiet {
        eprintln!("run folder: {}", dir.display());
    }
    match end {
        End::Completed if controller.faults.is_empty() => Ok(()),
        End::Interrupted => Err(Failure::Failed(format!("interrupted; run folder {}", dir.display()))),
        _ => {
            let why = controller
                .faults
                .iter()
                .map(|f| format!("[{:.3} s] {}: {}", f.time_s, f.source, f.message))
                .collect::<Vec<_>>()
                .join("; ");
            Err(Failure::Failed(format!("run failed, safe mode: {why}; run folder {}", dir.display())))
        }
    }
}

/// The plots of the run folder (`report/`), by `tools/report.py`; a missing
/// Python or plotting library only costs the plots, never the run's data.
fn write_report(loaded: &LoadedConfig, dir: &Path, quiet: bool) {
    let script = ["tools/report.py", concat!(env!("CARGO_MANIFEST_DIR"), "/tools/report.py")]
        .into_iter()
        .map(PathBuf::from)
        .find(|p| p.is_file());
    let Some(script) = script else { return };
    let python = crate::run::bridge::python(loaded.config.bridge.python.as_deref());
    match std::process::Command::new(&python).arg(&script).arg(dir).stdout(std::process::Stdio::null()).status() {
        Ok(s) if s.success() => {}
        Ok(s) if !quiet => eprintln!("warning: the report script failed ({s}); the run's data is complete"),
        Err(e) if !quiet => eprintln!("warning: cannot run {} for the report: {e}", python.display()),
        _ => {}
    }
}

/// The endpoint the bridge connects to: the first one the controller listens on (`t`: the
/// transport as opened, with concrete ports).
fn bridge_endpoint(t: &TransportConfig) -> Result<String, String> {
    t.listen
        .first()
        .or(t.connect.first())
        .cloned()
        .ok_or_else(|| "transport has no listen or connect endpoint for the bridge".into())
}

/// Tilt of the base from upright (angle between its z axis and the world's).
fn tilt(q: &[f64]) -> f64 {
    let r = stride_core::spatial::quat_to_matrix(q[3], q[4], q[5], q[6]);
    r[(2, 2)].clamp(-1.0, 1.0).acos()
}

/// **read**: the next state, waiting at most `wait` — or only `watchdog`
/// once the bridge is gone (its process exited or its liveliness token vanished).
fn read_state(
    link: &mut BridgeLink,
    state: &mut State,
    bridge: &mut Option<BridgeProcess>,
    wait: Duration,
    watchdog: Duration,
    tick: u64,
    time_s: f64,
) -> Result<(), Fault> {
    let start = Instant::now();
    let fault = |message: String| Fault { tick, time_s, source: "watchdog".into(), message };
    loop {
        match link.recv_state(state, watchdog) {
            Ok(()) => return Ok(()),
            Err(TransportError::Timeout(_)) => {
                if let Some(status) = bridge.as_mut().and_then(|b| b.exited()) {
                    return Err(fault(format!(
                        "no state from the bridge within {} ms: its process exited ({status})",
                        watchdog.as_millis()
                    )));
                }
                if !link.bridge_alive() {
                    return Err(fault(format!(
                        "no state from the bridge within {} ms: its liveliness token is gone",
                        watchdog.as_millis()
                    )));
                }
                if start.elapsed() >= wait {
                    return Err(fault(format!(
                        "no state from the bridge within {} ms (it is still alive)",
                        wait.as_millis()
                    )));
                }
            }
            Err(e) => return Err(Fault { tick, time_s, source: "transport".into(), message: e.to_string() }),
        }
    }
}

type LoopResult = Result<(End, RunStats, serde_json::Value), String>;

fn run_loop(loaded: &LoadedConfig, controller: &mut Controller, dir: &Path, opts: &RunOptions) -> LoopResult {
    let cfg = &loaded.config;
    // Lifecycle `start` before anything else is opened; a failure is already a recorded fault.
    if controller.start().is_err() {
        return Ok((End::Faulted, RunStats::default(), json!({})));
    }
    let robot = controller.robot.clone();
    let free_port = cfg.transport.mode == SessionMode::Peer && cfg.transport.listen.iter().any(|e| wants_free_port(e));
    if free_port && cfg.bridge.kind == BridgeKind::External && cfg.transport.connect.is_empty() {
        return Err(format!(
            "an external bridge must know where to connect, and transport.listen {:?} is a port chosen at start: pin one (e.g. tcp/127.0.0.1:7447)",
            cfg.transport.listen
        ));
    }
    // On a port of its own, a run gets an id of its own too: runs side by side never share keys.
    let id = match &cfg.bridge.id {
        Some(id) => id.clone(),
        None if free_port => format!("{}-{}", robot.name, std::process::id()),
        None => robot.name.clone(),
    };
    let (session, transport) =
        open_session_on_free_ports(&cfg.transport).map_err(|e| format!("cannot open the zenoh session: {e}"))?;
    let keys = Keys::of(&transport, &id);
    let entry = registry::RunEntry {
        id: id.clone(),
        key_prefix: transport.key_prefix.clone(),
        endpoints: if transport.mode == SessionMode::Peer { transport.listen.clone() } else { Vec::new() },
        robot: robot.name.clone(),
        config: loaded.path.display().to_string(),
        run_folder: std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf()).display().to_string(),
        pid: std::process::id(),
        started_unix_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0),
    };
    // Removed when the run ends (dropped with this function's locals, also on a panic).
    let registration = if entry.endpoints.is_empty() {
        None
    } else {
        let reg_dir = registry::dir();
        match registry::register(&reg_dir, &entry) {
            Ok(r) => Some(r),
            Err(e) => {
                eprintln!("warning: cannot register the run in {}: {e}; monitors need --connect", reg_dir.display());
                None
            }
        }
    };
    if !opts.quiet {
        let registered = registration.as_ref().map(|r| format!(" (registered in {})", r.path().display()));
        eprintln!("robot id {id}, listening on {}{}", entry.endpoints.join(", "), registered.unwrap_or_default());
    }
    let _config_service = ConfigQueryable::declare(&session, &keys, &loaded.text).map_err(|e| e.to_string())?;
    let cmd_vel = CmdVelSubscriber::declare(&session, &keys).map_err(|e| e.to_string())?;
    let publisher = TelemetryPublisher::declare(&session, &keys, 64).map_err(|e| e.to_string())?;
    let names: Vec<String> = robot.model.actuated_joint_names().map(str::to_string).collect();
    let schema = wire::schema_hash(&names);
    let mut link = BridgeLink::open(&session, keys.clone(), Some(schema), 4).map_err(|e| e.to_string())?;

    let duration = cfg.duration_s;
    let mut bridge = match cfg.bridge.kind {
        BridgeKind::Mujoco => {
            let endpoint = bridge_endpoint(&transport)?;
            Some(
                BridgeProcess::spawn(cfg, &robot, &id, &endpoint, duration, opts.viewer, &dir.join("bridge.log"))
                    .map_err(|e| format!("cannot start the MuJoCo bridge: {e}"))?,
            )
        }
        BridgeKind::External => None,
    };
    // The bridge announces itself (robot, joints in order); check before the first tick.
    let info = {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            match link.bridge_info(Duration::from_millis(500)) {
                Ok(info) => break info,
                Err(_) if Instant::now() < deadline => {
                    if let Some(status) = bridge.as_mut().and_then(|b| b.exited()) {
                        return Err(format!(
                            "the MuJoCo bridge exited ({status}) before it was ready; see {}",
                            dir.join("bridge.log").display()
                        ));
                    }
                }
                Err(e) => return Err(format!("no bridge answered on {} within 60 s: {e}", keys.bridge_info())),
            }
        }
    };
    if info.joint_names != names {
        return Err(format!("the bridge's joints {:?} differ from the robot's {:?}", info.joint_names, names));
    }

    let stage_names: Vec<String> =
        std::iter::once("dynamics".to_string()).chain(controller.stages.iter().map(|s| s.name.clone())).collect();
    let (mut queue, sink) = telemetry_queue(256, &controller.telemetry_template());
    let stop = Arc::new(AtomicBool::new(false));
    let publish_every = ((cfg.rate_hz / cfg.telemetry.publish_hz).round() as u64).max(1);
    let consumer = log::spawn(
        sink,
        &dir.join("telemetry.csv"),
        log::channels(&robot, &stage_names),
        Some(publisher),
        publish_every,
        RunStats::default(),
        stop.clone(),
    )
    .map_err(|e| format!("cannot write the telemetry log: {e}"))?;

    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Release));
    }
    let progress = (!opts.quiet && cfg.bridge.mode == BridgeMode::Lockstep).then(|| {
        let bar = ProgressBar::new((duration * 1000.0) as u64);
        bar.set_style(
            ProgressStyle::with_template("{spinner} sim {pos:>6}/{len} ms [{bar:30}] {per_sec} {msg}")
                .expect("template")
                .progress_chars("=> "),
        );
        bar
    });

    let wall_start = Instant::now();
    let scenario = Scenario::new(cfg.scenario.clone());
    let watchdog = Duration::from_secs_f64(cfg.bridge.watchdog_ms / 1000.0);
    let wait = match cfg.bridge.mode {
        BridgeMode::Lockstep => {
            Duration::from_secs_f64(cfg.bridge.lockstep_timeout_ms.max(cfg.bridge.watchdog_ms) / 1000.0)
        }
        BridgeMode::Realtime => watchdog,
    };
    let mut state = State::with_dims(robot.model.nq, robot.model.nv, robot.joints.len(), 0);
    let mut fell_at: Option<f64> = None;
    let mut safe_since: Option<f64> = None;
    let mut last_time = 0.0;
    let fault_key = format!("{}/controller/event", keys.root);
    let mut faults_published = 0;
    let end = loop {
        if interrupted.load(Ordering::Acquire) {
            break End::Interrupted;
        }
        if let Err(fault) = read_state(&mut link, &mut state, &mut bridge, wait, watchdog, controller.ticks, last_time)
        {
            controller.enter_safe_mode(fault);
            break End::Faulted;
        }
        last_time = state.stamp;
        let live = cmd_vel
            .latest()
            .filter(|(_, age)| *age < Duration::from_millis(500))
            .map(|(v, _)| [v.vx, v.vy, v.yaw_rate]);
        let operator = scenario.operator_at(state.stamp, live);
        controller.update(&state, operator);
        let cmd = &mut controller.frame.command;
        cmd.answers_tick = state.tick;
        cmd.stamp = state.stamp;
        cmd.schema = schema;
        if let Err(e) = link.send_command(cmd) {
            controller.enter_safe_mode(Fault {
                tick: controller.ticks,
                time_s: state.stamp,
                source: "transport".into(),
                message: e.to_string(),
            });
        }
        queue.push(|s| controller.fill_telemetry(&state, &operator, s));
        if controller.faults.len() > faults_published {
            // A fault (rare, the run is ending): tell monitors why.
            for f in &controller.faults[faults_published..] {
                let _ = session.put(&fault_key, format!("[{:.3} s] {}: {}", f.time_s, f.source, f.message)).wait();
            }
            faults_published = controller.faults.len();
        }
        if fell_at.is_none()
            && !cfg.bridge.fixed_base
            && (state.q[2] < cfg.safety.min_base_height || tilt(&state.q) > cfg.safety.max_tilt)
        {
            fell_at = Some(state.stamp);
            controller.enter_safe_mode(Fault {
                tick: controller.ticks,
                time_s: state.stamp,
                source: "fall".into(),
                message: format!("the robot fell (base height {:.3} m, tilt {:.2} rad)", state.q[2], tilt(&state.q)),
            });
        }
        if let Some(bar) = &progress
            && controller.ticks.is_multiple_of(100)
        {
            bar.set_position((state.stamp * 1000.0) as u64);
        }
        if controller.safe_mode {
            // Let the damping command reach the motors, then stop.
            let since = *safe_since.get_or_insert(state.stamp);
            if state.stamp - since >= 0.1 {
                break End::Faulted;
            }
        }
        if state.stamp + 0.5 / cfg.rate_hz >= duration {
            break End::Completed;
        }
    };
    if let Some(bar) = &progress {
        bar.finish_and_clear();
    }
    for f in &controller.faults[faults_published..] {
        let _ = session.put(&fault_key, format!("[{:.3} s] {}: {}", f.time_s, f.source, f.message)).wait();
    }
    stop.store(true, Ordering::Release);
    let stats = consumer
        .join()
        .map_err(|_| "the telemetry thread panicked".to_string())?
        .map_err(|e| format!("telemetry log: {e}"))?;
    let link_stats = link.stats();
    drop(link);
    drop(bridge.take());
    let wall_s = wall_start.elapsed().as_secs_f64();
    let extra = json!({
        "id": id,
        "endpoints": entry.endpoints,
        "wall_s": wall_s,
        "ticks_per_s": controller.ticks as f64 / wall_s.max(1e-9),
        "fell": fell_at.is_some(),
        "fall_time_s": fell_at,
        "telemetry_dropped": queue.dropped,
        "link": { "states_received": link_stats.states_received, "states_rejected": link_stats.states_rejected,
                  "states_skipped": link_stats.states_skipped, "commands_sent": link_stats.commands_sent },
        "bridge": { "mode": info.mode, "sim_dt": info.sim_dt, "control_dt": info.control_dt, "fixed_base": info.fixed_base },
    });
    Ok((end, stats, extra))
}

/// `summary.json`.
fn summarize(loaded: &LoadedConfig, c: &Controller, stats: &RunStats, extra: &serde_json::Value) -> serde_json::Value {
    let tick = c.tick_timing.summary();
    let mut stages = vec![json!({ "name": "dynamics", "plugin": "stride-core", "us": c.dynamics_timing.summary() })];
    let mut qp_failures = serde_json::Map::new();
    for s in &c.stages {
        let counters: serde_json::Map<String, serde_json::Value> =
            s.stage.counters().into_iter().map(|(k, v)| (k.to_string(), json!(v))).collect();
        if let Some(n) = counters.get("qp_failures") {
            qp_failures.insert(s.name.clone(), n.clone());
        }
        stages.push(json!({
            "name": s.name,
            "plugin": s.plugin,
            "tasks": s.tasks,
            "rate_divider": s.divider,
            "us": s.timing.summary(),
            "counters": counters,
        }));
    }
    let fall_time = extra.get("fall_time_s").and_then(|v| v.as_f64());
    let mut out = json!({
        "robot": c.robot.name,
        "config": loaded.path.display().to_string(),
        "duration_s": stats.last_time,
        "ticks": c.ticks,
        "rate_hz": loaded.config.rate_hz,
        "tick_us": { "p50": tick.p50, "p99": tick.p99, "max": tick.max, "mean": tick.mean },
        "stages": stages,
        "overruns": c.overruns,
        "clamped_torques": c.clamped_torques,
        "safe_mode": c.safe_mode,
        "faults": c.faults,
        "phases": stats.phases,
        "walk": stats.walk(10.0),
        "pushes": stats.pushes(&loaded.config.scenario.push, fall_time),
        "qp_failures": qp_failures,
    });
    if let (Some(o), Some(e)) = (out.as_object_mut(), extra.as_object()) {
        for (k, v) in e {
            o.insert(k.clone(), v.clone());
        }
    }
    out
}
