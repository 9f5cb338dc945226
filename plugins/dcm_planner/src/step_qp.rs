//! The per-tick step location + timing QP (Khadiv et al., Humanoids 2016 eq. 9–13;
//! T-RO 2020 eq. 21). Variables, heading frame, relative to the stance foot:
//!
//! ```text
//!   x = [u_x, u_y, τ, b_x, b_y, ε_x, ε_y]          (n = 7)
//!   min  Σ wᵢ (xᵢ − nomᵢ)²                          (nom of ε is 0)
//!   s.t. u + b − τ·α = 0,  α = (ξ_meas − u₀)·e^{−ω₀t}   (2 equalities: the LIPM
//!                                                   DCM at the end of the step, ξ(T) = u₀ + α τ, minus the next foot)
//!        b_min ≤ b + ε ≤ b_max                     (2 two-sided rows: viability, softened by ε)
//!        u_min ≤ u ≤ u_max                         (bounds: step length / width)
//!        e^{ω₀ max(T_min, t+ε_t)} ≤ τ ≤ e^{ω₀ T_max}   (bounds: timing; lb = ub = τ_nom without adaptation;
//!                                                   with `shortening_rate` k also τ ≥ τ_prev e^{−ω₀ k dt})
//! ```
//!
//! The equality is linear because t (time since touchdown) and ξ_meas are known each tick.
//! With the slacks the QP is always feasible (b is free apart from the soft rows).

use crate::nominal::Nominal;
use stride_core::nalgebra::DVector;
use stride_core::qp::{QpBackend, QpError, QpInfo, QpProblem, QpSolver, make_solver};

pub const N: usize = 7;
pub const N_EQ: usize = 2;
pub const N_INEQ: usize = 2;

/// Cost weights.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    /// On (u_x, u_y) − nominal.
    pub step: [f64; 2],
    /// On τ − τ_nom. τ = e^{ω₀T} changes by ω₀τ ≈ 11 per second of T, so this weight is small:
    /// with 0.01 an 8 cm forward DCM push shortens the step by tens of ms.
    pub tau: f64,
    /// On (b_x, b_y) − nominal (≈1000× `step`).
    pub offset: [f64; 2],
    /// On the viability slacks (ε_x, ε_y).
    pub slack: [f64; 2],
}

impl Default for Weights {
    fn default() -> Self {
        Weights { step: [1.0, 1.0], tau: 0.01, offset: [1000.0, 1000.0], slack: [1.0e6, 1.0e6] }
    }
}

/// A solution in the heading frame relative to the stance foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepSolution {
    pub u: [f64; 2],
    pub tau: f64,
    pub b: [f64; 2],
    pub slack: [f64; 2],
}

impl StepSolution {
    pub fn from_nominal(n: &Nominal) -> Self {
        StepSolution { u: n.u, tau: n.tau, b: n.b, slack: [0.0; 2] }
    }
    pub fn is_finite(&self) -> bool {
        self.u.iter().chain(self.b.iter()).chain(self.slack.iter()).all(|v| v.is_finite()) && self.tau.is_finite()
    }
}

/// One tick's inputs of the QP.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInputs {
    pub nominal: Nominal,
    /// α = (ξ_meas − u₀) e^{−ω₀t}, heading frame.
    pub alpha: [f64; 2],
    pub u_bounds: ([f64; 2], [f64; 2]),
    pub b_bounds: ([f64; 2], [f64; 2]),
    pub tau_bounds: [f64; 2],
}

/// The QP, its solver and solution vector, all allocated once.
pub struct StepQp {
    pub qp: QpProblem,
    solver: Box<dyn QpSolver>,
    x: DVector<f64>,
    pub weights: Weights,
    pub last_info: Option<QpInfo>,
}

impl StepQp {
    pub fn new(backend: QpBackend, weights: Weights) -> Self {
        let mut qp = QpProblem::new(N, N_EQ, N_INEQ);
        // Constant structure: u + b − τα = 0 (τ column filled per tick); b + ε rows.
        for k in 0..2 {
            qp.a_eq[(k, k)] = 1.0;
            qp.a_eq[(k, 3 + k)] = 1.0;
            qp.c[(k, 3 + k)] = 1.0;
            qp.c[(k, 5 + k)] = 1.0;
        }
        let w = [
            weights.step[0],
            weights.step[1],
            weights.tau,
            weights.offset[0],
            weights.offset[1],
            weights.slack[0],
            weights.slack[1],
        ];
        for (i, wi) in w.iter().enumerate() {
            qp.p[(i, i)] = 2.0 * wi;
        }
        StepQp { qp, solver: make_solver(backend, N, N_EQ, N_INEQ), x: DVector::zeros(N), weights, last_info: None }
    }

    pub fn backend(&self) -> &'static str {
        self.solver.name()
    }

    /// Fill the tick's data and solve. Does not allocate (active-set backend).
    pub fn solve(&mut self, inp: &StepInputs) -> Result<StepSolution, QpError> {
        let w = &self.weights;
        let nom = &inp.nominal;
        let target = [nom.u[0], nom.u[1], nom.tau, nom.b[0], nom.b[1], 0.0, 0.0];
        let wv = [w.step[0], w.step[1], w.tau, w.offset[0], w.offset[1], w.slack[0], w.slack[1]];
        for i in 0..N {
            // ½·2w x² − 2w·nom·x  ≡ w (x − nom)² up to a constant.
            self.qp.q[i] = -2.0 * wv[i] * target[i];
        }
        for k in 0..2 {
            self.qp.a_eq[(k, 2)] = -inp.alpha[k];
            self.qp.b_eq[k] = 0.0;
        }
        let (bx, by) = inp.b_bounds;
        self.qp.l[0] = bx[0];
        self.qp.u[0] = bx[1];
        self.qp.l[1] = by[0];
        self.qp.u[1] = by[1];
        let (ux, uy) = inp.u_bounds;
        self.qp.lb[0] = ux[0];
        self.qp.ub[0] = ux[1];
        self.qp.lb[1] = uy[0];
        self.qp.ub[1] = uy[1];
        self.qp.lb[2] = inp.tau_bounds[0];
        self.qp.ub[2] = inp.tau_bounds[1];
        self.qp.check_sides()?;
        let info = self.solver.solve(&self.qp, &mut self.x)?;
        self.last_info = Some(info);
        let x = &self.x;
        let s = StepSolution { u: [x[0], x[1]], tau: x[2], b: [x[3], x[4]], slack: [x[5], x[6]] };
        if !s.is_finite() || s.tau <= 1.0 {
            return Err(QpError::NumericalFailure { detail: "non-finite step solution" });
        }
        Ok(s)
    }
}
