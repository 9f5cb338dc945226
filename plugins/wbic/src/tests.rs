use super::*;
use centroidal_balance::CentroidalBalance;
use stride_core::control::ControlFrame;
use stride_core::qp::testing::SplitMix64;
use task_priority_ik::TaskPriorityIk;
use wbc_tasks::cone::in_pyramid;
use wbc_tasks::testing::{Fixture, SEED_STACK_CLAIMS, median_us, seed_stack, with_params};

fn make(params: &str, fx: &Fixture) -> Wbic {
    with_params(params, &fx.robot, |p| Wbic::create(p, &fx.robot)).expect("create")
}

/// A frame with random references and random (possibly out-of-cone) forces.
fn random_frame(fx: &Fixture, rng: &mut SplitMix64, single: bool, scale: f64) -> ControlFrame {
    let mut frame = fx.frame();
    let nv = fx.robot.model.nv;
    let dq = DVector::from_fn(nv, |_, _| rng.uniform(-0.05, 0.05) * scale);
    stride_core::algorithms::integrate(&fx.robot.model, &fx.q, &dq, &mut frame.joints.q);
    frame.joints.v = DVector::from_fn(nv, |_, _| rng.uniform(-0.5, 0.5) * scale);
    frame.joints.a = DVector::from_fn(nv, |_, _| rng.uniform(-2.0, 2.0) * scale);
    frame.joints.valid = true;
    if single {
        frame.plan.contacts[1].stance = false;
    }
    for k in 0..2 {
        frame.forces[k].active = frame.plan.contacts[k].stance;
        frame.forces[k].force =
            Vector3::new(rng.uniform(-60.0, 60.0), rng.uniform(-60.0, 60.0), rng.uniform(-20.0, 150.0));
    }
    frame
}

fn check_dynamics(fx: &Fixture, w: &Wbic, frame: &ControlFrame, tol: f64) {
    // M q̈ + h = Sᵀ τ + J_cᵀ f, with τ the command (unclamped case).
    let d = &fx.dynamics.data;
    let mut r = &d.mass_matrix * w.qdd() + &d.nle;
    for k in 0..2 {
        if w.stance()[k] {
            r -= fx.dynamics.contact_jacobians[k].fixed_rows::<3>(0).transpose() * w.forces()[k];
        }
    }
    for i in 0..fx.robot.model.n_actuated() {
        r[6 + i] -= frame.command.tau_ff[i];
    }
    assert!(r.norm() < tol, "dynamics residual {r}");
    // q̈ = q̈_cmd + [δ; 0]
    let diff = w.qdd() - w.qdd_cmd();
    assert!(diff.rows(6, diff.len() - 6).norm() == 0.0);
}

#[test]
fn torques_reproduce_commanded_accelerations() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(5);
    let mut w = make("", &fx);
    let mut checked = 0;
    for trial in 0..100 {
        fx.randomize(trial, 0.1, 0.3);
        let mut frame = random_frame(&fx, &mut rng, trial % 3 == 0, 0.3);
        w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
        assert_eq!(frame.command.mode, CommandMode::Torque);
        if w.generalized_torque().rows(6, 6).iter().zip(&fx.robot.joints).any(|(t, j)| t.abs() > j.torque_limit) {
            continue;
        }
        checked += 1;
        check_dynamics(&fx, &w, &frame, 1e-6);
    }
    assert!(checked > 50, "{checked}");
    assert_eq!(w.counters()[0], ("qp_failures", 0.0));
}

#[test]
fn friction_respected() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(8);
    for backend in ["active_set", "clarabel"] {
        let mut w = make(
            &format!("mu = 0.5\nedges = 4\nmin_normal_force = 3.0\nmax_normal_force = 300.0\nbackend = '{backend}'"),
            &fx,
        );
        for trial in 0..100 {
            fx.randomize(trial, 0.1, 0.3);
            let mut frame = random_frame(&fx, &mut rng, trial % 2 == 0, 1.0);
            w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
            for k in 0..2 {
                let f = w.forces()[k];
                if w.stance()[k] {
                    assert!(in_pyramid(0.5, 4, &f, 1e-6), "{backend} {trial}: {f}");
                    assert!(f.z >= 3.0 - 1e-6 && f.z <= 300.0 + 1e-6);
                } else {
                    assert_eq!(f, Vector3::zeros());
                }
            }
        }
        assert_eq!(w.counters()[0], ("qp_failures", 0.0), "{backend}");
    }
}

#[test]
fn clamping_works() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(9);
    let mut w = make("joint_kd = 0.5", &fx);
    fx.randomize(1, 0.05, 0.1);
    let mut frame = random_frame(&fx, &mut rng, false, 1.0);
    frame.joints.a *= 500.0;
    w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
    let mut clamped = 0;
    for (i, j) in fx.robot.joints.iter().enumerate() {
        assert!(frame.command.tau_ff[i].abs() <= j.torque_limit);
        if (frame.command.tau_ff[i].abs() - j.torque_limit).abs() < 1e-12 {
            clamped += 1;
        }
        assert_eq!(frame.command.kd[i], 0.5);
        assert_eq!(frame.command.kp[i], 0.0);
    }
    assert!(clamped > 0);
    assert_eq!(w.counters()[1].1, clamped as f64);
}

#[test]
fn infeasible_or_bad_targets_fall_back_without_nan() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(10);
    let mut w = make("", &fx);
    fx.randomize(2, 0.05, 0.1);
    // NaN acceleration reference.
    let mut frame = random_frame(&fx, &mut rng, false, 1.0);
    frame.joints.a[3] = f64::NAN;
    w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
    assert!(frame.command.tau_ff.iter().all(|t| t.is_finite()));
    assert!(w.counters()[0].1 >= 1.0);
    // Non-finite balance forces are ignored; absurd forces outside the cone are relaxed.
    let mut frame = random_frame(&fx, &mut rng, false, 1.0);
    frame.forces[0].force = Vector3::new(f64::INFINITY, 0.0, 1.0);
    frame.forces[1].force = Vector3::new(1e6, -1e6, -1e5);
    w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
    assert!(frame.command.tau_ff.iter().all(|t| t.is_finite()));
    for k in 0..2 {
        assert!(in_pyramid(0.6, 6, &w.forces()[k], 1e-6));
    }
    // Invalid joint reference: hold.
    let mut frame = random_frame(&fx, &mut rng, true, 1.0);
    frame.joints.valid = false;
    w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
    assert!(frame.command.tau_ff.iter().all(|t| t.is_finite()));
    // min > max normal force is rejected at creation.
    assert!(
        with_params("min_normal_force = 10.0\nmax_normal_force = 1.0", &fx.robot, |p| Wbic::create(p, &fx.robot))
            .is_err()
    );
    assert!(with_params("kp = 1.0", &fx.robot, |p| Wbic::create(p, &fx.robot)).is_err());
}

/// Balance → IK → WBIC at the standing posture: gravity compensation, feet still.
#[test]
fn pipeline_standing_point_foot() {
    let fx = Fixture::point_foot();
    let mut bal = with_params("", &fx.robot, |p| CentroidalBalance::create(p, &fx.robot)).unwrap();
    let mut ik = with_params(&seed_stack(&fx.robot), &fx.robot, |p| TaskPriorityIk::create(p, &fx.robot)).unwrap();
    let mut w = make("", &fx);
    let mut frame = fx.frame();
    bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    ik.process(&fx.ctx(), &mut frame.access(SEED_STACK_CLAIMS)).unwrap();
    w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
    check_dynamics(&fx, &w, &frame, 1e-6);
    // Not exactly 0: the balance QP's α‖ρ‖² leaves a small wrench error, which
    // WBIC absorbs in δ_q̈ (cheap at accel_weight = 0.1).
    assert!(w.qdd().norm() < 0.05, "q̈ = {}", w.qdd());
    for k in 0..2 {
        assert!((w.forces()[k] - frame.forces[k].force).norm() < 1e-3 * frame.forces[k].force.norm());
    }
}

#[test]
fn runs_on_the_wheel_legged_humanoid() {
    let mut fx = Fixture::new("wheel_legged_humanoid");
    fx.randomize(3, 0.03, 0.1);
    let mut bal =
        with_params("cone_frame = 'contact'", &fx.robot, |p| CentroidalBalance::create(p, &fx.robot)).unwrap();
    let mut ik = with_params(&seed_stack(&fx.robot), &fx.robot, |p| TaskPriorityIk::create(p, &fx.robot)).unwrap();
    let mut w = make("cone_frame = 'contact'", &fx);
    let mut frame = fx.frame();
    bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    ik.process(&fx.ctx(), &mut frame.access(SEED_STACK_CLAIMS)).unwrap();
    w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
    assert!(frame.command.tau_ff.iter().all(|t| t.is_finite()));
    assert_eq!(w.counters()[0], ("qp_failures", 0.0));
}

#[test]
#[ignore]
fn timing_point_foot() {
    let mut fx = Fixture::point_foot();
    fx.randomize(1, 0.05, 0.2);
    let mut rng = SplitMix64::new(1);
    for backend in ["active_set", "clarabel"] {
        let mut w = make(&format!("backend = '{backend}'"), &fx);
        for single in [false, true] {
            let mut frame = random_frame(&fx, &mut rng, single, 0.3);
            let mut t = Vec::new();
            for _ in 0..2000 {
                let s = std::time::Instant::now();
                w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
                t.push(s.elapsed().as_secs_f64() * 1e6);
            }
            println!(
                "wbic {backend} point_foot {}: median {:.1} µs",
                if single { "single" } else { "double" },
                median_us(&mut t)
            );
        }
    }
}

/// `relax = "full"`: the torques reproduce q̈ and f in the full dynamics, and the
/// stance contacts' accelerations are (softly) zero, `J_c q̈ + J̇_c v ≈ 0`, which the
/// floating-base relaxation alone cannot guarantee in single stance.
#[test]
fn full_relaxation_keeps_contacts_consistent() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(9);
    let mut w = make("relax = 'full'\ncontact_weight = 1.0e6", &fx);
    let mut wb = make("", &fx);
    let (mut worst, mut worst_fb, mut checked) = (0.0f64, 0.0f64, 0);
    for trial in 0..60 {
        fx.randomize(trial, 0.1, 0.3);
        let mut frame = random_frame(&fx, &mut rng, trial % 2 == 0, 0.3);
        let mut frame_b = frame.clone();
        w.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
        wb.process(&fx.ctx(), &mut frame_b.access(Wbic::CLAIMS)).unwrap();
        if w.generalized_torque().rows(6, 6).iter().zip(&fx.robot.joints).any(|(t, j)| t.abs() > j.torque_limit) {
            continue;
        }
        let d = &fx.dynamics.data;
        let mut r = &d.mass_matrix * w.qdd() + &d.nle;
        for k in 0..2 {
            if w.stance()[k] {
                r -= fx.dynamics.contact_jacobians[k].fixed_rows::<3>(0).transpose() * w.forces()[k];
                let acc = |q: &DVector<f64>| {
                    fx.dynamics.contact_jacobians[k].fixed_rows::<3>(0) * q + fx.dynamics.contact_drifts[k].linear
                };
                worst = worst.max(acc(w.qdd()).norm());
                worst_fb = worst_fb.max(acc(wb.qdd()).norm());
                assert!(in_pyramid(0.6, 6, &w.forces()[k], 1e-6), "force {} outside the cone", w.forces()[k]);
            }
        }
        for i in 0..6 {
            r[6 + i] -= frame.command.tau_ff[i];
        }
        assert!(r.norm() < 1e-6, "dynamics residual {r}");
        checked += 1;
    }
    assert!(checked > 20);
    assert!(worst < 0.05, "contact acceleration {worst} m/s² (floating-base relaxation: {worst_fb})");
    assert!(worst_fb > 10.0 * worst, "floating base {worst_fb} vs full {worst}");
}

#[test]
fn moment_weight_keeps_the_balance_moment_about_the_com() {
    // In single support the 6 floating-base rows leave δf free to change the yaw moment
    // about the CoM; a large yaw moment weight keeps the moment of f_qp.
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(9);
    let mut free = make("accel_weight = 1.0", &fx);
    let mut held = make("accel_weight = 1.0\nmoment_weight = [0.0, 0.0, 1.0e6]", &fx);
    let yaw_moment = |fx: &Fixture, f: &[Vector3<f64>], stance: &[bool]| -> f64 {
        let c = fx.dynamics.data.com;
        (0..2).filter(|&k| stance[k]).map(|k| (fx.dynamics.contact_points[k].position - c).cross(&f[k]).z).sum()
    };
    let (mut worst_free, mut worst_held) = (0.0f64, 0.0f64);
    for trial in 0..30 {
        fx.randomize(100 + trial, 0.1, 0.3);
        let frame0 = random_frame(&fx, &mut rng, true, 0.5);
        let want = yaw_moment(&fx, &frame0.forces.iter().map(|f| f.force).collect::<Vec<_>>(), &[true, false]);
        let mut frame = frame0.clone();
        free.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
        worst_free = worst_free.max((yaw_moment(&fx, free.forces(), free.stance()) - want).abs());
        let mut frame = frame0.clone();
        held.process(&fx.ctx(), &mut frame.access(Wbic::CLAIMS)).unwrap();
        worst_held = worst_held.max((yaw_moment(&fx, held.forces(), held.stance()) - want).abs());
        check_dynamics(&fx, &held, &frame, 1e-5);
    }
    assert!(worst_free > 0.05, "without the weight the QP changes the yaw moment ({worst_free} N·m)");
    assert!(worst_held < 1e-3 * worst_free.max(1.0), "held {worst_held} N·m, free {worst_free} N·m");
}
