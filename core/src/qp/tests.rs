//! Tests of both QP backends: hand-solvable problems, random problems cross-checked
//! against each other and against the KKT conditions, a friction-cone QP.

use super::testing::{friction_cone_problem, kkt_residuals, random_problem};
use super::*;
use nalgebra::DVector;

const TOL: f64 = 1e-6;

/// Clarabel with tolerances tighter than its defaults (1e-8): an interior-point
/// method leaves weakly active constraints about √tol inside, which would exceed
/// the 1e-6 used here.
fn tight_clarabel(n: usize, n_eq: usize, n_ineq: usize) -> ClarabelSolver {
    let settings = clarabel::solver::DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-13,
        tol_gap_rel: 1e-13,
        tol_feas: 1e-11,
        tol_ktratio: 1e-9,
        ..Default::default()
    };
    ClarabelSolver::with_settings(n, n_eq, n_ineq, settings)
}

fn both(n: usize, n_eq: usize, n_ineq: usize) -> [Box<dyn QpSolver>; 2] {
    [Box::new(tight_clarabel(n, n_eq, n_ineq)), make_solver(QpBackend::ActiveSet, n, n_eq, n_ineq)]
}

/// Solve with both backends, check x against `expected` and the KKT conditions.
fn check_both(qp: &QpProblem, expected: &[f64]) -> Vec<QpInfo> {
    let (n, e, m) = qp.dims();
    let mut infos = Vec::new();
    for mut s in both(n, e, m) {
        let mut x = DVector::zeros(n);
        let info = s.solve(qp, &mut x).unwrap_or_else(|err| panic!("{}: {err}", s.name()));
        for i in 0..n {
            assert!((x[i] - expected[i]).abs() < TOL, "{}: x = {x}, expected {expected:?}", s.name());
        }
        let kkt = kkt_residuals(qp, &x, s.duals());
        assert!(kkt.max() < TOL, "{}: KKT {kkt:?}", s.name());
        assert!((info.objective - qp.objective(&x)).abs() < 1e-12);
        infos.push(info);
    }
    infos
}

#[test]
fn unconstrained() {
    // ½(2x₀² + x₁²) − 2x₀ − x₁ ⇒ x = (1, 1)
    let mut qp = QpProblem::new(2, 0, 0);
    qp.p[(0, 0)] = 2.0;
    qp.p[(1, 1)] = 1.0;
    qp.q.copy_from_slice(&[-2.0, -1.0]);
    let infos = check_both(&qp, &[1.0, 1.0]);
    assert_eq!(infos[1].active_set_size, 0);
    assert!((infos[1].objective + 1.5).abs() < 1e-12);
}

#[test]
fn one_active_bound() {
    // ½‖x − (2, −1)‖², x₀ ≤ 1, x₁ ≥ −3 (inactive) ⇒ x = (1, −1)
    let mut qp = QpProblem::new(2, 0, 0);
    qp.p.fill_with_identity();
    qp.q.copy_from_slice(&[-2.0, 1.0]);
    qp.ub[0] = 1.0;
    qp.lb[1] = -3.0;
    let infos = check_both(&qp, &[1.0, -1.0]);
    assert_eq!(infos[1].active_set_size, 1);
    let mut s = ActiveSetSolver::new(2, 0, 0);
    let mut x = DVector::zeros(2);
    s.solve(&qp, &mut x).unwrap();
    let act: Vec<_> = s.active_set().collect();
    assert_eq!(act, vec![(ConstraintRef::BoundUpper(0), 1.0)]);
    assert!((s.duals().z_bound[0] - 1.0).abs() < 1e-12);
}

#[test]
fn one_sided_inequality_rows() {
    // ½‖x‖² − x₀ − x₁, x₀ + x₁ ≤ 1 (active), x₀ − x₁ ≥ −10 (inactive) ⇒ x = (½, ½)
    let mut qp = QpProblem::new(2, 0, 2);
    qp.p.fill_with_identity();
    qp.q.copy_from_slice(&[-1.0, -1.0]);
    qp.c.copy_from_slice(&[1.0, 1.0, 1.0, -1.0]); // column-major: rows (1,1), (1,−1)
    qp.u[0] = 1.0;
    qp.l[1] = -10.0;
    check_both(&qp, &[0.5, 0.5]);
    // and the same from below: −(x₀ + x₁) ≥ −1 written as a lower side
    qp.c.copy_from_slice(&[-1.0, 1.0, -1.0, -1.0]);
    qp.u[0] = f64::INFINITY;
    qp.l[0] = -1.0;
    check_both(&qp, &[0.5, 0.5]);
}

#[test]
fn equality_only() {
    // ½‖x‖², x₀ + x₁ + x₂ = 3 ⇒ x = (1, 1, 1)
    let mut qp = QpProblem::new(3, 1, 0);
    qp.p.fill_with_identity();
    qp.a_eq.fill(1.0);
    qp.b_eq[0] = 3.0;
    let infos = check_both(&qp, &[1.0, 1.0, 1.0]);
    assert_eq!(infos[1].active_set_size, 1);
}

#[test]
fn degenerate_and_redundant_constraints() {
    // ½‖x − (2, 2)‖², x₀ + x₁ = 2 written twice (and once scaled by 2),
    // x₀ ≤ 1 twice, the same half-space once more as a C row, and l = u row x₀ − x₁ = 0.
    // ⇒ x = (1, 1), with more constraints active than linearly independent.
    let mut qp = QpProblem::new(2, 3, 3);
    qp.p.fill_with_identity();
    qp.q.copy_from_slice(&[-2.0, -2.0]);
    for (i, s) in [1.0, 1.0, 2.0].into_iter().enumerate() {
        qp.a_eq[(i, 0)] = s;
        qp.a_eq[(i, 1)] = s;
        qp.b_eq[i] = 2.0 * s;
    }
    qp.c[(0, 0)] = 1.0;
    qp.u[0] = 1.0;
    qp.c[(1, 0)] = 1.0;
    qp.u[1] = 1.0;
    qp.c[(2, 0)] = 1.0;
    qp.c[(2, 1)] = -1.0;
    qp.l[2] = 0.0;
    qp.u[2] = 0.0;
    qp.ub[0] = 1.0;
    let infos = check_both(&qp, &[1.0, 1.0]);
    assert!(infos[1].active_set_size <= 2);

    // Weakly active bound (zero multiplier): min ½‖x‖², x₀ ≥ 0 ⇒ x = 0.
    let mut qp = QpProblem::new(2, 0, 0);
    qp.p.fill_with_identity();
    qp.lb[0] = 0.0;
    check_both(&qp, &[0.0, 0.0]);
}

#[test]
fn infeasible_is_reported_by_both() {
    // x₀ + x₁ = 1 and x₀ + x₁ = 2.
    let mut eq = QpProblem::new(2, 2, 0);
    eq.p.fill_with_identity();
    eq.a_eq.fill(1.0);
    eq.b_eq.copy_from_slice(&[1.0, 2.0]);
    // x₀ ≥ 1, x₁ ≥ 1, x₀ + x₁ ≤ 1.
    let mut ineq = QpProblem::new(2, 0, 1);
    ineq.p.fill_with_identity();
    ineq.lb.fill(1.0);
    ineq.c.fill(1.0);
    ineq.u[0] = 1.0;
    // crossed bounds
    let mut crossed = QpProblem::new(1, 0, 0);
    crossed.p.fill_with_identity();
    crossed.lb[0] = 1.0;
    crossed.ub[0] = 0.0;
    for qp in [&eq, &ineq, &crossed] {
        let (n, e, m) = qp.dims();
        for mut s in both(n, e, m) {
            let mut x = DVector::zeros(n);
            let err = s.solve(qp, &mut x).unwrap_err();
            assert!(matches!(err, QpError::Infeasible { .. }), "{}: {err}", s.name());
            assert!(err.to_string().contains("infeasible"));
        }
    }
    let mut s = ActiveSetSolver::new(2, 2, 0);
    let err = s.solve(&eq, &mut DVector::zeros(2)).unwrap_err();
    assert_eq!(err, QpError::Infeasible { constraint: Some(ConstraintRef::Eq(1)) });
}

#[test]
fn not_positive_definite_and_dimension_errors() {
    let mut qp = QpProblem::new(2, 0, 0);
    qp.p[(0, 0)] = 1.0; // P singular
    qp.q[1] = 1.0;
    let mut s = ActiveSetSolver::new(2, 0, 0);
    let err = s.solve(&qp, &mut DVector::zeros(2)).unwrap_err();
    assert!(matches!(err, QpError::NotPositiveDefinite { pivot: 1, .. }), "{err}");
    assert!(err.to_string().contains("regularisation"));
    // Clarabel accepts PSD P but this one is unbounded below along x₁.
    let mut c = ClarabelSolver::new(2, 0, 0);
    assert_eq!(c.solve(&qp, &mut DVector::zeros(2)).unwrap_err(), QpError::Unbounded);

    let qp3 = QpProblem::new(3, 0, 0);
    for mut s in both(2, 0, 0) {
        let err = s.solve(&qp3, &mut DVector::zeros(3)).unwrap_err();
        assert!(matches!(err, QpError::DimensionMismatch { .. }), "{err}");
        let err = s.solve(&qp, &mut DVector::zeros(5)).unwrap_err();
        assert!(matches!(err, QpError::DimensionMismatch { what: "x", .. }), "{err}");
    }
}

#[test]
fn random_problems_agree_and_satisfy_kkt() {
    for &(n, e, m) in &[(12, 0, 20), (30, 6, 40), (42, 18, 60)] {
        let mut clarabel = tight_clarabel(n, e, m);
        let mut active = ActiveSetSolver::new(n, e, m);
        let mut active_cold =
            ActiveSetSolver::with_settings(n, e, m, ActiveSetSettings { warm_start: false, ..Default::default() });
        let mut max_act = 0;
        for seed in 0..20 {
            let qp = random_problem(n, e, m, 1000 * n as u64 + seed);
            let (mut xc, mut xa, mut xw) = (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n));
            let ic = clarabel.solve(&qp, &mut xc).expect("clarabel");
            let ia = active_cold.solve(&qp, &mut xa).expect("active set");
            let iw = active.solve(&qp, &mut xw).expect("active set, warm");
            let dx = (&xc - &xa).amax();
            assert!(dx < TOL, "size {n}/{e}/{m} seed {seed}: |Δx| = {dx:e}");
            assert!((&xw - &xa).amax() < 1e-9);
            assert!((ic.objective - ia.objective).abs() < TOL * (1.0 + ia.objective.abs()));
            assert_eq!(ic.status, QpStatus::Solved);
            for (name, x, duals) in [("clarabel", &xc, clarabel.duals()), ("active_set", &xa, active_cold.duals())] {
                let kkt = kkt_residuals(&qp, x, duals);
                assert!(kkt.max() < TOL, "{name} size {n}/{e}/{m} seed {seed}: {kkt:?}");
            }
            assert_eq!(iw.active_set_size, ia.active_set_size);
            max_act = max_act.max(ia.active_set_size - e);
        }
        assert!(max_act >= 3, "random problems of size {n} should activate inequalities (got {max_act})");
    }
}

#[test]
fn warm_start_reduces_iterations_on_a_repeated_problem() {
    let (n, e, m) = (42, 18, 60);
    let qp = random_problem(n, e, m, 7);
    let mut s = ActiveSetSolver::new(n, e, m);
    let mut x = DVector::zeros(n);
    let cold = s.solve(&qp, &mut x).unwrap();
    let warm = s.solve(&qp, &mut x).unwrap();
    assert!(warm.iterations <= cold.iterations, "warm {} > cold {}", warm.iterations, cold.iterations);
}

#[test]
fn friction_cone_balance() {
    let mass = 18.6;
    let standing = [0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0];
    let pulling = [0.0, 0.0, -50.0, 0.0, 0.0, 0.0];
    // a wrench some ρ ≥ 0 produces (with point feet at the same x, my = −0.68·fx is
    // not free, so an arbitrary 6-vector would not be reachable)
    let (_, w) = friction_cone_problem(0.7, [0.0; 6], 400.0, 1e-4);
    let rho: [f64; 12] = std::array::from_fn(|i| 2.0 + 3.0 * ((i * 7) % 5) as f64);
    let sideways: [f64; 6] = std::array::from_fn(|k| (0..12).map(|i| w[k][i] * rho[i]).sum());
    // (wrench, normal force limit per contact, reachable?)
    let cases = [(standing, 400.0, true), (pulling, 400.0, false), (sideways, 400.0, true), (standing, 80.0, false)];
    for (w_des, f_max, fits) in cases {
        let (qp, w) = friction_cone_problem(0.7, w_des, f_max, 1e-4);
        let (n, e, m) = qp.dims();
        let mut xs = Vec::new();
        for mut s in both(n, e, m) {
            let mut x = DVector::zeros(n);
            s.solve(&qp, &mut x).unwrap_or_else(|err| panic!("{}: {err}", s.name()));
            assert!(x.iter().all(|&r| r >= -1e-8), "{}: ρ = {x}", s.name());
            let kkt = kkt_residuals(&qp, &x, s.duals());
            assert!(kkt.max() < TOL, "{}: {kkt:?}", s.name());
            let fit: f64 =
                (0..6).map(|k| ((0..12).map(|i| w[k][i] * x[i]).sum::<f64>() - w_des[k]).abs()).fold(0.0, f64::max);
            if f_max < 90.0 {
                // 91 N per foot needed: both force limits active, with positive duals
                assert!(s.duals().z_ineq.iter().all(|&z| z > 1.0), "{}: {}", s.name(), s.duals().z_ineq);
            }
            if fits {
                // the ε‖ρ‖² regulariser biases the fit by O(ε‖ρ‖ / σ_min(W)²)
                assert!(fit < 1e-2, "{}: wrench residual {fit} N", s.name());
            }
            xs.push(x);
        }
        assert!((&xs[0] - &xs[1]).amax() < 1e-5, "backends disagree: {} vs {}", xs[0], xs[1]);
        if w_des == pulling {
            assert!(xs[1].amax() < 1e-12, "pulling needs ρ = 0, got {}", xs[1]);
        }
    }
}

#[test]
fn backend_from_toml() {
    #[derive(serde::Deserialize)]
    struct Cfg {
        backend: QpBackend,
    }
    let c: Cfg = toml::from_str("backend = \"active_set\"").unwrap();
    assert_eq!(c.backend, QpBackend::ActiveSet);
    let c: Cfg = toml::from_str("backend = \"clarabel\"").unwrap();
    assert_eq!(c.backend, QpBackend::Clarabel);
    assert!(toml::from_str::<Cfg>("backend = \"ActiveSet\"").is_err());
    for b in [QpBackend::Clarabel, QpBackend::ActiveSet] {
        assert_eq!(make_solver(b, 1, 0, 0).name(), b.as_str());
    }
}

#[test]
fn problem_resize_and_objective() {
    let mut qp = QpProblem::new(2, 1, 1);
    qp.p[(0, 0)] = 2.0;
    qp.p[(0, 1)] = 1.0; // upper triangle only
    qp.q[1] = 3.0;
    let x = DVector::from_vec(vec![1.0, 2.0]);
    assert_eq!(qp.objective(&x), 0.5 * 2.0 + 1.0 * 2.0 + 6.0);
    let ptr = qp.p.as_ptr();
    qp.resize(2, 1, 1);
    assert_eq!(qp.p.as_ptr(), ptr);
    qp.resize(3, 0, 2);
    assert_eq!(qp.dims(), (3, 0, 2));
    assert!(qp.check_shapes().is_ok());
}
