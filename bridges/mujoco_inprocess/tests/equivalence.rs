//! The in-process backend against the Python bridge (`stride_mujoco`, run with
//! the project's `.venv/bin/python` through `tests/python_reference.py`): from
//! one MuJoCo state, and after stepping, the `State` each produces agrees.
//!
//! Tolerance: both sides call the same `libmujoco.so` on the same model built the
//! same way (mj_parseXML → mjSpec edits → mj_compile), and the conversion code
//! here repeats the Python formulas operation for operation, so equal bits are
//! expected and the tests print how many fields are bit-equal. The 1e-12 bound
//! (relative above 1, for forces of tens of newtons) leaves room only for the
//! two places where numpy may round differently from a left-to-right sum: the
//! initial quaternion's `np.linalg.norm` (a BLAS dot) and `r @ v` (BLAS gemv) —
//! ~1 ulp each, far below 1e-12, while any real convention error (a swapped
//! quaternion order, a velocity left in the world frame, a wrong joint order) is
//! of order 1e-3 or more for the perturbed states used here.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};
use stride_core::wire::{Command, State};
use stride_mujoco_inprocess::{Push, Sim, SimConfig};

const TOL: f64 = 1e-12;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// Runs the Python bridge's Sim on `req`; returns its States.
fn python(req: &Value) -> Vec<Value> {
    let root = root();
    let py = root.join(".venv/bin/python");
    assert!(py.is_file(), "{} missing: create the venv (docs/bridge.md, Install)", py.display());
    let mut child = Process::new(&py)
        .arg(root.join("bridges/mujoco_inprocess/tests/python_reference.py"))
        .env("PYTHONPATH", root.join("bridges/mujoco"))
        .current_dir(&root)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start python");
    use std::io::Write;
    child.stdin.take().unwrap().write_all(req.to_string().as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "python_reference.py failed:\n{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    v["states"].as_array().unwrap().clone()
}

/// Floats travel as repr strings: exact.
fn f(v: &Value) -> f64 {
    v.as_str().expect("float as repr string").parse().expect("float")
}

fn fs(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

#[derive(Default)]
struct Agreement {
    values: usize,
    bit_equal: usize,
    max_abs: f64,
}

impl Agreement {
    fn field(&mut self, what: &str, ours: &[f64], theirs: &[f64]) {
        assert_eq!(ours.len(), theirs.len(), "{what}: lengths {} vs {}", ours.len(), theirs.len());
        for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
            let d = (a - b).abs();
            assert!(d <= TOL * b.abs().max(1.0), "{what}[{i}]: rust {a:e} python {b:e} (diff {d:e})");
            self.values += 1;
            // 0.0 and -0.0 count as equal.
            self.bit_equal += usize::from(a.to_bits() == b.to_bits() || (*a == 0.0 && *b == 0.0));
            self.max_abs = self.max_abs.max(d);
        }
    }

    fn state(&mut self, at: &str, s: &State, p: &Value) {
        self.field(&format!("{at} q"), &s.q, &fs(&p["q"]));
        self.field(&format!("{at} v"), &s.v, &fs(&p["v"]));
        self.field(&format!("{at} tau"), &s.tau, &fs(&p["tau"]));
        self.field(&format!("{at} imu_quat"), &s.imu_quat, &fs(&p["imu_quat"]));
        self.field(&format!("{at} gyro"), &s.gyro, &fs(&p["gyro"]));
        self.field(&format!("{at} accel"), &s.accel, &fs(&p["accel"]));
        let forces: Vec<f64> = s.contacts.iter().map(|c| c.normal_force).collect();
        self.field(&format!("{at} contact_force"), &forces, &fs(&p["contact_force"]));
        let active: Vec<bool> = s.contacts.iter().map(|c| c.active).collect();
        let theirs: Vec<bool> = p["contact_active"].as_array().unwrap().iter().map(|b| b.as_bool().unwrap()).collect();
        assert_eq!(active, theirs, "{at} contact_active");
        self.field(&format!("{at} stamp"), &[s.stamp], &[f(&p["stamp"])]);
        assert_eq!(s.tick, p["tick"].as_u64().unwrap(), "{at} tick");
        assert_eq!(s.seq, p["seq"].as_u64().unwrap(), "{at} seq");
        assert_eq!(s.schema.to_string(), p["schema"].as_str().unwrap(), "{at} schema");
    }

    fn report(&self, what: &str) {
        println!(
            "{what}: {} values, {} bit-equal, max |rust − python| = {:e}",
            self.values, self.bit_equal, self.max_abs
        );
    }
}

/// A perturbed state: the initial qpos with the base lowered into the floor
/// by `drop` (contacts), tilted by a non-unit quaternion (exercises the normalisation),
/// joints moved, and a velocity in every dof.
fn perturbed(sim: &Sim, drop: f64) -> (Vec<f64>, Vec<f64>) {
    let p = sim.physics();
    let mut qpos = p.qpos().to_vec();
    let mut qvel = p.qvel().to_vec();
    for (i, x) in qpos.iter_mut().enumerate().skip(7) {
        *x += 0.05 * (1.3 * i as f64).sin();
    }
    qpos[0] += 0.02;
    qpos[2] -= drop;
    let (w, x, y, z) = (0.995f64, 0.06, -0.05, 0.07);
    let s = 1.0003 / (w * w + x * x + y * y + z * z).sqrt();
    qpos[3..7].copy_from_slice(&[s * w, s * x, s * y, s * z]);
    for (i, v) in qvel.iter_mut().enumerate() {
        *v = 0.4 * (1.7 * i as f64 + 0.3).cos();
    }
    (qpos, qvel)
}

fn conversion_case(robot: &str, drop: f64) {
    let dir = root().join(robot);
    let mut sim = Sim::load(&dir, &SimConfig::default()).unwrap();
    let (qpos, qvel) = perturbed(&sim, drop);
    sim.physics_mut().qpos_mut().copy_from_slice(&qpos);
    sim.physics_mut().qvel_mut().copy_from_slice(&qvel);
    sim.forward();
    let ours = sim.state(0);
    assert!(ours.contacts.iter().any(|c| c.active), "{robot}: the perturbed state should touch the floor");
    let theirs = python(&json!({
        "robot": dir, "steps": 0,
        "set_state": { "qpos": qpos, "qvel": qvel },
    }));
    let mut a = Agreement::default();
    a.state(robot, &ours, &theirs[0]);
    a.report(&format!("conversion, {robot}"));
}

#[test]
fn conversion_agrees_point_foot() {
    conversion_case("robots/point_foot", 0.012);
}

#[test]
fn conversion_agrees_wheel_legged_humanoid() {
    conversion_case("robots/wheel_legged_humanoid", 0.012);
}

/// Touch sensors as contacts, and a URDF whose joint order differs from the MJCF's.
#[test]
fn conversion_agrees_robot_mini() {
    conversion_case("bridges/mujoco/tests/robot_mini", 0.11);
}

fn standing_q(sim: &Sim) -> Vec<f64> {
    let mut s = sim.state(0);
    s.q[2] += 0.2; // in the air (welded) or dropped onto the floor (free)
    s.q
}

fn stepping_case(what: &str, cfg: SimConfig, cmd: Option<Command>, steps: usize) {
    let dir = root().join("robots/point_foot");
    let mut sim = Sim::load(&dir, &cfg).unwrap();
    let pushes: Vec<Value> = cfg
        .pushes
        .iter()
        .map(|p| json!({"at_s": p.at_s, "force_n": p.force_n, "duration_s": p.duration_s, "body": p.body}))
        .collect();
    let c = cmd.clone().unwrap_or_else(|| Command::with_joints(sim.nj()));
    let theirs = python(&json!({
        "robot": dir, "steps": steps, "fixed_base": cfg.fixed_base, "initial_q": cfg.initial_q,
        "control_dt": cfg.control_dt, "pushes": pushes,
        "command": { "tau_ff": c.tau_ff, "q_des": c.q_des, "qd_des": c.qd_des, "kp": c.kp, "kd": c.kd, "mode": 0 },
    }));
    assert_eq!(theirs.len(), steps + 1);
    let mut a = Agreement::default();
    let mut s = sim.new_state();
    sim.read_state(0, &mut s);
    a.state(&format!("{what}, tick 0"), &s, &theirs[0]);
    let zero = vec![0.0; sim.nj()];
    for (k, th) in theirs.iter().enumerate().skip(1) {
        match &cmd {
            Some(c) => sim.step(Some(c)),
            None => sim.step_torque(&zero),
        }
        sim.read_state(k as u64, &mut s);
        a.state(&format!("{what}, tick {k}"), &s, th);
    }
    a.report(&format!("stepping, {what}, {steps} ticks × {} substeps", sim.substeps()));
}

/// Zero torque on a welded base: the legs fall under gravity from the standing pose.
#[test]
fn stepping_welded_zero_torque_agrees() {
    let probe = Sim::load(&root().join("robots/point_foot"), &SimConfig::default()).unwrap();
    let cfg = SimConfig {
        fixed_base: true,
        initial_q: Some(standing_q(&probe)),
        control_dt: Some(0.002),
        ..SimConfig::default()
    };
    stepping_case("welded base, zero torque", cfg, None, 300);
}

/// Free base dropped onto the floor, joint PD holding the standing pose, and a
/// sideways push: contacts, the motor loop per substep and xfrc_applied.
#[test]
fn stepping_free_base_pd_push_agrees() {
    let probe = Sim::load(&root().join("robots/point_foot"), &SimConfig::default()).unwrap();
    let q0 = standing_q(&probe);
    let mut cmd = Command::with_joints(probe.nj());
    cmd.q_des.copy_from_slice(&q0[7..]);
    cmd.kp.fill(100.0);
    cmd.kd.fill(3.0);
    cmd.tau_ff.fill(1.5);
    let cfg = SimConfig {
        initial_q: Some(q0),
        control_dt: Some(0.002),
        pushes: vec![Push { at_s: 0.3, force_n: [0.0, 60.0, 0.0], duration_s: 0.1, body: "base".into() }],
        ..SimConfig::default()
    };
    stepping_case("free base, PD + push", cfg, Some(cmd), 400);
}
