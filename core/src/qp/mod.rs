//! Dense convex quadratic programs: one problem type, one solver trait, two backends.
//!
//! Every QP in the controller (step timing, swing polynomial, centroidal balance,
//! WBIC) is posed in this form:
//!
//! ```text
//!   minimise    ½ xᵀ P x + qᵀ x
//!   subject to  A_eq x  = b_eq                 (n_eq rows)
//!               l ≤ C x ≤ u                    (n_ineq rows, either side may be ±∞)
//!               lb ≤ x ≤ ub                    (n bounds,    either side may be ±∞)
//! ```
//!
//! Only the **upper triangle** (`i ≤ j`) of `P` is read by the backends; keep `P`
//! symmetric anyway, so that [`QpProblem::objective`] and your own algebra agree.
//!
//! Backends ([`QpBackend`], built by [`make_solver`]):
//! - [`ClarabelSolver`]: the interior-point solver Clarabel 0.11, the robust reference.
//!   Accepts positive *semi*definite `P`. Allocates on every solve.
//! - [`ActiveSetSolver`]: a dense Goldfarb–Idnani dual active-set method in pure Rust,
//!   for the 1 kHz hot path. Needs `P` positive *definite*; never allocates in `solve`.
//!
//! A tick looks like:
//!
//! ```
//! use stride_core::qp::{make_solver, QpBackend, QpProblem};
//! use nalgebra::DVector;
//!
//! let mut qp = QpProblem::new(2, 0, 1);            // once, at start-up
//! let mut solver = make_solver(QpBackend::ActiveSet, 2, 0, 1);
//! let mut x = DVector::zeros(2);
//!
//! // every tick: fill in place, then solve
//! qp.p.fill_with_identity();
//! qp.q.copy_from_slice(&[-1.0, -1.0]);
//! qp.c.copy_from_slice(&[1.0, 1.0]);                // x₀ + x₁ ≤ 1
//! qp.u[0] = 1.0;
//! let info = solver.solve(&qp, &mut x).unwrap();
//! assert!((x[0] - 0.5).abs() < 1e-12 && (x[1] - 0.5).abs() < 1e-12);
//! assert_eq!(info.active_set_size, 1);
//! ```
//!
//! Dual variables follow one sign convention for both backends (the one OSQP uses),
//! see [`QpDuals`].

mod active_set;
mod clarabel_backend;
pub mod testing;
#[cfg(test)]
mod tests;

pub use active_set::{ActiveSetSettings, ActiveSetSolver};
pub use clarabel_backend::ClarabelSolver;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A dense QP with preallocated storage, filled in place by the caller every tick.
///
/// All fields are public so that a stage can write them directly
/// (`qp.p.view_mut(..)`, `qp.c.row_mut(i)`, …). Do not replace a field by a matrix of
/// another shape: use [`QpProblem::resize`]. Solvers check the shapes and return
/// [`QpError::DimensionMismatch`] otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct QpProblem {
    /// Hessian, `n × n`, symmetric; only the upper triangle is read.
    pub p: DMatrix<f64>,
    /// Linear cost, `n`.
    pub q: DVector<f64>,
    /// Equality matrix, `n_eq × n`.
    pub a_eq: DMatrix<f64>,
    /// Equality right-hand side, `n_eq`.
    pub b_eq: DVector<f64>,
    /// Inequality matrix, `n_ineq × n`.
    pub c: DMatrix<f64>,
    /// Lower side of `C x`, `n_ineq`; `-∞` means no lower side.
    pub l: DVector<f64>,
    /// Upper side of `C x`, `n_ineq`; `+∞` means no upper side.
    pub u: DVector<f64>,
    /// Lower variable bounds, `n`; `-∞` means unbounded.
    pub lb: DVector<f64>,
    /// Upper variable bounds, `n`; `+∞` means unbounded.
    pub ub: DVector<f64>,
}

/// A field's name, the shape it must have and the shape it has.
type ShapeCheck = (&'static str, (usize, usize), (usize, usize));

/// `lower ≤ upper`, and neither is NaN.
fn sides_ordered(lower: f64, upper: f64) -> bool {
    matches!(lower.partial_cmp(&upper), Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal))
}

impl QpProblem {
    /// A problem with `n` variables, `n_eq` equality rows and `n_ineq` inequality rows.
    ///
    /// Everything starts at zero, except `l`, `lb` at `-∞` and `u`, `ub` at `+∞`
    /// (i.e. no inequality or bound is active until the caller sets one).
    pub fn new(n: usize, n_eq: usize, n_ineq: usize) -> Self {
        Self {
            p: DMatrix::zeros(n, n),
            q: DVector::zeros(n),
            a_eq: DMatrix::zeros(n_eq, n),
            b_eq: DVector::zeros(n_eq),
            c: DMatrix::zeros(n_ineq, n),
            l: DVector::from_element(n_ineq, f64::NEG_INFINITY),
            u: DVector::from_element(n_ineq, f64::INFINITY),
            lb: DVector::from_element(n, f64::NEG_INFINITY),
            ub: DVector::from_element(n, f64::INFINITY),
        }
    }

    /// Change the dimensions. A no-op (and no allocation) if they are unchanged;
    /// otherwise every field is reallocated and reset as in [`QpProblem::new`].
    pub fn resize(&mut self, n: usize, n_eq: usize, n_ineq: usize) {
        if self.dims() != (n, n_eq, n_ineq) {
            *self = Self::new(n, n_eq, n_ineq);
        }
    }

    /// `(n, n_eq, n_ineq)`, read from the shape of `a_eq` and `c`.
    pub fn dims(&self) -> (usize, usize, usize) {
        (self.q.len(), self.a_eq.nrows(), self.c.nrows())
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// Check that every field has the shape implied by `(n, n_eq, n_ineq)`.
    pub fn check_shapes(&self) -> Result<(), QpError> {
        let (n, n_eq, n_ineq) = self.dims();
        let checks: [ShapeCheck; 9] = [
            ("P", (n, n), self.p.shape()),
            ("q", (n, 1), self.q.shape()),
            ("A_eq", (n_eq, n), self.a_eq.shape()),
            ("b_eq", (n_eq, 1), self.b_eq.shape()),
            ("C", (n_ineq, n), self.c.shape()),
            ("l", (n_ineq, 1), self.l.shape()),
            ("u", (n_ineq, 1), self.u.shape()),
            ("lb", (n, 1), self.lb.shape()),
            ("ub", (n, 1), self.ub.shape()),
        ];
        for (what, expected, got) in checks {
            if expected != got {
                return Err(QpError::DimensionMismatch { what, expected, got });
            }
        }
        Ok(())
    }

    /// Check that no lower side exceeds its upper side (`l ≤ u`, `lb ≤ ub`).
    /// A crossed pair makes the problem infeasible; NaN sides are rejected too.
    pub fn check_sides(&self) -> Result<(), QpError> {
        for i in 0..self.l.len() {
            if !sides_ordered(self.l[i], self.u[i]) {
                return Err(QpError::Infeasible { constraint: Some(ConstraintRef::IneqLower(i)) });
            }
        }
        for j in 0..self.lb.len() {
            if !sides_ordered(self.lb[j], self.ub[j]) {
                return Err(QpError::Infeasible { constraint: Some(ConstraintRef::BoundLower(j)) });
            }
        }
        Ok(())
    }

    /// `½ xᵀ P x + qᵀ x`, reading only the upper triangle of `P` (no allocation).
    pub fn objective(&self, x: &DVector<f64>) -> f64 {
        let n = self.n();
        let mut f = 0.0;
        for j in 0..n {
            let xj = x[j];
            let mut col = 0.5 * self.p[(j, j)] * xj;
            for i in 0..j {
                col += self.p[(i, j)] * x[i];
            }
            f += xj * (col + self.q[j]);
        }
        f
    }
}

/// Names one scalar constraint of a [`QpProblem`] (for errors, active sets, hints).
/// Two-sided rows and bounds are two half-spaces, named separately.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ConstraintRef {
    /// Row `i` of `A_eq x = b_eq`.
    Eq(usize),
    /// `l_i ≤ (C x)_i`.
    IneqLower(usize),
    /// `(C x)_i ≤ u_i`.
    IneqUpper(usize),
    /// `lb_j ≤ x_j`.
    BoundLower(usize),
    /// `x_j ≤ ub_j`.
    BoundUpper(usize),
}

impl fmt::Display for ConstraintRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConstraintRef::Eq(i) => write!(f, "equality row {i} (A_eq x = b_eq)"),
            ConstraintRef::IneqLower(i) => write!(f, "lower side of inequality row {i} (l ≤ C x)"),
            ConstraintRef::IneqUpper(i) => write!(f, "upper side of inequality row {i} (C x ≤ u)"),
            ConstraintRef::BoundLower(j) => write!(f, "lower bound of x[{j}]"),
            ConstraintRef::BoundUpper(j) => write!(f, "upper bound of x[{j}]"),
        }
    }
}

/// How a successful solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Converged to the requested tolerances.
    Solved,
    /// Clarabel only: converged to its reduced ("almost") tolerances.
    AlmostSolved,
}

/// What a successful solve reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpInfo {
    /// Backend iterations: interior-point iterations (Clarabel) or constraint
    /// additions + deletions (active set).
    pub iterations: usize,
    /// `½ xᵀ P x + qᵀ x` at the returned `x`.
    pub objective: f64,
    /// Number of active scalar constraints at the solution (equalities included).
    /// Clarabel: an estimate, the inequalities whose dual exceeds their slack.
    pub active_set_size: usize,
    /// Solved or almost solved.
    pub status: QpStatus,
}

/// Dual variables (Lagrange multipliers), with the sign convention of OSQP:
///
/// ```text
///   P x + q + A_eqᵀ y_eq + Cᵀ z_ineq + z_bound = 0
/// ```
///
/// `z_ineq[i] > 0` when the upper side `u_i` is active, `< 0` when the lower side
/// `l_i` is active, `0` when inactive; likewise `z_bound` for `ub` / `lb`.
/// `y_eq` has no sign restriction.
#[derive(Debug, Clone, PartialEq)]
pub struct QpDuals {
    /// Multipliers of `A_eq x = b_eq`, `n_eq`.
    pub y_eq: DVector<f64>,
    /// Multipliers of `l ≤ C x ≤ u`, `n_ineq`.
    pub z_ineq: DVector<f64>,
    /// Multipliers of `lb ≤ x ≤ ub`, `n`.
    pub z_bound: DVector<f64>,
}

impl QpDuals {
    /// Zero duals for the given dimensions.
    pub fn new(n: usize, n_eq: usize, n_ineq: usize) -> Self {
        Self { y_eq: DVector::zeros(n_eq), z_ineq: DVector::zeros(n_ineq), z_bound: DVector::zeros(n) }
    }
}

/// Why a solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// No `x` satisfies all constraints.
    #[error("QP is infeasible: {}", match .constraint {
        Some(c) => format!("no point satisfies the constraints together with the {c}"),
        None => "no point satisfies all constraints".to_string(),
    })]
    Infeasible {
        /// The constraint whose addition proved infeasibility, when the backend knows it.
        constraint: Option<ConstraintRef>,
    },
    /// The objective is unbounded below on the feasible set (P is not positive
    /// definite along some feasible direction).
    #[error("QP is unbounded below: P is not positive definite along a feasible direction")]
    Unbounded,
    /// The active-set backend needs a strictly convex problem.
    #[error(
        "P is not positive definite (Cholesky pivot {pivot} is {value:e}); the active-set \
         backend needs a strictly convex QP: add a small regularisation ε·I to P, or use the \
         clarabel backend"
    )]
    NotPositiveDefinite {
        /// Column of the failed Cholesky pivot.
        pivot: usize,
        /// The pivot value (≤ 0, tiny, or NaN).
        value: f64,
    },
    /// The iteration limit was hit before convergence.
    #[error("QP solver hit its iteration limit ({iterations} iterations) before converging")]
    MaxIterations {
        /// Iterations performed.
        iterations: usize,
    },
    /// Rounding errors defeated the solver (ill-conditioned data, NaN/∞ in P, q, A or C).
    #[error("QP solver failed numerically: {detail}")]
    NumericalFailure {
        /// What went wrong.
        detail: &'static str,
    },
    /// A field of the problem, or the solution vector, has the wrong shape.
    #[error("QP dimension mismatch: {what} is {}×{}, expected {}×{}", .got.0, .got.1, .expected.0, .expected.1)]
    DimensionMismatch {
        /// Which matrix or vector.
        what: &'static str,
        /// Expected `(rows, cols)`.
        expected: (usize, usize),
        /// Actual `(rows, cols)`.
        got: (usize, usize),
    },
}

/// A QP solver for a fixed problem size.
pub trait QpSolver: Send {
    /// Solve `problem`, writing the minimiser into `x` (length `n`).
    ///
    /// On error `x` holds no meaningful value.
    fn solve(&mut self, problem: &QpProblem, x: &mut DVector<f64>) -> Result<QpInfo, QpError>;

    /// Multipliers of the last successful solve (see [`QpDuals`] for signs).
    fn duals(&self) -> &QpDuals;

    /// Short backend name, e.g. for logs: `"clarabel"`, `"active_set"`.
    fn name(&self) -> &'static str;
}

/// Which backend to use, chosen in TOML as `backend = "clarabel"` or
/// `backend = "active_set"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpBackend {
    /// [`ClarabelSolver`]: interior point, robust, accepts PSD `P`, allocates.
    Clarabel,
    /// [`ActiveSetSolver`]: dense Goldfarb–Idnani, fast, needs PD `P`, allocation-free.
    ActiveSet,
}

impl QpBackend {
    /// The name used in TOML and returned by [`QpSolver::name`].
    pub fn as_str(self) -> &'static str {
        match self {
            QpBackend::Clarabel => "clarabel",
            QpBackend::ActiveSet => "active_set",
        }
    }
}

/// Build a solver of the given backend for problems of size `(n, n_eq, n_ineq)`,
/// with default settings.
pub fn make_solver(backend: QpBackend, n: usize, n_eq: usize, n_ineq: usize) -> Box<dyn QpSolver> {
    match backend {
        QpBackend::Clarabel => Box::new(ClarabelSolver::new(n, n_eq, n_ineq)),
        QpBackend::ActiveSet => Box::new(ActiveSetSolver::new(n, n_eq, n_ineq)),
    }
}

/// Shared shape check of a solve call against a solver's own dimensions.
pub(crate) fn check_call(dims: (usize, usize, usize), problem: &QpProblem, x: &DVector<f64>) -> Result<(), QpError> {
    problem.check_shapes()?;
    let (n, n_eq, n_ineq) = dims;
    let (pn, pe, pi) = problem.dims();
    if pn != n {
        return Err(QpError::DimensionMismatch {
            what: "P (solver built for another n)",
            expected: (n, n),
            got: (pn, pn),
        });
    }
    if pe != n_eq {
        return Err(QpError::DimensionMismatch {
            what: "A_eq (solver built for another n_eq)",
            expected: (n_eq, n),
            got: (pe, n),
        });
    }
    if pi != n_ineq {
        return Err(QpError::DimensionMismatch {
            what: "C (solver built for another n_ineq)",
            expected: (n_ineq, n),
            got: (pi, n),
        });
    }
    if x.len() != n {
        return Err(QpError::DimensionMismatch { what: "x", expected: (n, 1), got: (x.len(), 1) });
    }
    Ok(())
}
