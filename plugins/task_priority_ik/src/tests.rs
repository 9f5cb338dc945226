use super::*;
use nalgebra::{DVector, Vector3};
use stride_core::spatial::{axis_angle, log3};
use wbc_tasks::testing::{Fixture, median_us, with_params};

fn make(params: &str, fx: &Fixture) -> TaskPriorityIk {
    with_params(params, &fx.robot, |p| TaskPriorityIk::create(p, &fx.robot)).expect("create")
}

const EXPLICIT: &str = r#"
tasks = [
  { kind = "contact", hold = "plan" },
  { kind = "body_orientation" },
  { kind = "com" },
  { kind = "frame_position", contact = "left_foot" },
  { kind = "frame_position", contact = "right_foot" },
  { kind = "joint_posture" },
]
"#;

/// What the stack's tasks read (the stage itself reads nothing more).
const READS: Claims = Claims::new(&[Slot::Plan, Slot::Swing], &[Slot::Joints]);

#[test]
fn seed_stack_builds_and_holds_still_at_the_plan() {
    let fx = Fixture::point_foot();
    let mut ik = make(EXPLICIT, &fx);
    assert_eq!(ik.len(), 3 + fx.robot.contacts.len() + 1);
    let mut frame = fx.frame();
    ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
    assert!(frame.joints.valid);
    assert!(ik.delta_q().norm() < 1e-9, "Δq = {}", ik.delta_q());
    assert!(frame.joints.a.iter().all(|x| x.is_finite()));
}

#[test]
fn bad_params_are_located_errors() {
    let fx = Fixture::point_foot();
    for bad in ["damping = -1.0", "dampin = 1.0", ""] {
        let r = with_params(bad, &fx.robot, |p| TaskPriorityIk::create(p, &fx.robot));
        assert!(r.is_err(), "{bad} accepted");
    }
}

#[test]
fn iterating_reaches_a_reachable_target() {
    let mut fx = Fixture::point_foot();
    let mut ik = make(EXPLICIT, &fx);
    let mut frame = fx.frame();
    frame.plan.com += Vector3::new(0.03, -0.02, -0.04);
    frame.plan.base_rotation = axis_angle(&Vector3::new(0.3, 0.2, 1.0).normalize(), 0.08) * frame.plan.base_rotation;
    let feet: Vec<Vector3<f64>> = frame.plan.contacts.iter().map(|c| c.target).collect();
    for _ in 0..30 {
        ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
        assert!(frame.joints.valid);
        let (q, v) = (frame.joints.q.clone(), DVector::zeros(fx.robot.model.nv));
        fx.set(&q, &v);
    }
    let d = &fx.dynamics.data;
    assert!((d.com - frame.plan.com).norm() < 1e-6, "com error {}", (d.com - frame.plan.com).norm());
    assert!(log3(&(frame.plan.base_rotation * d.o_m_i[1].rotation.transpose())).norm() < 1e-6);
    for (k, p) in feet.iter().enumerate() {
        assert!((fx.dynamics.contact_points[k].position - p).norm() < 1e-6);
    }
}

/// Single support: stance foot (1) > orientation (2) > CoM (3) > swing foot (4).
fn single_support_frame(fx: &Fixture) -> stride_core::control::ControlFrame {
    let mut frame = fx.frame();
    frame.plan.contacts[1].stance = false;
    frame.swing[1].active = true;
    frame.swing[1].position = fx.dynamics.contact_points[1].position + Vector3::new(0.05, 0.02, 0.08);
    frame.swing[1].velocity = Vector3::new(0.3, 0.0, 0.5);
    frame.swing[1].acceleration = Vector3::new(0.0, 1.0, -2.0);
    frame.plan.com += Vector3::new(0.0, 0.06, 0.01);
    frame.plan.com_velocity = Vector3::new(0.1, 0.2, 0.0);
    frame.plan.com_acceleration = Vector3::new(0.5, -1.0, 0.3);
    frame.plan.base_angular_velocity = Vector3::new(0.1, -0.2, 0.3);
    frame.plan.base_rotation = axis_angle(&Vector3::z(), 0.1) * frame.plan.base_rotation;
    frame
}

#[test]
fn lower_priorities_never_disturb_higher_ones() {
    let mut fx = Fixture::point_foot();
    let stack = [
        "{ kind = \"contact\", hold = \"plan\" }",
        "{ kind = \"body_orientation\" }",
        "{ kind = \"com\" }",
        "{ kind = \"frame_position\", contact = \"right_foot\" }",
    ];
    for seed in 0..20 {
        fx.randomize(seed, 0.1, 0.5);
        let mut frame = single_support_frame(&fx);
        frame.plan.contacts[0].target += Vector3::new(0.01, 0.0, -0.005);
        let mut results = Vec::new();
        for n in 1..=stack.len() {
            let text = format!("tasks = [{}]", stack[..n].join(", "));
            let mut ik = make(&text, &fx);
            ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
            let j: Vec<_> = (0..n).map(|i| ik.task_output(i).jacobian.clone()).collect();
            results.push((ik.delta_q().clone(), frame.joints.v.clone(), frame.joints.a.clone(), j));
        }
        for n in 1..stack.len() {
            let (dq0, v0, a0, j0) = &results[n - 1];
            let (dq1, v1, a1, _) = &results[n];
            for (i, ji) in j0.iter().enumerate() {
                // What task n+1 added must be invisible to every task i ≤ n.
                for (what, x0, x1) in [("Δq", dq0, dq1), ("v", v0, v1), ("a", a0, a1)] {
                    let leak = (ji * (x1 - x0)).norm();
                    let scale = 1.0 + (x1 - x0).norm();
                    assert!(leak < 1e-5 * scale, "seed {seed}: task {} {what} leaks {leak:e} into task {i}", n);
                }
            }
        }
    }
}

#[test]
fn accelerations_satisfy_the_top_task() {
    let mut fx = Fixture::point_foot();
    let mut ik = make(EXPLICIT, &fx);
    for seed in 0..20 {
        fx.randomize(100 + seed, 0.15, 1.0);
        let mut frame = if seed % 2 == 0 { single_support_frame(&fx) } else { fx.frame() };
        ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
        assert!(frame.joints.valid);
        let t = ik.task_output(0);
        // Contact task: ẍ = 0 on stance rows.
        let r = &t.jacobian * &frame.joints.a + &t.drift - &t.acceleration;
        assert!(r.norm() < 1e-8, "seed {seed}: J q̈ + J̇ q̇ − ẍ = {r}");
        let rv = &t.jacobian * &frame.joints.v - &t.velocity;
        assert!(rv.norm() < 1e-8);
        for k in 0..2 {
            if frame.plan.contacts[k].stance {
                let foot = fx.dynamics.contact_jacobians[k].fixed_rows::<3>(0) * &frame.joints.a
                    + fx.dynamics.contact_drifts[k].linear;
                assert!(foot.norm() < 1e-8);
            }
        }
    }
}

#[test]
fn non_finite_input_falls_back() {
    let mut fx = Fixture::point_foot();
    let mut ik = make(EXPLICIT, &fx);
    let mut frame = fx.frame();
    frame.plan.com.x = f64::NAN;
    ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
    assert!(!frame.joints.valid);
    assert!(frame.joints.q.iter().chain(frame.joints.a.iter()).all(|x| x.is_finite()));
    assert_eq!(ik.counters()[0], ("ik_failures", 1.0));
    fx.randomize(3, 0.05, 0.1);
    let mut frame = fx.frame();
    ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
    assert!(frame.joints.valid);
}

#[test]
fn runs_on_the_wheel_legged_humanoid() {
    let mut fx = Fixture::new("wheel_legged_humanoid");
    let stack = r#"
tasks = [
  { kind = "rolling_contact" },
  { kind = "body_orientation" },
  { kind = "com" },
  { kind = "wheel_drive" },
  { kind = "joint_posture" },
]
"#;
    let mut ik = make(stack, &fx);
    fx.randomize(7, 0.05, 0.2);
    let mut frame = fx.frame();
    frame.plan.com.z -= 0.02;
    ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
    assert!(frame.joints.valid);
}

/// Median process time (run with `--release -- --ignored --nocapture`).
#[test]
#[ignore]
fn timing_point_foot() {
    let mut fx = Fixture::point_foot();
    fx.randomize(1, 0.05, 0.2);
    let mut ik = make(EXPLICIT, &fx);
    for (name, frame) in [("double", fx.frame()), ("single", single_support_frame(&fx))] {
        let mut frame = frame;
        let mut t = Vec::new();
        for _ in 0..2000 {
            let s = std::time::Instant::now();
            ik.process(&fx.ctx(), &mut frame.access(READS)).unwrap();
            t.push(s.elapsed().as_secs_f64() * 1e6);
        }
        println!("task_priority_ik point_foot {name} support: median {:.1} µs", median_us(&mut t));
    }
}
