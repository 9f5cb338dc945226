//! The golden payloads of `tests/wire/` (shared with the Python bridge's
//! test suite): valid files decode to the manifest's values and re-encode
//! byte-identically; malformed files are rejected with the manifest's code.

use std::path::PathBuf;

use serde_json::Value;
use stride_core::wire::*;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/wire")
}

fn manifest() -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir().join("manifest.json")).expect("tests/wire/manifest.json"))
        .unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN) // JSON null = NaN
}

/// Equal values, same sign of zero. serde_json's default float parser may be
/// one ulp off, so the manifest check allows that; byte identity is checked
/// exactly by re-encoding.
fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan())
        || (a.is_sign_negative() == b.is_sign_negative() && (a == b || (a - b).abs() <= 4.0 * f64::EPSILON * b.abs()))
}

fn vec_eq(got: &[f64], want: &Value) -> bool {
    let w = want.as_array().unwrap();
    got.len() == w.len() && got.iter().zip(w).all(|(g, w)| same(*g, f(w)))
}

fn decode(kind: &str, bytes: &[u8]) -> Result<Vec<u8>, WireError> {
    let mut out = Vec::new();
    match kind {
        "state" => State::decode(bytes)?.encode_into(&mut out),
        "command" => Command::decode(bytes)?.encode_into(&mut out),
        "cmd_vel" => VelocityCommand::decode(bytes)?.encode_into(&mut out),
        "telemetry" => Telemetry::decode(bytes)?.encode_into(&mut out),
        k => panic!("unknown kind {k}"),
    }
    Ok(out)
}

#[test]
fn schema_of_manifest() {
    let m = manifest();
    let names: Vec<String> = serde_json::from_value(m["joint_names"].clone()).unwrap();
    assert_eq!(format!("{:016x}", schema_hash(&names)), m["schema"].as_str().unwrap());
    assert_eq!(m["wire_version"].as_u64().unwrap(), u64::from(VERSION));
}

#[test]
fn golden_valid_files_decode_to_manifest_values_and_reencode() {
    let m = manifest();
    let mut n = 0;
    for case in m["cases"].as_array().unwrap().iter().filter(|c| c["expect"] == "ok") {
        let file = case["file"].as_str().unwrap();
        let bytes = std::fs::read(dir().join(file)).unwrap();
        let v = &case["value"];
        match case["kind"].as_str().unwrap() {
            "state" => {
                let s = State::decode(&bytes).unwrap();
                assert_eq!(s.seq, v["seq"].as_u64().unwrap());
                assert_eq!(s.tick, v["tick"].as_u64().unwrap());
                assert!(same(s.stamp, f(&v["stamp"])));
                assert_eq!(format!("{:016x}", s.schema), v["schema"].as_str().unwrap());
                for (name, got) in [("q", &s.q), ("v", &s.v), ("tau", &s.tau)] {
                    assert!(vec_eq(got, &v[name]), "{file}: {name}");
                }
                assert!(vec_eq(&s.imu_quat, &v["imu_quat"]));
                assert!(vec_eq(&s.gyro, &v["gyro"]));
                assert!(vec_eq(&s.accel, &v["accel"]));
                let cs = v["contacts"].as_array().unwrap();
                assert_eq!(s.contacts.len(), cs.len());
                for (c, w) in s.contacts.iter().zip(cs) {
                    assert_eq!(c.active, w["active"].as_bool().unwrap());
                    assert!(same(c.normal_force, f(&w["normal_force"])));
                }
            }
            "command" => {
                let c = Command::decode(&bytes).unwrap();
                assert_eq!(c.answers_tick, v["answers_tick"].as_u64().unwrap());
                let mode = if c.mode == CommandMode::Torque { "torque" } else { "damping" };
                assert_eq!(mode, v["mode"].as_str().unwrap());
                for (name, got) in
                    [("tau_ff", &c.tau_ff), ("q_des", &c.q_des), ("qd_des", &c.qd_des), ("kp", &c.kp), ("kd", &c.kd)]
                {
                    assert!(vec_eq(got, &v[name]), "{file}: {name}");
                }
            }
            "cmd_vel" => {
                let c = VelocityCommand::decode(&bytes).unwrap();
                assert!(vec_eq(&[c.vx, c.vy, c.yaw_rate], &serde_json::json!([v["vx"], v["vy"], v["yaw_rate"]])));
            }
            "telemetry" => {
                let t = Telemetry::decode(&bytes).unwrap();
                let names: Vec<&str> = t.names().collect();
                assert_eq!(serde_json::json!(names), v["names"]);
                assert!(vec_eq(&t.values, &v["values"]));
                assert_eq!(t.tick, v["tick"].as_u64().unwrap());
            }
            k => panic!("unknown kind {k}"),
        }
        let re = decode(case["kind"].as_str().unwrap(), &bytes).unwrap();
        assert_eq!(re, bytes, "{file}: re-encoding differs");
        n += 1;
    }
    assert!(n >= 6, "only {n} valid golden files");
}

#[test]
fn golden_malformed_files_rejected_with_shared_codes() {
    let m = manifest();
    let mut n = 0;
    for case in m["cases"].as_array().unwrap().iter().filter(|c| c["expect"] != "ok") {
        let file = case["file"].as_str().unwrap();
        let bytes = std::fs::read(dir().join(file)).unwrap();
        let err = decode(case["kind"].as_str().unwrap(), &bytes).expect_err(file);
        assert_eq!(err.code(), case["expect"].as_str().unwrap(), "{file}: {err}");
        n += 1;
    }
    assert!(n >= 20, "only {n} malformed golden files");
}

#[test]
fn bit_flips_and_truncations_never_panic() {
    let m = manifest();
    let mut rng_state = 0x9e3779b97f4a7c15u64;
    let mut next = || {
        rng_state ^= rng_state << 13;
        rng_state ^= rng_state >> 7;
        rng_state ^= rng_state << 17;
        rng_state
    };
    for case in m["cases"].as_array().unwrap().iter().filter(|c| c["expect"] == "ok") {
        let bytes = std::fs::read(dir().join(case["file"].as_str().unwrap())).unwrap();
        let kind = case["kind"].as_str().unwrap();
        for n in 0..bytes.len() {
            assert!(decode(kind, &bytes[..n]).is_err());
        }
        for _ in 0..2000 {
            let mut b = bytes.clone();
            let i = (next() as usize) % b.len();
            b[i] ^= 1 << (next() % 8);
            let _ = decode(kind, &b); // must not panic
        }
    }
}
