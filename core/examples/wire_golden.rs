//! Writes the golden wire payloads in `tests/wire/` (run once, commit the
//! output): `cargo run -p stride-core --example wire_golden [-- OUT_DIR]`.
//!
//! Valid files are decoded and re-encoded byte-identically by both the Rust
//! (`core/tests/wire_golden.rs`) and the Python (`bridges/mujoco/tests/
//! test_wire.py`) test suites; malformed files must be rejected by both with
//! the same error code. `manifest.json` lists every file with what to expect.

use serde_json::{Value, json};
use stride_core::wire::*;

const JOINTS: [&str; 2] = ["left_knee", "right_knee"];

fn put_u16(b: &mut [u8], at: usize, v: u16) {
    b[at..at + 2].copy_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}
fn put_f64(b: &mut [u8], at: usize, v: f64) {
    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
}
fn set_payload_len(b: &mut [u8]) {
    let n = (b.len() - HEADER_LEN) as u32;
    put_u32(b, 32, n);
}

fn state_json(s: &State) -> Value {
    json!({
        "seq": s.seq, "stamp": s.stamp, "schema": format!("{:016x}", s.schema), "tick": s.tick,
        "q": s.q, "v": s.v, "tau": s.tau, "imu_quat": s.imu_quat, "gyro": s.gyro, "accel": s.accel,
        "contacts": s.contacts.iter().map(|c| json!({"active": c.active, "normal_force": c.normal_force})).collect::<Vec<_>>(),
    })
}

fn command_json(c: &Command) -> Value {
    json!({
        "seq": c.seq, "stamp": c.stamp, "schema": format!("{:016x}", c.schema), "answers_tick": c.answers_tick,
        "mode": match c.mode { CommandMode::Torque => "torque", CommandMode::Damping => "damping" },
        "tau_ff": c.tau_ff, "q_des": c.q_des, "qd_des": c.qd_des, "kp": c.kp, "kd": c.kd,
    })
}

fn main() {
    let out = std::env::args().nth(1).unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/wire").into());
    std::fs::create_dir_all(&out).unwrap();
    let schema = schema_hash(&JOINTS);
    let mut cases: Vec<Value> = Vec::new();
    let mut write = |name: &str, bytes: &[u8], entry: Value| {
        std::fs::write(format!("{out}/{name}"), bytes).unwrap();
        let mut e = entry;
        e["file"] = json!(name);
        cases.push(e);
    };

    // ---- valid messages
    let state = State {
        seq: 41,
        stamp: 0.125,
        schema,
        tick: 250,
        q: vec![0.1, -0.2, 0.8, 0.0, 0.0, 0.3826834323650898, 0.9238795325112867, -0.0, 1.5e-300],
        v: vec![0.5, -0.25, 0.0, 1.0e-3, -2.0, 3.0, 12.75, -7.5],
        tau: vec![10.0, -80.0],
        imu_quat: [0.0, 0.0, 0.3826834323650898, 0.9238795325112867],
        gyro: [0.01, -0.02, 0.03],
        accel: [0.1, 0.2, 9.80665],
        contacts: vec![Contact { active: true, normal_force: 91.25 }, Contact { active: false, normal_force: 0.0 }],
    };
    let mut buf = Vec::new();
    state.encode_into(&mut buf);
    let state_bytes = buf.clone();
    write("state_floating.bin", &buf, json!({"kind": "state", "expect": "ok", "value": state_json(&state)}));

    let fixed = State {
        seq: 0,
        stamp: 0.0,
        schema: schema_hash(&["a", "b", "c"]),
        tick: 0,
        q: vec![0.1, 0.2, 0.3],
        v: vec![-1.0, 0.0, 1.0],
        tau: vec![0.0, 0.5, -0.5],
        imu_quat: [0.0, 0.0, 0.0, 1.0],
        gyro: [0.0; 3],
        accel: [0.0, 0.0, 9.81],
        contacts: vec![],
    };
    fixed.encode_into(&mut buf);
    write(
        "state_fixed_nocontact.bin",
        &buf,
        json!({"kind": "state", "expect": "ok", "joint_names": ["a", "b", "c"], "value": state_json(&fixed)}),
    );

    let cmd = Command {
        seq: 7,
        stamp: 0.125,
        schema,
        answers_tick: 250,
        mode: CommandMode::Torque,
        tau_ff: vec![1.5, -2.5],
        q_des: vec![0.3, -0.6],
        qd_des: vec![0.0, 0.1],
        kp: vec![40.0, 40.0],
        kd: vec![1.0, 1.25],
    };
    cmd.encode_into(&mut buf);
    let cmd_bytes = buf.clone();
    write("command_torque.bin", &buf, json!({"kind": "command", "expect": "ok", "value": command_json(&cmd)}));

    let damp = Command {
        seq: 8,
        mode: CommandMode::Damping,
        kd: vec![2.0, 2.0],
        kp: vec![0.0; 2],
        tau_ff: vec![0.0; 2],
        ..cmd.clone()
    };
    damp.encode_into(&mut buf);
    write("command_damping.bin", &buf, json!({"kind": "command", "expect": "ok", "value": command_json(&damp)}));

    let vel = VelocityCommand { seq: 3, stamp: 12.5, vx: 0.4, vy: -0.1, yaw_rate: 0.25 };
    vel.encode_into(&mut buf);
    let vel_bytes = buf.clone();
    write(
        "cmd_vel.bin",
        &buf,
        json!({"kind": "cmd_vel", "expect": "ok", "value": {"seq": 3, "stamp": 12.5, "vx": 0.4, "vy": -0.1, "yaw_rate": 0.25}}),
    );

    let mut tel = Telemetry::new(&["tick_us", "com.z", "qp.status"]);
    tel.seq = 9;
    tel.stamp = 1.5;
    tel.tick = 1500;
    tel.values = vec![412.5, 0.68, 0.0];
    tel.encode_into(&mut buf);
    let tel_bytes = buf.clone();
    write(
        "telemetry.bin",
        &buf,
        json!({"kind": "telemetry", "expect": "ok", "value": {"seq": 9, "stamp": 1.5, "tick": 1500,
            "names": ["tick_us", "com.z", "qp.status"], "values": [412.5, 0.68, 0.0]}}),
    );

    // ---- malformed messages
    let mut bad = |name: &str, bytes: Vec<u8>, decode_as: &str, code: &str| {
        write(&format!("bad_{name}.bin"), &bytes, json!({"kind": decode_as, "expect": code}));
    };
    bad("truncated_header", state_bytes[..20].to_vec(), "state", "truncated_header");
    bad("empty", Vec::new(), "command", "truncated_header");
    let mut b = state_bytes.clone();
    b[0] = b'X';
    bad("magic", b, "state", "bad_magic");
    let mut b = state_bytes.clone();
    put_u16(&mut b, 4, 2);
    bad("version", b, "state", "unsupported_version");
    let mut b = state_bytes.clone();
    put_u16(&mut b, 6, 9);
    bad("unknown_kind", b, "state", "unknown_kind");
    bad("wrong_kind", cmd_bytes.clone(), "state", "wrong_kind");
    bad("wrong_kind_vel", state_bytes.clone(), "cmd_vel", "wrong_kind");
    let mut b = state_bytes.clone();
    put_u32(&mut b, 36, 1);
    bad("reserved", b, "state", "reserved_nonzero");
    bad("truncated_payload", state_bytes[..state_bytes.len() - 8].to_vec(), "state", "payload_length");
    let mut b = state_bytes.clone();
    b.push(0);
    bad("overlong_payload", b, "state", "payload_length");
    let mut b = state_bytes.clone();
    b.truncate(state_bytes.len() - 9); // drop the last contact, header re-declared: counts disagree
    set_payload_len(&mut b);
    bad("contact_count", b, "state", "length_mismatch");
    let mut b = cmd_bytes.clone();
    put_u16(&mut b, HEADER_LEN + 2, 3); // nj = 3 but arrays for 2
    bad("command_nj", b, "command", "length_mismatch");
    let mut b = vel_bytes.clone();
    b.extend_from_slice(&0.0f64.to_le_bytes());
    set_payload_len(&mut b);
    bad("cmd_vel_len", b, "cmd_vel", "length_mismatch");
    // nq = nv = nj = 2 + extra: consistent lengths, impossible shape
    let odd = State { q: vec![0.0; 4], v: vec![0.0; 4], tau: vec![0.0; 2], ..state.clone() };
    odd.encode_into(&mut buf);
    bad("shape", buf.clone(), "state", "invalid_shape");
    let mut b = state_bytes.clone();
    put_f64(&mut b, HEADER_LEN + 16 + 8 * 2, f64::NAN); // q[2]
    bad("nan_q", b, "state", "non_finite");
    let mut b = state_bytes.clone();
    put_f64(&mut b, state_bytes.len() - 8, f64::INFINITY); // last contact force
    bad("inf_contact", b, "state", "non_finite");
    let mut b = state_bytes.clone();
    put_f64(&mut b, 16, f64::NAN); // header stamp
    bad("nan_stamp", b, "state", "non_finite");
    let mut b = cmd_bytes.clone();
    put_f64(&mut b, cmd_bytes.len() - 8, f64::NEG_INFINITY); // kd[1]
    bad("inf_kd", b, "command", "non_finite");
    let mut b = vel_bytes.clone();
    put_f64(&mut b, HEADER_LEN + 8, f64::NAN); // vy
    bad("nan_cmd_vel", b, "cmd_vel", "non_finite");
    let mut b = cmd_bytes.clone();
    put_u16(&mut b, HEADER_LEN, 5);
    bad("mode", b, "command", "invalid_mode");
    let mut b = state_bytes.clone();
    let flag_at = state_bytes.len() - 18; // first contact's flag
    b[flag_at] = 2;
    bad("contact_flag", b, "state", "invalid_flag");
    let mut b = tel_bytes.clone();
    put_u32(&mut b, HEADER_LEN + 8, (tel.names.len() - 10) as u32); // fewer name bytes, same total
    put_u32(&mut b, HEADER_LEN + 12, 3);
    bad("telemetry_len", b, "telemetry", "length_mismatch");
    let mut b = tel_bytes.clone();
    let names_at = HEADER_LEN + 16;
    b[names_at + 7] = b','; // "tick_us\ncom.z" -> "tick_us,com.z": 2 names for 3 values
    bad("telemetry_names", b, "telemetry", "invalid_names");
    let mut b = tel_bytes.clone();
    b[names_at] = b'T'; // names changed, header schema not
    bad("telemetry_schema", b, "telemetry", "schema_mismatch");

    let manifest = json!({
        "wire_version": VERSION,
        "joint_names": JOINTS,
        "schema": format!("{schema:016x}"),
        "cases": cases,
    });
    std::fs::write(format!("{out}/manifest.json"), serde_json::to_string_pretty(&manifest).unwrap() + "\n").unwrap();
    eprintln!("wrote {} files to {out}", manifest["cases"].as_array().unwrap().len());
}
