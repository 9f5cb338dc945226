//! `stride monitor`: a live view of a running controller's telemetry over
//! zenoh, from this machine or another (`--connect`), and `stride cmd-vel`:
//! send it a velocity command.

use crate::Failure;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};
use stride_core::config::run::TransportConfig;
use stride_core::wire::{Telemetry, VelocityCommand};
use stride_zenoh::zenoh::Wait;
use stride_zenoh::{Keys, TelemetrySubscriber, TransportError, open_session};

/// A session that listens nowhere and connects to `connect`.
fn client_transport(connect: &str, key_prefix: &str) -> TransportConfig {
    TransportConfig {
        listen: Vec::new(),
        connect: vec![connect.to_string()],
        key_prefix: key_prefix.to_string(),
        ..TransportConfig::default()
    }
}

pub struct MonitorOptions {
    pub robot: String,
    pub connect: String,
    pub key_prefix: String,
    /// Print one snapshot (after `window`) and exit.
    pub once: bool,
    pub window: Duration,
    /// Give up when nothing arrives for this long.
    pub timeout: Duration,
}

pub fn monitor(o: MonitorOptions) -> Result<(), Failure> {
    let transport = client_transport(&o.connect, &o.key_prefix);
    let session = open_session(&transport)
        .map_err(|e| Failure::BadInput(format!("cannot open a zenoh session to {}: {e}", o.connect)))?;
    let keys = Keys::of(&transport, &o.robot);
    let sub = TelemetrySubscriber::declare(&session, &keys, 256).map_err(|e| Failure::Failed(e.to_string()))?;
    let events = session
        .declare_subscriber(format!("{}/controller/event", keys.root))
        .wait()
        .map_err(|e| Failure::Failed(e.to_string()))?;
    let tty = std::io::stdout().is_terminal() && !o.once;
    let mut first: Option<(Instant, u64)> = None;
    let mut last_print = Instant::now();
    let mut last_error = String::new();
    let started = Instant::now();
    loop {
        let t = match sub.recv_timeout(o.timeout) {
            Ok(t) => t,
            Err(TransportError::Timeout(_)) => {
                return Err(Failure::Failed(format!(
                    "no telemetry on {} for {:?}: is a controller running there?",
                    keys.telemetry(),
                    o.timeout
                )));
            }
            Err(e) => return Err(Failure::Failed(e.to_string())),
        };
        while let Ok(Some(e)) = events.try_recv() {
            last_error = String::from_utf8_lossy(&e.payload().to_bytes()).into_owned();
        }
        let (t0, tick0) = *first.get_or_insert((Instant::now(), t.tick));
        let elapsed = t0.elapsed().as_secs_f64();
        let rate = if elapsed > 0.0 { (t.tick - tick0) as f64 / elapsed } else { 0.0 };
        if o.once && started.elapsed() < o.window {
            continue;
        }
        if o.once || last_print.elapsed() >= Duration::from_millis(200) {
            last_print = Instant::now();
            let view = render(&o.robot, &t, rate, &last_error);
            let mut out = std::io::stdout().lock();
            if tty {
                let _ = write!(out, "\x1b[2J\x1b[H");
            }
            let _ = writeln!(out, "{view}");
            if o.once {
                return Ok(());
            }
        }
    }
}

/// One screen of the live view.
fn render(robot: &str, t: &Telemetry, rate: f64, last_error: &str) -> String {
    let get = |n: &str| t.get(n).unwrap_or(f64::NAN);
    let mut s =
        format!("stride monitor — {robot}   t = {:.3} s   tick {}   tick rate {:.0} Hz\n", t.stamp, t.tick, rate);
    s += &format!(
        "tick latency {:.1} µs   safe mode: {}   faults: {}\n",
        get("tick_us"),
        if get("safe_mode") > 0.5 { "ON" } else { "off" },
        get("faults")
    );
    s += &format!(
        "base position [{:.3}, {:.3}, {:.3}] m   velocity [{:.2}, {:.2}, {:.2}] m/s   command [{:.2}, {:.2}, {:.2}]\n",
        get("base_x"),
        get("base_y"),
        get("base_z"),
        get("base_vx"),
        get("base_vy"),
        get("base_vz"),
        get("cmd_vx"),
        get("cmd_vy"),
        get("cmd_yaw_rate")
    );
    s += "stage latency (µs):";
    for name in t.names().filter(|n| n.ends_with("_us") && *n != "tick_us") {
        s += &format!("  {} {:.1}", name.trim_end_matches("_us"), get(name));
    }
    s += "\ncontacts in stance:";
    for name in t.names().filter(|n| n.ends_with("_stance")) {
        s += &format!("  {} {}", name.trim_end_matches("_stance"), if get(name) > 0.5 { "yes" } else { "no" });
    }
    s += &format!("   steps {}", get("steps"));
    if !last_error.is_empty() {
        s += &format!("\nlast fault: {last_error}");
    }
    s
}

pub struct CmdVelOptions {
    pub velocity: [f64; 3],
    pub robot: String,
    pub connect: String,
    pub key_prefix: String,
    /// Keep sending for this long (the controller drops commands older than 0.5 s).
    pub hold: Duration,
}

/// Publishes `[v_x, v_y, yaw_rate]` on `<prefix>/<robot>/cmd_vel` at 20 Hz for `hold`.
pub fn cmd_vel(o: CmdVelOptions) -> Result<(), Failure> {
    if o.velocity.iter().any(|x| !x.is_finite()) {
        return Err(Failure::BadInput("velocity must be finite".into()));
    }
    let transport = client_transport(&o.connect, &o.key_prefix);
    let session = open_session(&transport)
        .map_err(|e| Failure::BadInput(format!("cannot open a zenoh session to {}: {e}", o.connect)))?;
    let key = Keys::of(&transport, &o.robot).cmd_vel();
    let start = Instant::now();
    let mut buf = Vec::new();
    let mut seq = 0;
    loop {
        let [vx, vy, yaw_rate] = o.velocity;
        VelocityCommand { seq, stamp: start.elapsed().as_secs_f64(), vx, vy, yaw_rate }.encode_into(&mut buf);
        session.put(&key, buf.as_slice()).wait().map_err(|e| Failure::Failed(e.to_string()))?;
        seq += 1;
        if start.elapsed() >= o.hold {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
