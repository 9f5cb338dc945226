use super::*;
use std::path::{Path, PathBuf};
use stride_core::control::{ContactPlan, ControlFrame, OperatorCommand, RobotDynamics};
use stride_core::wire::State;

fn robot() -> Robot {
    Robot::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/point_foot")).unwrap()
}

const R: f64 = 0.032;

fn problem() -> SwingProblem {
    SwingProblem {
        p0: Vector3::new(0.0, -0.105, R),
        v0: Vector3::zeros(),
        a0: Vector3::zeros(),
        target: Vector3::new(0.25, -0.12, R),
        elapsed: 0.0,
        duration: 0.3,
        z_liftoff: R,
    }
}

fn check_boundaries(poly: &Poly, pr: &SwingProblem, now: f64, tol: f64) {
    let (p, v, a) = poly.at(now);
    assert!((p - pr.p0).norm() < tol, "p(0) {p:?} vs {:?}", pr.p0);
    assert!((v - pr.v0).norm() < tol, "v(0) {v:?} vs {:?}", pr.v0);
    assert!((a - pr.a0).norm() < tol * 10.0, "a(0) {a:?} vs {:?}", pr.a0);
    let (p, v, a) = poly.at(poly.end_time());
    assert!((p - pr.target).norm() < tol, "p(T) {p:?}");
    assert!(v.norm() < tol, "v(T) {v:?}");
    assert!(a.norm() < tol * 10.0, "a(T) {a:?}");
}

#[test]
fn boundary_conditions_apex_and_clearance() {
    for backend in [QpBackend::ActiveSet, QpBackend::Clarabel] {
        let mut qp = SwingQp::new(SwingParams { backend, ..Default::default() });
        let pr = problem();
        let poly = qp.solve(&pr, 1.0).unwrap();
        assert!(qp.last_had_apex);
        check_boundaries(&poly, &pr, 1.0, 1e-6);
        // apex: height and zero vertical velocity at half the swing
        let (p, v, _) = poly.at(1.0 + 0.15);
        assert!((p.z - (R + 0.1)).abs() < 1e-6, "{backend:?} apex {}", p.z);
        assert!(v.z.abs() < 1e-6);
        // dense sampling: never below the ground; above ground + clearance inside the window
        let mut zmax = f64::NEG_INFINITY;
        for i in 0..=3000 {
            let ph = i as f64 / 3000.0;
            let (p, _, _) = poly.at(1.0 + ph * 0.3);
            zmax = zmax.max(p.z);
            assert!(p.z >= R - 1e-7, "{backend:?} below ground at {ph}: {}", p.z);
            // the floor is enforced at 16 samples; between them allow the floor's own change
            // over one sample spacing
            let floor = R + 0.02 * clearance_profile(ph, [0.1, 0.7]);
            assert!(p.z >= floor - 0.02 / 0.15 / 17.0 - 1e-6, "{backend:?} clearance at {ph}: {} < {floor}", p.z);
        }
        assert!(zmax < R + 0.1 + 0.02, "overshoot {zmax}");
    }
}

#[test]
fn clearance_rows_bind_when_the_free_polynomial_dips() {
    // Late in the swing, moving fast downwards and sideways: without the clearance rows the
    // polynomial would undershoot the ground before landing.
    let mut qp = SwingQp::new(SwingParams::default());
    let pr = SwingProblem {
        p0: Vector3::new(0.2, -0.1, R + 0.03),
        v0: Vector3::new(0.5, 0.0, -1.5),
        a0: Vector3::zeros(),
        elapsed: 0.2,
        ..problem()
    };
    let poly = qp.solve(&pr, 0.0).unwrap();
    check_boundaries(&poly, &pr, 0.0, 1e-6);
    assert!(!qp.last_had_apex);
    for i in 0..=2000 {
        let (p, _, _) = poly.at(i as f64 / 2000.0 * poly.d);
        assert!(p.z >= R - 2e-4, "dip at {i}: {}", p.z);
    }
    assert!(qp.last_info.unwrap().active_set_size > 18, "{:?}", qp.last_info);
}

#[test]
fn landing_velocity_param() {
    let mut qp = SwingQp::new(SwingParams { landing_velocity: 0.2, ..Default::default() });
    let poly = qp.solve(&problem(), 0.0).unwrap();
    let (_, v, _) = poly.at(poly.end_time());
    assert!((v.z + 0.2).abs() < 1e-6 && v.xy().norm() < 1e-6, "{v:?}");
}

struct Harness {
    robot: Robot,
    dynamics: RobotDynamics,
    state: State,
    q: DVector<f64>,
    v: DVector<f64>,
    frame: ControlFrame,
}

impl Harness {
    fn new() -> Self {
        let robot = robot();
        let mut dynamics = RobotDynamics::new(&robot);
        let q = robot.standing_q.clone();
        let v = DVector::zeros(robot.model.nv);
        dynamics.update(&robot, &q, &v);
        let frame = ControlFrame::new(&robot);
        Harness { robot, dynamics, state: State::default(), q, v, frame }
    }
    fn tick(&mut self, st: &mut SwingPolynomial, time: f64, dt: f64) -> Result<(), StageError> {
        let ctx = TickContext {
            tick: 0,
            time,
            dt,
            robot: &self.robot,
            state: &self.state,
            q: &self.q,
            v: &self.v,
            dynamics: &self.dynamics,
            operator: OperatorCommand::default(),
        };
        st.process(&ctx, &mut self.frame.access(SwingPolynomial::CLAIMS))
    }
}

/// Drive the stage over a swing of the right foot (index 1) with dt = 1 ms; the measured foot
/// follows the reference. Returns the outputs.
fn run(
    st: &mut SwingPolynomial,
    h: &mut Harness,
    duration: impl Fn(f64) -> f64,
    target: impl Fn(f64) -> Vector3<f64>,
) -> Vec<SwingReference> {
    let dt = 0.001;
    let start = h.dynamics.contact_points[1].position;
    let mut out = Vec::new();
    let mut t = 0.0;
    h.dynamics.contact_points[1].position = Vector3::new(start.x, start.y, R);
    while t < duration(t) - 1e-9 {
        h.frame.plan.contacts[0] = ContactPlan::stance(h.dynamics.contact_points[0].position);
        h.frame.plan.contacts[1] = ContactPlan::swing(target(t), t, duration(t));
        h.tick(st, 10.0 + t, dt).unwrap();
        let r = h.frame.swing[1];
        assert!(r.active && !h.frame.swing[0].active);
        h.dynamics.contact_points[1].position = r.position;
        out.push(r);
        t += dt;
    }
    out
}

fn assert_continuous(out: &[SwingReference], dt: f64, da_max: Option<f64>) {
    for w in out.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let dp = (b.position - a.position).norm();
        let vmean = 0.5 * (a.velocity + b.velocity).norm();
        assert!(dp <= vmean * dt + 2e-6, "position jump {dp} (v {vmean})");
        let dv = (b.velocity - a.velocity).norm();
        let amean = 0.5 * (a.acceleration + b.acceleration).norm();
        assert!(dv <= amean * dt + 2e-3, "velocity jump {dv} (a {amean})");
        if let Some(m) = da_max {
            let da = (b.acceleration - a.acceleration).norm();
            assert!(da < m, "acceleration jump {da}");
        }
    }
}

#[test]
fn replanning_every_tick_is_continuous_and_lands() {
    let mut h = Harness::new();
    let mut st = SwingPolynomial::from_params(SwingParams::default(), &h.robot).unwrap();
    let land = Vector3::new(0.2, -0.12, R);
    let out = run(&mut st, &mut h, |_| 0.3, |_| land);
    assert_continuous(&out, 0.001, Some(10.0));
    let last = out.last().unwrap();
    assert!((last.position - land).norm() < 1e-3, "{:?}", last.position);
    assert!(last.velocity.norm() < 0.05, "{:?}", last.velocity);
    let zmax = out.iter().map(|r| r.position.z).fold(f64::NEG_INFINITY, f64::max);
    assert!((zmax - (R + 0.1)).abs() < 2e-3, "apex {zmax}");
    assert!(out.iter().all(|r| r.position.z >= R - 1e-6));
    assert_eq!(st.qp_failures(), 0);
    // Re-planned every tick from its own reference with a fixed target and duration, the
    // trajectory stays close to the one planned at lift-off (optimality of the tail).
    let mut qp = SwingQp::new(SwingParams::default());
    let start = Vector3::new(0.0, -0.105, R);
    let one = qp.solve(&SwingProblem { p0: start, target: land, ..problem() }, 10.0).unwrap();
    let mut worst = 0.0f64;
    let mut worst_v = 0.0f64;
    for (i, r) in out.iter().enumerate() {
        let (p, v, a) = one.at(10.0 + (i + 1) as f64 * 0.001);
        worst = worst.max((p - r.position).norm());
        worst_v = worst_v.max((v - r.velocity).norm());
        let _ = a;
    }
    eprintln!("re-planned vs one-shot: max |Δp| {worst:.2e} m, max |Δv| {worst_v:.2e} m/s");
    // Not exact: the apex rows are dropped when the apex is 5 % of the remaining swing ahead,
    // and the clearance samples slide; measured 4.8 mm.
    assert!(worst < 1e-2, "re-planned deviates from the one-shot plan by {worst}");
}

#[test]
fn replanning_with_moving_target_and_shortened_duration_stays_continuous() {
    let mut h = Harness::new();
    let mut st = SwingPolynomial::from_params(SwingParams::default(), &h.robot).unwrap();
    // the planner adapts: landing point moves 10 cm forward and the step shortens from 0.3 to 0.24 s mid-swing
    let target =
        |t: f64| if t < 0.1 { Vector3::new(0.1, -0.12, R) } else { Vector3::new(0.2 + 0.2 * (t - 0.1), -0.15, R) };
    let duration = |t: f64| if t < 0.1 { 0.3 } else { 0.24 };
    let out = run(&mut st, &mut h, duration, target);
    assert_continuous(&out, 0.001, None);
    let last = out.last().unwrap();
    // the last min_horizon (10 ms) is not re-planned: the target moved 2 mm since
    assert!((last.position - target(0.24)).norm() < 3e-3, "{:?} vs {:?}", last.position, target(0.24));
    assert!(out.iter().all(|r| r.position.z >= R - 1e-6));
    assert_eq!(st.qp_failures(), 0);
}

#[test]
fn stance_contacts_are_inactive() {
    let mut h = Harness::new();
    let mut st = SwingPolynomial::from_params(SwingParams::default(), &h.robot).unwrap();
    h.tick(&mut st, 0.0, 0.001).unwrap();
    assert!(h.frame.swing.iter().all(|s| !s.active));
}

#[test]
fn qp_failure_keeps_previous_polynomial() {
    let mut h = Harness::new();
    let mut st = SwingPolynomial::from_params(SwingParams::default(), &h.robot).unwrap();
    let land = Vector3::new(0.2, -0.12, R);
    h.frame.plan.contacts[1] = ContactPlan::swing(land, 0.0, 0.3);
    h.tick(&mut st, 0.0, 0.001).unwrap();
    let first = h.frame.swing[1];
    // a NaN target: the QP is not solved, the previous polynomial continues
    h.frame.plan.contacts[1] = ContactPlan::swing(Vector3::new(f64::NAN, 0.0, 0.0), 0.001, 0.3);
    h.tick(&mut st, 0.001, 0.001).unwrap();
    assert_eq!(st.qp_failures(), 1);
    let r = h.frame.swing[1];
    assert!(r.active && r.position.iter().all(|x| x.is_finite()));
    assert!((r.position - first.position).norm() < 1e-3);
    // an infeasible problem (foot far below the ground inside the clearance window)
    let pr = SwingProblem { p0: Vector3::new(0.0, 0.0, -5.0), elapsed: 0.14, ..problem() };
    let infeasible = st.qp.solve(&pr, 0.0).map(|_| ());
    assert!(matches!(infeasible, Err(QpError::Infeasible { .. })), "{infeasible:?}");
    // NaN measurement at lift-off with no previous plan: holds the target, no panic
    let mut st2 = SwingPolynomial::from_params(SwingParams::default(), &h.robot).unwrap();
    h.dynamics.contact_points[1].position = Vector3::new(f64::NAN, 0.0, 0.0);
    h.frame.plan.contacts[1] = ContactPlan::swing(land, 0.0, 0.3);
    h.tick(&mut st2, 0.0, 0.001).unwrap();
    assert_eq!(st2.qp_failures(), 1);
    assert_eq!(h.frame.swing[1].position, land);
    assert!(st2.counters().contains(&("qp_failures", 1.0)));
}

#[test]
fn params_parse_and_reject_unknown_keys() {
    let r = robot();
    let text = "swing_height = 0.08\nn_samples = 10\n";
    let table: toml::Table = text.parse().unwrap();
    let params = Params::new(&table, Path::new("x.toml"), text, 0..text.len(), "stages[1].params");
    let st = SwingPolynomial::create(&params, &r).unwrap();
    assert_eq!(st.qp.params.swing_height, 0.08);
    assert_eq!(st.qp.params.clearance, 0.02);
    let text = "swing_hieght = 0.08\n";
    let table: toml::Table = text.parse().unwrap();
    let params = Params::new(&table, Path::new("x.toml"), text, 0..text.len(), "stages[1].params");
    assert!(SwingPolynomial::create(&params, &r).err().unwrap().to_string().contains("swing_hieght"));
}

#[test]
fn qp_timing_measurement() {
    for backend in [QpBackend::ActiveSet, QpBackend::Clarabel] {
        let mut qp = SwingQp::new(SwingParams { backend, ..Default::default() });
        let pr = SwingProblem { elapsed: 0.05, v0: Vector3::new(0.5, 0.0, 0.6), ..problem() };
        let n = 1000;
        let mut times = Vec::with_capacity(n);
        for _ in 0..n {
            let t0 = std::time::Instant::now();
            let p = qp.solve(&pr, 0.0).unwrap();
            times.push(t0.elapsed().as_secs_f64() * 1e6);
            std::hint::black_box(p);
        }
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        eprintln!(
            "swing QP (22 vars, 20 eq, 16 ineq) {backend:?}: median {:.1} µs, p99 {:.1} µs",
            times[n / 2],
            times[n * 99 / 100]
        );
    }
}
