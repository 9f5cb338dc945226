use super::*;
use stride_core::qp::testing::SplitMix64;
use wbc_tasks::cone::in_pyramid;
use wbc_tasks::testing::{Fixture, median_us, with_params};

fn make(params: &str, fx: &Fixture) -> CentroidalBalance {
    with_params(params, &fx.robot, |p| CentroidalBalance::create(p, &fx.robot)).expect("create")
}

fn random_wrench(rng: &mut SplitMix64, mass: f64) -> Vector6<f64> {
    Vector6::new(
        rng.uniform(-200.0, 200.0),
        rng.uniform(-200.0, 200.0),
        rng.uniform(-100.0, 4.0 * mass * 9.81),
        rng.uniform(-40.0, 40.0),
        rng.uniform(-40.0, 40.0),
        rng.uniform(-20.0, 20.0),
    )
}

#[test]
fn friction_cone_never_violated() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(42);
    for backend in ["active_set", "clarabel"] {
        let mut bal = make(
            &format!("mu = 0.5\nedges = 4\nmin_normal_force = 5.0\nmax_normal_force = 400.0\nbackend = '{backend}'"),
            &fx,
        );
        for trial in 0..300 {
            if trial % 20 == 0 {
                fx.randomize(trial, 0.1, 0.5);
            }
            let stance = match trial % 3 {
                0 => [true, true],
                1 => [true, false],
                _ => [false, true],
            };
            let b = random_wrench(&mut rng, bal.mass);
            bal.distribute(&fx.ctx(), &stance, &b).expect("solves");
            assert!(bal.rho.iter().all(|&r| r >= -1e-9), "ρ ≥ 0 violated");
            for (&f, &in_stance) in bal.forces().iter().zip(stance.iter()) {
                if in_stance {
                    assert!(in_pyramid(0.5, 4, &f, 1e-6), "{backend} trial {trial}: force {f} outside the cone");
                    assert!(f.z >= 5.0 - 1e-6 && f.z <= 400.0 + 1e-6, "normal force {} out of bounds", f.z);
                } else {
                    assert_eq!(f, Vector3::zeros());
                }
            }
        }
    }
}

#[test]
fn feasible_wrench_is_reproduced() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(7);
    let mut bal = make("regularization = 1e-7\nwrench_weights = [1, 1, 1, 10, 10, 10]", &fx);
    for trial in 0..50 {
        fx.randomize(trial, 0.1, 0.0);
        let stance = [true, true];
        bal.distribute(&fx.ctx(), &stance, &Vector6::zeros()).unwrap(); // builds A F
        let rho: DVector<f64> = DVector::from_fn(bal.rho.len(), |_, _| rng.uniform(0.0, 30.0));
        let b6 = &bal.af * &rho;
        let b = Vector6::from_iterator(b6.iter().copied());
        bal.distribute(&fx.ctx(), &stance, &b).unwrap();
        let err = (bal.resultant() - b).norm();
        assert!(err < 1e-3 * b.norm(), "trial {trial}: |AFρ − b| = {err:e}, |b| = {}", b.norm());
    }
}

#[test]
fn single_support_point_foot_does_least_squares() {
    let mut fx = Fixture::point_foot();
    let w = [1.0, 1.0, 1.0, 5.0, 5.0, 5.0];
    let mut bal = make("regularization = 1e-8\nwrench_weights = [1, 1, 1, 5, 5, 5]\nmu = 1.0", &fx);
    let s = nalgebra::Matrix6::from_diagonal(&Vector6::from_row_slice(&w));
    let mut checked = 0;
    for trial in 0..20 {
        fx.randomize(trial, 0.05, 0.0);
        let r = fx.dynamics.contact_points[0].position - fx.dynamics.data.com;
        let mut bm = nalgebra::Matrix6x3::zeros();
        bm.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
        bm.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&r));
        let b = Vector6::new(3.0, -2.0, 180.0, 4.0, -3.0, 1.5 + trial as f64 * 0.1);
        let f_ls = (bm.transpose() * s * bm).try_inverse().unwrap() * bm.transpose() * s * b;
        if !in_pyramid(1.0, 6, &f_ls, -1e-3) {
            continue; // least-squares optimum outside the cone: not this test's case
        }
        checked += 1;
        bal.distribute(&fx.ctx(), &[true, false], &b).unwrap();
        let f = bal.forces()[0];
        assert!((f - f_ls).norm() < 1e-4 * f_ls.norm(), "trial {trial}: QP {f} vs LS {f_ls}");
        assert_eq!(bal.forces()[1], Vector3::zeros());
        // A point foot cannot produce the moment about its own contact line: residual remains.
        let res = bal.resultant() - b;
        let res_ls = bm * f_ls - b;
        assert!(res.norm() > 0.1 && (res - res_ls).norm() < 1e-3 * res_ls.norm());
    }
    assert!(checked >= 10, "only {checked} cases checked");
}

#[test]
fn backends_agree() {
    let mut fx = Fixture::point_foot();
    let mut rng = SplitMix64::new(99);
    // α = 1e-2: with the default 1e-4 the internal (foot-to-foot squeeze) force
    // costs almost nothing, and Clarabel's 1e-8 gap leaves ~0.2 N on it.
    let mut a = make("backend = 'active_set'\nmin_normal_force = 2.0\nregularization = 1e-2", &fx);
    let mut c = make("backend = 'clarabel'\nmin_normal_force = 2.0\nregularization = 1e-2", &fx);
    for trial in 0..100 {
        fx.randomize(trial, 0.1, 0.3);
        let stance = if trial % 4 == 3 { [true, false] } else { [true, true] };
        let b = random_wrench(&mut rng, a.mass);
        a.distribute(&fx.ctx(), &stance, &b).unwrap();
        c.distribute(&fx.ctx(), &stance, &b).unwrap();
        // Same optimum value (Clarabel stops at 1e-8 relative gap; the cost is
        // nearly flat along ρ's null directions, so forces agree less tightly).
        let (ja, jc) = (a.qp.objective(&a.rho), c.qp.objective(&c.rho));
        assert!((ja - jc).abs() < 1e-6 * (1.0 + ja.abs()), "trial {trial}: objective {ja} vs {jc}");
        assert!(ja <= jc + 1e-9 * (1.0 + ja.abs()), "active set is not the better optimum");
        for k in 0..2 {
            let (fa, fc) = (a.forces()[k], c.forces()[k]);
            assert!((fa - fc).norm() < 0.05 + 1e-3 * fa.norm(), "trial {trial} contact {k}: {fa} vs {fc}");
        }
    }
}

#[test]
fn standing_holds_the_weight_and_bad_input_falls_back() {
    let fx = Fixture::point_foot();
    let mut bal = make("", &fx);
    let mut frame = fx.frame();
    bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    let total: Vector3<f64> = frame.forces.iter().map(|f| f.force).sum();
    let mg = bal.mass * 9.81;
    assert!((total - Vector3::new(0.0, 0.0, mg)).norm() < 1e-2 * mg, "total {total}");
    assert!(frame.forces.iter().all(|f| f.active));
    // composite inertia is symmetric positive definite
    let i = CentroidalBalance::composite_inertia(&fx.ctx());
    assert!((i - i.transpose()).norm() < 1e-12 && i.symmetric_eigenvalues().min() > 0.0);

    frame.plan.com.x = f64::NAN;
    bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    assert_eq!(bal.counters(), vec![("qp_failures", 1.0)]);
    assert!(frame.forces.iter().all(|f| f.force.iter().all(|x| x.is_finite())));
    frame.plan.contacts[1].stance = false;
    frame.plan.com.x = 0.0;
    bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    assert!(!frame.forces[1].active && frame.forces[1].force == Vector3::zeros());
}

#[test]
fn bad_params_rejected() {
    let fx = Fixture::point_foot();
    for bad in [
        "mu = 0.0",
        "edges = 2",
        "regularization = 0.0",
        "min_normal_force = 10.0\nmax_normal_force = 5.0",
        "backend = 'osqp'",
        "com_kp = [1, 2]",
        "foo = 1",
    ] {
        assert!(with_params(bad, &fx.robot, |p| CentroidalBalance::create(p, &fx.robot)).is_err(), "{bad} accepted");
    }
}

#[test]
fn runs_on_the_wheel_legged_humanoid() {
    let fx = Fixture::new("wheel_legged_humanoid");
    let mut bal = make("cone_frame = 'contact'", &fx);
    let mut frame = fx.frame();
    bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    let total: Vector3<f64> = frame.forces.iter().map(|f| f.force).sum();
    assert!((total.z - bal.mass * 9.81).abs() < 0.02 * bal.mass * 9.81, "{total}");
}

#[test]
#[ignore]
fn timing_point_foot() {
    let mut fx = Fixture::point_foot();
    fx.randomize(1, 0.05, 0.2);
    for backend in ["active_set", "clarabel"] {
        let mut bal = make(&format!("backend = '{backend}'"), &fx);
        for single in [false, true] {
            let mut frame = fx.frame();
            frame.plan.contacts[1].stance = !single;
            let mut t = Vec::new();
            for _ in 0..2000 {
                let s = std::time::Instant::now();
                bal.process(&fx.ctx(), &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
                t.push(s.elapsed().as_secs_f64() * 1e6);
            }
            println!(
                "centroidal_balance {backend} point_foot {}: median {:.1} µs",
                if single { "single" } else { "double" },
                median_us(&mut t)
            );
        }
    }
}

#[test]
fn momentum_damping_adds_minus_kh_times_centroidal_angular_momentum() {
    let mut fx = Fixture::point_foot();
    fx.randomize(3, 0.1, 0.8);
    let frame = fx.frame();
    let plain = make("", &fx).wrench_target(&fx.ctx(), &frame.plan);
    let damped = make("momentum_kd = [1.0, 2.0, 5.0]", &fx).wrench_target(&fx.ctx(), &frame.plan);
    // ω_d = 0 in the fixture's plan, so the added torque is −K_h k_G with k_G = (A_G v)_angular,
    // checked against the CCRBA directly.
    let mut data = stride_core::model::Data::new(&fx.robot.model);
    stride_core::algorithms::ccrba(&fx.robot.model, &mut data, &fx.q, &fx.v);
    let k_g = data.centroidal_momentum.fixed_rows::<3>(3).into_owned();
    assert!(k_g.norm() > 0.1, "the random state moves: {k_g}");
    let want = -Vector3::new(1.0, 2.0, 5.0).component_mul(&k_g);
    let got = (damped - plain).fixed_rows::<3>(3).into_owned();
    assert!((got - want).norm() < 1e-12, "{got} vs {want}");
    assert_eq!((damped - plain).fixed_rows::<3>(0).norm(), 0.0);
}

#[test]
fn orientation_integral_accumulates_the_error_and_is_clamped() {
    let mut fx = Fixture::point_foot();
    fx.randomize(4, 0.0, 0.0);
    let mut frame = fx.frame();
    // a constant 0.1 rad yaw error of the plan
    let yaw = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.1);
    frame.plan.base_rotation = yaw.matrix() * frame.plan.base_rotation;
    let mut bal = make(
        "orientation_kp = [0, 0, 0]\norientation_kd = [0, 0, 0]\norientation_ki = [0, 0, 2]\norientation_integral_limit = 0.05",
        &fx,
    );
    let izz = CentroidalBalance::composite_inertia(&fx.ctx())[(2, 2)];
    let ctx = fx.ctx(); // dt = 1 ms
    for _ in 0..300 {
        bal.process(&ctx, &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    }
    // ∫e dt = 0.1 · 0.3 s = 0.03 rad·s (below the 0.05 clamp): τ_z = I_zz·k_i·0.03
    let tau = bal.wrench_target(&ctx, &frame.plan)[5];
    let inertia = CentroidalBalance::composite_inertia(&ctx);
    let want = (inertia * Vector3::new(0.0, 0.0, 2.0 * 0.03))[2];
    assert!((tau - want).abs() < 1e-6 * want.abs().max(1.0), "{tau} vs {want} (I_zz {izz})");
    for _ in 0..1000 {
        bal.process(&ctx, &mut frame.access(CentroidalBalance::CLAIMS)).unwrap();
    }
    let tau = bal.wrench_target(&ctx, &frame.plan)[5];
    let want = (inertia * Vector3::new(0.0, 0.0, 2.0 * 0.05))[2];
    assert!((tau - want).abs() < 1e-6 * want.abs().max(1.0), "clamped: {tau} vs {want}");
}
