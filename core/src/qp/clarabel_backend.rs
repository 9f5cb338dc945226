//! Clarabel 0.11 backend: the robust reference.
//!
//! Clarabel solves `min ½xᵀPx + qᵀx  s.t.  A x + s = b,  s ∈ K` with `K` a product of
//! cones. We map the dense [`QpProblem`] onto it row by row:
//!
//! | our constraint      | row of `A` | `b`    | cone         |
//! |---------------------|------------|--------|--------------|
//! | `A_eq x = b_eq`     | `A_eq`     | `b_eq` | zero         |
//! | `C x ≤ u` (finite)  | `C_i`      | `u_i`  | nonnegative  |
//! | `C x ≥ l` (finite)  | `−C_i`     | `−l_i` | nonnegative  |
//! | `x_j ≤ ub_j`        | `e_jᵀ`     | `ub_j` | nonnegative  |
//! | `x_j ≥ lb_j`        | `−e_jᵀ`    | `−lb_j`| nonnegative  |
//!
//! Infinite sides are skipped. `P` is passed as its upper triangle in CSC form.
//! Clarabel has no warm start and its setup allocates, so each `solve` builds a new
//! Clarabel solver; this backend is for reference and robustness, not the 1 kHz loop.

use super::{ConstraintRef, QpDuals, QpError, QpInfo, QpProblem, QpSolver, QpStatus, check_call};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DVector;

/// Interior-point backend wrapping Clarabel.
#[derive(Debug, Clone)]
pub struct ClarabelSolver {
    dims: (usize, usize, usize),
    settings: DefaultSettings<f64>,
    duals: QpDuals,
    // Scratch reused between solves (Clarabel itself still allocates).
    rows: Vec<(ConstraintRef, f64)>,
}

impl ClarabelSolver {
    /// A solver for problems of size `(n, n_eq, n_ineq)` with Clarabel's default
    /// tolerances (1e-8) and printing off.
    pub fn new(n: usize, n_eq: usize, n_ineq: usize) -> Self {
        let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
        Self::with_settings(n, n_eq, n_ineq, settings)
    }

    /// As [`ClarabelSolver::new`] with explicit Clarabel settings.
    pub fn with_settings(n: usize, n_eq: usize, n_ineq: usize, settings: DefaultSettings<f64>) -> Self {
        Self {
            dims: (n, n_eq, n_ineq),
            settings,
            duals: QpDuals::new(n, n_eq, n_ineq),
            rows: Vec::with_capacity(n_eq + 2 * n_ineq + 2 * n),
        }
    }

    /// Mutable access to the Clarabel settings (tolerances, iteration limit, …).
    pub fn settings_mut(&mut self) -> &mut DefaultSettings<f64> {
        &mut self.settings
    }

    /// Change the problem size this solver accepts.
    pub fn resize(&mut self, n: usize, n_eq: usize, n_ineq: usize) {
        if self.dims != (n, n_eq, n_ineq) {
            self.dims = (n, n_eq, n_ineq);
            self.duals = QpDuals::new(n, n_eq, n_ineq);
        }
    }
}

impl QpSolver for ClarabelSolver {
    fn solve(&mut self, problem: &QpProblem, x: &mut DVector<f64>) -> Result<QpInfo, QpError> {
        check_call(self.dims, problem, x)?;
        problem.check_sides()?;
        let (n, n_eq, n_ineq) = self.dims;

        // --- P: upper triangle, column by column (CSC). ---
        let mut p_colptr = Vec::with_capacity(n + 1);
        let mut p_rowval = Vec::new();
        let mut p_nzval = Vec::new();
        p_colptr.push(0);
        for j in 0..n {
            for i in 0..=j {
                let v = problem.p[(i, j)];
                if v != 0.0 {
                    p_rowval.push(i);
                    p_nzval.push(v);
                }
            }
            p_colptr.push(p_rowval.len());
        }
        let p = CscMatrix::new(n, n, p_colptr, p_rowval, p_nzval);

        // --- Rows of A: equalities first (zero cone), then one-sided inequalities. ---
        // `rows[k] = (which constraint, sign applied to its natural row)`.
        self.rows.clear();
        let mut b = Vec::with_capacity(n_eq + 2 * n_ineq + 2 * n);
        for i in 0..n_eq {
            self.rows.push((ConstraintRef::Eq(i), 1.0));
            b.push(problem.b_eq[i]);
        }
        for i in 0..n_ineq {
            if problem.u[i].is_finite() {
                self.rows.push((ConstraintRef::IneqUpper(i), 1.0));
                b.push(problem.u[i]);
            }
            if problem.l[i].is_finite() {
                self.rows.push((ConstraintRef::IneqLower(i), -1.0));
                b.push(-problem.l[i]);
            }
        }
        for j in 0..n {
            if problem.ub[j].is_finite() {
                self.rows.push((ConstraintRef::BoundUpper(j), 1.0));
                b.push(problem.ub[j]);
            }
            if problem.lb[j].is_finite() {
                self.rows.push((ConstraintRef::BoundLower(j), -1.0));
                b.push(-problem.lb[j]);
            }
        }
        let m = self.rows.len();

        // A in CSC: walk columns, and within a column the rows in order.
        let mut a_colptr = Vec::with_capacity(n + 1);
        let mut a_rowval = Vec::new();
        let mut a_nzval = Vec::new();
        a_colptr.push(0);
        for j in 0..n {
            for (k, &(c, sign)) in self.rows.iter().enumerate() {
                let v = match c {
                    ConstraintRef::Eq(i) => problem.a_eq[(i, j)],
                    ConstraintRef::IneqLower(i) | ConstraintRef::IneqUpper(i) => problem.c[(i, j)],
                    ConstraintRef::BoundLower(jj) | ConstraintRef::BoundUpper(jj) => {
                        if jj == j {
                            1.0
                        } else {
                            0.0
                        }
                    }
                };
                if v != 0.0 {
                    a_rowval.push(k);
                    a_nzval.push(sign * v);
                }
            }
            a_colptr.push(a_rowval.len());
        }
        let a = CscMatrix::new(m, n, a_colptr, a_rowval, a_nzval);

        let mut cones = Vec::with_capacity(2);
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if m > n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(m - n_eq));
        }

        let mut solver =
            DefaultSolver::new(&p, problem.q.as_slice(), &a, &b, &cones, self.settings.clone()).map_err(|_| {
                QpError::NumericalFailure {
                    detail: "Clarabel rejected the problem data (NaN or ∞ in P, q, A_eq or C?)",
                }
            })?;
        solver.solve();
        let sol = &solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Err(QpError::Infeasible { constraint: None });
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => return Err(QpError::Unbounded),
            SolverStatus::MaxIterations | SolverStatus::MaxTime => {
                return Err(QpError::MaxIterations { iterations: sol.iterations as usize });
            }
            SolverStatus::NumericalError => {
                return Err(QpError::NumericalFailure { detail: "Clarabel reported a numerical error" });
            }
            SolverStatus::InsufficientProgress => {
                return Err(QpError::NumericalFailure { detail: "Clarabel made insufficient progress" });
            }
            SolverStatus::Unsolved | SolverStatus::CallbackTerminated => {
                return Err(QpError::NumericalFailure { detail: "Clarabel stopped without a solution" });
            }
        };
        x.copy_from_slice(&sol.x);

        // Duals: Clarabel's stationarity is P x + q + Aᵀ z = 0, so a row we negated
        // contributes −z to our (OSQP-convention) multiplier.
        self.duals.y_eq.fill(0.0);
        self.duals.z_ineq.fill(0.0);
        self.duals.z_bound.fill(0.0);
        let mut active = n_eq;
        for (k, &(c, sign)) in self.rows.iter().enumerate() {
            let z = sign * sol.z[k];
            match c {
                ConstraintRef::Eq(i) => self.duals.y_eq[i] = z,
                ConstraintRef::IneqLower(i) | ConstraintRef::IneqUpper(i) => self.duals.z_ineq[i] += z,
                ConstraintRef::BoundLower(j) | ConstraintRef::BoundUpper(j) => self.duals.z_bound[j] += z,
            }
            if k >= n_eq && sol.z[k] > sol.s[k] {
                active += 1;
            }
        }

        Ok(QpInfo {
            iterations: sol.iterations as usize,
            objective: problem.objective(x),
            active_set_size: active,
            status,
        })
    }

    fn duals(&self) -> &QpDuals {
        &self.duals
    }

    fn name(&self) -> &'static str {
        "clarabel"
    }
}
