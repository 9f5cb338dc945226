//! Steps per second of `mj_step` + State conversion, in process.
//!
//! cargo run --release -p stride-mujoco-inprocess --example steps_per_second -- [ROBOT_DIR] [STEPS] [REPEATS]
//!
//! Free base on the floor, joint PD holding the standing pose, one physics step
//! per control tick (control dt = the scene's timestep), `read_state` after each;
//! reported: the median over repeats (and the min/max), plus mj_step alone.

use std::path::PathBuf;
use std::time::Instant;
use stride_core::wire::Command;
use stride_mujoco_inprocess::{Sim, SimConfig};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = args.first().map(PathBuf::from).unwrap_or_else(|| root.join("robots/point_foot"));
    let steps: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(20_000);
    let repeats: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(7);

    let probe = Sim::load(&dir, &SimConfig::default())?;
    let q0 = probe.state(0).q;
    let mut cmd = Command::with_joints(probe.nj());
    cmd.q_des.copy_from_slice(&q0[7..]);
    cmd.kp.fill(100.0);
    cmd.kd.fill(3.0);
    let (lib, version) =
        (probe.physics().library().path().to_owned(), probe.physics().library().version().1.to_owned());
    drop(probe);

    let (mut with_state, mut step_only) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        let mut sim = Sim::load(&dir, &SimConfig::default())?;
        let mut state = sim.new_state();
        let t = Instant::now();
        for k in 0..steps {
            sim.step(Some(&cmd));
            sim.read_state(k as u64, &mut state);
        }
        with_state.push(steps as f64 / t.elapsed().as_secs_f64());
        assert!(!sim.diverged());

        let mut sim = Sim::load(&dir, &SimConfig::default())?;
        let t = Instant::now();
        for _ in 0..steps {
            sim.physics_mut().step();
        }
        step_only.push(steps as f64 / t.elapsed().as_secs_f64());
    }
    let fmt = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(0.0, f64::max);
        format!("median {:.0} steps/s (min {lo:.0}, max {hi:.0})", median(v.to_vec()))
    };
    println!("{} with MuJoCo {version} ({}), {steps} steps × {repeats} repeats", dir.display(), lib.display());
    println!("  mj_step + PD + read_state: {}", fmt(&with_state));
    println!("  mj_step alone:             {}", fmt(&step_only));
    Ok(())
}
