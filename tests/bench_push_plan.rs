//! `stride bench push --plan`: a small sweep's plan run by another scheduler (`xargs -P 2`, one
//! `stride bench trial` per line) and merged by `stride bench collect` gives the table the
//! in-process `stride bench push` makes. Needs `.venv` (`scripts/setup-python.sh`).

mod common;

use common::*;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const CONFIG: &str = "configs/point_foot_walk.toml";

/// A small sweep: one phase, one trial per sweep (8 N·s: 80 N for 0.1 s), up 1 s after; 6
/// sweeps, of which some recover the push (at the limit) and some fall (the sagittal push with
/// timing adaptation, on this commit).
const SWEEP: [&str; 10] =
    ["--at", "3.0", "--offsets", "0.08", "--force-step", "80", "--max-force", "80", "--settle", "1.0"];

fn ok(what: &str, out: Output) -> Output {
    assert!(out.status.success(), "{what}: {}\n{}", out.status, text(&out.stderr));
    out
}

/// `a` and `b` are the same JSON, numbers within `tol`.
fn same(a: &Value, b: &Value, tol: f64, at: &str) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= tol, "{at}: {x} against {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}: lengths");
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                same(x, y, tol, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}: keys");
            for (k, x) in x {
                same(x, &y[k], tol, &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

fn rows(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("push_sweep.json")).unwrap()).unwrap()
}

#[test]
fn a_plan_run_through_xargs_collects_to_the_in_process_table() {
    let dir = scratch_dir("bench_push_plan");
    let (in_process, planned, plan) = (dir.join("in_process"), dir.join("planned"), dir.join("plan.jsonl"));
    let push = |out: &Path| {
        let mut cmd = stride();
        cmd.args(["bench", "push", CONFIG, "--jobs", "2", "--out"]).arg(out).args(SWEEP);
        cmd
    };
    ok("in-process sweep", push(&in_process).output().unwrap());
    ok("plan", push(&planned).arg("--plan").arg(&plan).output().unwrap());
    let lines = std::fs::read_to_string(&plan).unwrap();
    assert_eq!(lines.lines().count(), 6, "3 directions × 1 phase × 2 timings, one variant:\n{lines}");
    assert!(!planned.join("push_sweep.json").exists(), "--plan only writes the plan");

    let trials = Command::new("xargs")
        .args(["-P", "2", "-d", "\n", "-n", "1", env!("CARGO_BIN_EXE_stride"), "bench", "trial"])
        .stdin(std::fs::File::open(&plan).unwrap())
        .current_dir(root())
        .env_remove("STRIDE_PLUGIN_PATH")
        .output()
        .unwrap();
    ok("xargs -P 2 stride bench trial", trials);
    ok("collect", stride().args(["bench", "collect"]).arg(&planned).output().unwrap());

    let (a, b) = (rows(&in_process), rows(&planned));
    // Lockstep runs are deterministic and both paths run the same trials from the same lines, so
    // every number is the same arithmetic on the same inputs: equal; compared as numbers, not as
    // their digits, to a tolerance far below the table's 0.1 N·s and 1 ms resolution.
    same(&a, &b, 1e-9, "rows");
    let rows = a.as_array().unwrap();
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|r| r["unpushed_survives"] == true && r["trials"] == 1), "{a:#}");
    // Both outcomes of a trial are compared (if the controller changes this, change the force).
    let limits: Vec<bool> = rows.iter().map(|r| r["at_limit"] == true).collect();
    assert!(limits.contains(&true) && limits.contains(&false), "{a:#}");
}

/// A malformed line, or a folder without results, is bad input (exit 2) with a message that says
/// what is wrong.
#[test]
fn bad_trial_lines_and_empty_folders_are_refused() {
    let out = stride().args(["bench", "trial", "{\"format\": 1, \"index\": 0}"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("not a trial line of `stride bench push --plan`"), "{}", text(&out.stderr));
    let dir = scratch_dir("bench_collect_empty");
    let out = stride().args(["bench", "collect"]).arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("no sweep results"), "{}", text(&out.stderr));
}
