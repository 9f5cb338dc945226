//! Dense Goldfarb–Idnani dual active-set backend (pure Rust, allocation-free `solve`).
//!
//! Written from D. Goldfarb and A. Idnani, "A numerically stable dual method for
//! solving strictly convex quadratic programs", *Mathematical Programming* 27
//! (1983) 1–33. Step numbers below are the paper's (Step 0, 1, 2(a)–(c) of its dual
//! algorithm); the factorised form is the one of its implementation section.
//!
//! # The method in one page
//!
//! Write every scalar constraint as a half-space `s_k(x) = n_kᵀx − b_k ≥ 0`
//! (equalities: `= 0`). For our [`QpProblem`]:
//!
//! | constraint          | `n_k`     | `b_k`     |
//! |---------------------|-----------|-----------|
//! | `A_eq,i x = b_eq,i` | `σ A_eq,i`| `σ b_eq,i` (σ = ±1 picked so that `s_k ≤ 0` when added) |
//! | `C_i x ≥ l_i`       | `C_i`     | `l_i`     |
//! | `C_i x ≤ u_i`       | `−C_i`    | `−u_i`    |
//! | `x_j ≥ lb_j`        | `e_j`     | `lb_j`    |
//! | `x_j ≤ ub_j`        | `−e_j`    | `−ub_j`   |
//!
//! The dual method keeps an *S-pair* `(x, A)`: `x` minimises the objective on the
//! active set `A` (all `s_k(x) = 0`, `k ∈ A`) with multipliers `u_k ≥ 0` for the
//! inequalities in `A`, i.e. `x` is dual feasible. It starts from the unconstrained
//! minimum and adds violated constraints one at a time, dropping active ones whose
//! multiplier would turn negative, until no constraint is violated. `f(x)` rises
//! monotonically, so no active set repeats and the method ends in finitely many steps.
//!
//! * **Step 0.** Factor `P = L Lᵀ` (Cholesky). `x ← −P⁻¹q`, `A ← ∅`, `J ← L⁻ᵀ`, `R`
//!   empty.
//! * **Step 1.** Choose a violated constraint `p` (`s_p(x) < 0`). We add all
//!   equalities first, then pick the most violated inequality (preferring the warm
//!   start hint, see below). None violated ⇒ `x` is optimal.
//! * **Step 2(a).** Directions. With `N` the active normals, the factorisation is
//!   `L⁻¹N = Q [R; 0]`, `J = L⁻ᵀQ = [J₁ J₂]` (`J₁` has `|A|` columns). Then the
//!   paper's reduced inverse Hessian and pseudo-inverse are `H = J₂J₂ᵀ`,
//!   `N* = R⁻¹J₁ᵀ`, and with `d = Jᵀ n_p`:
//!   primal step `z = H n_p = J₂ d₂`, dual step `r = N* n_p = R⁻¹ d₁`.
//! * **Step 2(b).** Step lengths. Partial (dual) step `t₁ = min { u_j / r_j : r_j > 0,
//!   j ∈ A an inequality }` (the first multiplier to hit zero, index `l`); full
//!   (primal) step `t₂ = −s_p(x) / (zᵀ n_p)`, `∞` if `z = 0` (n_p depends linearly on the
//!   active normals). `t = min(t₁, t₂)`.
//! * **Step 2(c).** Take the step.
//!   (i) `t = ∞`: the problem is infeasible.
//!   (ii) `t₂ = ∞`: dual step only, `u ← u − t r`, `u_p ← u_p + t`, drop `l`, back to 2(a).
//!   (iii) otherwise `x ← x + t z` and the same dual update; if `t = t₂` add `p` to
//!   `A` and go to Step 1, else drop `l` and go to 2(a).
//!
//! Adding `p`: Givens rotations `G` (bottom up) reduce `d₂` to `(±‖d₂‖, 0, …)`;
//! `J ← J Gᵀ`, and `[d₁; ±‖d₂‖]` becomes the new last column of `R`.
//! Dropping the `k`-th active constraint: delete column `k` of `R`, which leaves it
//! upper Hessenberg; Givens rotations on rows `(k, k+1), (k+1, k+2), …` restore
//! the triangle and are applied to the same columns of `J`.
//! Both cost `O(n²)`; nothing is refactorised.
//!
//! # Warm start
//!
//! The dual method always starts from the unconstrained minimum, so a warm start
//! cannot skip Step 0. What it can do is choose, in Step 1, the violated constraints
//! that were active last tick before any other. Any violated constraint is a valid
//! choice, so correctness is unchanged; when the active set barely changes between
//! ticks this avoids adding constraints that are later dropped. It is on by default
//! ([`ActiveSetSettings::warm_start`]); [`ActiveSetSolver::set_hint`] sets a hint
//! explicitly.

use super::{ConstraintRef, QpDuals, QpError, QpInfo, QpProblem, QpSolver, QpStatus, check_call};
use nalgebra::{DMatrix, DVector};

/// Tuning of [`ActiveSetSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetSettings {
    /// A constraint counts as violated when `s_k(x) < −feasibility_tol · (1 + |b_k|)`.
    /// Default `1e-9`.
    pub feasibility_tol: f64,
    /// `n_p` counts as linearly dependent on the active normals when
    /// `‖d₂‖ ≤ dependence_tol · ‖d‖` (`d = Jᵀ n_p`, see Step 2(a)). Default `1e-10`.
    pub dependence_tol: f64,
    /// A Cholesky pivot below `pd_tol · max_j P_jj` means "not positive definite".
    /// Default `1e-13`.
    pub pd_tol: f64,
    /// Limit on Step 2(a) passes (each adds or drops one constraint);
    /// `None`: `10 · (n + n_eq + 2 n_ineq) + 100`.
    pub max_iterations: Option<usize>,
    /// Prefer last solve's active set in Step 1. Default `true`.
    pub warm_start: bool,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self { feasibility_tol: 1e-9, dependence_tol: 1e-10, pd_tol: 1e-13, max_iterations: None, warm_start: true }
    }
}

/// Dense Goldfarb–Idnani dual active-set solver. All workspace is allocated in
/// [`ActiveSetSolver::new`]; [`QpSolver::solve`] does not allocate.
#[derive(Debug, Clone)]
pub struct ActiveSetSolver {
    n: usize,
    n_eq: usize,
    n_ineq: usize,
    settings: ActiveSetSettings,
    /// Upper Cholesky factor `U = Lᵀ` of `P` (`P = UᵀU`).
    chol: DMatrix<f64>,
    /// `J = L⁻ᵀ Q`, `n × n`.
    j: DMatrix<f64>,
    /// `R`, upper triangular; only the leading `q × q` block is meaningful.
    r: DMatrix<f64>,
    /// `d = Jᵀ n_p`.
    d: DVector<f64>,
    /// Primal step direction `z`.
    z: DVector<f64>,
    /// Dual step direction `r` (length `q` used).
    rdir: DVector<f64>,
    /// Multipliers of the active constraints, in active-set order (length `q` used).
    u: DVector<f64>,
    /// Dense copy of the normal `n_p` of the constraint being added.
    np: DVector<f64>,
    /// `C x`, refreshed in Step 1.
    cx: DVector<f64>,
    /// Active constraint ids (see `Self::decode`), capacity `n`.
    active: Vec<usize>,
    /// Orientation `σ` of each equality row when it was added.
    eq_sign: Vec<f64>,
    /// `is_active[id]`.
    is_active: Vec<bool>,
    /// `hint[id]`: prefer this constraint in Step 1.
    hint: Vec<bool>,
    duals: QpDuals,
}

/// Outcome of trying to add one constraint (Step 2).
enum AddOutcome {
    Added,
    /// Linearly dependent and already satisfied (a redundant equality): skipped.
    Redundant,
}

impl ActiveSetSolver {
    /// A solver for problems of size `(n, n_eq, n_ineq)` with default settings.
    pub fn new(n: usize, n_eq: usize, n_ineq: usize) -> Self {
        Self::with_settings(n, n_eq, n_ineq, ActiveSetSettings::default())
    }

    /// A solver for problems of size `(n, n_eq, n_ineq)`.
    pub fn with_settings(n: usize, n_eq: usize, n_ineq: usize, settings: ActiveSetSettings) -> Self {
        let m = n_eq + 2 * n_ineq + 2 * n;
        Self {
            n,
            n_eq,
            n_ineq,
            settings,
            chol: DMatrix::zeros(n, n),
            j: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            d: DVector::zeros(n),
            z: DVector::zeros(n),
            rdir: DVector::zeros(n),
            u: DVector::zeros(n + 1),
            np: DVector::zeros(n),
            cx: DVector::zeros(n_ineq),
            active: Vec::with_capacity(n),
            eq_sign: vec![1.0; n_eq],
            is_active: vec![false; m],
            hint: vec![false; m],
            duals: QpDuals::new(n, n_eq, n_ineq),
        }
    }

    /// Change the problem size (reallocates if it differs; clears the hint).
    pub fn resize(&mut self, n: usize, n_eq: usize, n_ineq: usize) {
        if (self.n, self.n_eq, self.n_ineq) != (n, n_eq, n_ineq) {
            *self = Self::with_settings(n, n_eq, n_ineq, self.settings);
        }
    }

    /// Current settings.
    pub fn settings(&self) -> &ActiveSetSettings {
        &self.settings
    }

    /// Mutable settings.
    pub fn settings_mut(&mut self) -> &mut ActiveSetSettings {
        &mut self.settings
    }

    /// Active constraints of the last solve with their multipliers `u_k ≥ 0` in the
    /// paper's convention (`P x + q = Σ u_k n_k`; equalities may have any sign).
    pub fn active_set(&self) -> impl Iterator<Item = (ConstraintRef, f64)> + '_ {
        self.active.iter().enumerate().map(|(k, &id)| (self.decode(id), self.u[k]))
    }

    /// Prefer these constraints in Step 1 of the next solve (replaces the
    /// automatic hint; equality references are ignored, equalities always go first).
    pub fn set_hint(&mut self, constraints: &[ConstraintRef]) {
        self.clear_hint();
        for &c in constraints {
            if let Some(id) = self.encode(c)
                && id >= self.n_eq
            {
                self.hint[id] = true;
            }
        }
    }

    /// Forget the warm-start hint.
    pub fn clear_hint(&mut self) {
        self.hint.iter_mut().for_each(|h| *h = false);
    }

    // ----- constraint ids: 0..n_eq equalities, then (lower, upper) per C row, then
    // ----- (lower, upper) per variable bound.

    fn decode(&self, id: usize) -> ConstraintRef {
        if id < self.n_eq {
            return ConstraintRef::Eq(id);
        }
        let k = id - self.n_eq;
        if k < 2 * self.n_ineq {
            return if k.is_multiple_of(2) { ConstraintRef::IneqLower(k / 2) } else { ConstraintRef::IneqUpper(k / 2) };
        }
        let k = k - 2 * self.n_ineq;
        if k.is_multiple_of(2) { ConstraintRef::BoundLower(k / 2) } else { ConstraintRef::BoundUpper(k / 2) }
    }

    fn encode(&self, c: ConstraintRef) -> Option<usize> {
        let (n, e, m) = (self.n, self.n_eq, self.n_ineq);
        match c {
            ConstraintRef::Eq(i) if i < e => Some(i),
            ConstraintRef::IneqLower(i) if i < m => Some(e + 2 * i),
            ConstraintRef::IneqUpper(i) if i < m => Some(e + 2 * i + 1),
            ConstraintRef::BoundLower(j) if j < n => Some(e + 2 * m + 2 * j),
            ConstraintRef::BoundUpper(j) if j < n => Some(e + 2 * m + 2 * j + 1),
            _ => None,
        }
    }

    /// Write `n_id` into `self.np` and return `b_id` (equalities use `eq_sign`).
    fn load_normal(&mut self, prob: &QpProblem, id: usize) -> f64 {
        match self.decode(id) {
            ConstraintRef::Eq(i) => {
                let s = self.eq_sign[i];
                for c in 0..self.n {
                    self.np[c] = s * prob.a_eq[(i, c)];
                }
                s * prob.b_eq[i]
            }
            ConstraintRef::IneqLower(i) => {
                for c in 0..self.n {
                    self.np[c] = prob.c[(i, c)];
                }
                prob.l[i]
            }
            ConstraintRef::IneqUpper(i) => {
                for c in 0..self.n {
                    self.np[c] = -prob.c[(i, c)];
                }
                -prob.u[i]
            }
            ConstraintRef::BoundLower(j) => {
                self.np.fill(0.0);
                self.np[j] = 1.0;
                prob.lb[j]
            }
            ConstraintRef::BoundUpper(j) => {
                self.np.fill(0.0);
                self.np[j] = -1.0;
                -prob.ub[j]
            }
        }
    }

    /// Step 0: Cholesky `P = UᵀU` (upper triangle of `P` only), `J = U⁻¹ = L⁻ᵀ`,
    /// `x = −P⁻¹q = −J Jᵀ q`.
    fn step0(&mut self, prob: &QpProblem, x: &mut DVector<f64>) -> Result<(), QpError> {
        let n = self.n;
        let p = &prob.p;
        let u = &mut self.chol;
        let mut max_diag = 0.0_f64;
        for j in 0..n {
            max_diag = max_diag.max(p[(j, j)].abs());
        }
        let tiny = self.settings.pd_tol * max_diag.max(f64::MIN_POSITIVE);
        u.fill(0.0);
        for j in 0..n {
            // U_jj² = P_jj − Σ_{k<j} U_kj²
            let mut s = p[(j, j)];
            for k in 0..j {
                s -= u[(k, j)] * u[(k, j)];
            }
            if s.is_nan() || s <= tiny {
                return Err(QpError::NotPositiveDefinite { pivot: j, value: s });
            }
            let ujj = s.sqrt();
            u[(j, j)] = ujj;
            // U_ji = (P_ji − Σ_{k<j} U_kj U_ki) / U_jj,  i > j
            for i in (j + 1)..n {
                let mut s = p[(j, i)];
                for k in 0..j {
                    s -= u[(k, j)] * u[(k, i)];
                }
                u[(j, i)] = s / ujj;
            }
        }
        // J = U⁻¹, column by column (column-oriented back substitution of U y = e_c).
        let jm = &mut self.j;
        jm.fill(0.0);
        for c in 0..n {
            jm[(c, c)] = 1.0;
            for k in (0..=c).rev() {
                let yk = jm[(k, c)] / u[(k, k)];
                jm[(k, c)] = yk;
                for i in 0..k {
                    jm[(i, c)] -= yk * u[(i, k)];
                }
            }
        }
        // x = −J (Jᵀ q)
        for c in 0..n {
            let mut s = 0.0;
            for i in 0..=c {
                s += jm[(i, c)] * prob.q[i];
            }
            self.d[c] = s;
        }
        x.fill(0.0);
        for c in 0..n {
            let dc = self.d[c];
            for i in 0..=c {
                x[i] -= dc * jm[(i, c)];
            }
        }
        Ok(())
    }

    /// Step 1: the most violated inequality half-space (hinted ones first), with its
    /// slack `s_k(x) < 0`. Needs `self.cx = C x`.
    fn most_violated(&self, prob: &QpProblem, x: &DVector<f64>) -> Option<usize> {
        let tol = self.settings.feasibility_tol;
        let mut best_any: Option<(usize, f64)> = None;
        let mut best_hint: Option<(usize, f64)> = None;
        let mut consider = |id: usize, s: f64, b: f64| {
            if self.is_active[id] || s.is_nan() || s >= -tol * (1.0 + b.abs()) {
                return;
            }
            if best_any.is_none_or(|(_, sb)| s < sb) {
                best_any = Some((id, s));
            }
            if self.hint[id] && best_hint.is_none_or(|(_, sb)| s < sb) {
                best_hint = Some((id, s));
            }
        };
        let base = self.n_eq;
        for i in 0..self.n_ineq {
            let cx = self.cx[i];
            let (l, u) = (prob.l[i], prob.u[i]);
            if l.is_finite() {
                consider(base + 2 * i, cx - l, l);
            }
            if u.is_finite() {
                consider(base + 2 * i + 1, u - cx, u);
            }
        }
        let base = self.n_eq + 2 * self.n_ineq;
        for j in 0..self.n {
            let (lb, ub) = (prob.lb[j], prob.ub[j]);
            if lb.is_finite() {
                consider(base + 2 * j, x[j] - lb, lb);
            }
            if ub.is_finite() {
                consider(base + 2 * j + 1, ub - x[j], ub);
            }
        }
        best_hint.or(best_any).map(|(id, _)| id)
    }

    /// Step 2 for constraint `id`: repeat 2(a)–(c) until `id` is added (or proven
    /// redundant / infeasible).
    fn add_constraint(
        &mut self,
        prob: &QpProblem,
        x: &mut DVector<f64>,
        id: usize,
        iterations: &mut usize,
        max_iterations: usize,
    ) -> Result<AddOutcome, QpError> {
        let n = self.n;
        let is_eq = id < self.n_eq;
        if is_eq {
            // Orient the equality so that s_p(x) ≤ 0, i.e. t₂ ≥ 0 below.
            let i = id;
            let mut e = -prob.b_eq[i];
            for c in 0..n {
                e += prob.a_eq[(i, c)] * x[c];
            }
            self.eq_sign[i] = if e > 0.0 { -1.0 } else { 1.0 };
        }
        let b = self.load_normal(prob, id);
        let tol = self.settings.feasibility_tol * (1.0 + b.abs());
        let mut u_p = 0.0; // multiplier of p, u⁺_{q+1} in the paper
        loop {
            *iterations += 1;
            if *iterations > max_iterations {
                return Err(QpError::MaxIterations { iterations: max_iterations });
            }
            let q = self.active.len();
            // s_p(x) = n_pᵀx − b_p
            let s = self.np.dot(x) - b;

            // ---- Step 2(a): d = Jᵀ n_p, z = J₂ d₂, r = R⁻¹ d₁.
            self.d.gemv_tr(1.0, &self.j, &self.np, 0.0);
            self.z.fill(0.0);
            for k in q..n {
                let dk = self.d[k];
                if dk != 0.0 {
                    self.z.axpy(dk, &self.j.column(k), 1.0);
                }
            }
            for k in (0..q).rev() {
                let mut v = self.d[k];
                for c in (k + 1)..q {
                    v -= self.r[(k, c)] * self.rdir[c];
                }
                self.rdir[k] = v / self.r[(k, k)];
            }

            // ---- Step 2(b): partial step t₁ (first inequality multiplier to reach 0).
            let mut t1 = f64::INFINITY;
            let mut drop_at = usize::MAX;
            let rmax = (0..q).fold(0.0_f64, |a, k| a.max(self.rdir[k].abs()));
            for k in 0..q {
                if self.active[k] >= self.n_eq && self.rdir[k] > 1e-15 * rmax {
                    let ratio = self.u[k] / self.rdir[k];
                    if ratio < t1 {
                        t1 = ratio;
                        drop_at = k;
                    }
                }
            }
            // Full step t₂ = −s_p / (zᵀ n_p), ∞ when n_p depends on the active normals.
            let d_sq = self.d.norm_squared();
            let d2_sq: f64 = (q..n).map(|k| self.d[k] * self.d[k]).sum();
            let ztn = self.z.dot(&self.np);
            let dependent = d2_sq <= self.settings.dependence_tol.powi(2) * d_sq || ztn.is_nan() || ztn <= 0.0;
            let t2 = if dependent { f64::INFINITY } else { (-s / ztn).max(0.0) };

            // ---- Step 2(c).
            if dependent && is_eq && s.abs() <= tol {
                return Ok(AddOutcome::Redundant); // a redundant, consistent equality
            }
            let t = t1.min(t2);
            if t == f64::INFINITY {
                // (i) no step in primal or dual space: infeasible.
                return Err(QpError::Infeasible { constraint: Some(self.decode(id)) });
            }
            if !t.is_finite() {
                return Err(QpError::NumericalFailure { detail: "active-set step length is NaN" });
            }
            // Dual update, common to (ii) and (iii): u ← u − t r, u_p ← u_p + t.
            for k in 0..q {
                self.u[k] -= t * self.rdir[k];
            }
            u_p += t;
            if t2 == f64::INFINITY {
                // (ii) step in dual space only; drop the blocking constraint.
                self.drop_constraint(drop_at);
                continue;
            }
            // (iii) step in primal and dual space.
            x.axpy(t, &self.z, 1.0);
            if t2 <= t1 {
                // Full step: p becomes active.
                self.append_constraint(id, u_p);
                return Ok(AddOutcome::Added);
            }
            // Partial step: drop the blocking constraint and retry p.
            self.drop_constraint(drop_at);
        }
    }

    /// Add constraint `id` to the factorisation, using `d = Jᵀ n_p` of the last
    /// Step 2(a) (J has not changed since).
    fn append_constraint(&mut self, id: usize, u_p: f64) {
        let n = self.n;
        let q = self.active.len();
        // Givens rotations, bottom up, zero d[q+1..n]; J ← J Gᵀ on the same columns.
        for k in ((q + 1)..n).rev() {
            let (a, b) = (self.d[k - 1], self.d[k]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            rotate_columns(&mut self.j, k - 1, k, c, s);
        }
        // New last column of R: [d₁; d_q].
        for i in 0..=q {
            self.r[(i, q)] = self.d[i];
        }
        self.u[q] = u_p;
        self.active.push(id);
        self.is_active[id] = true;
    }

    /// Remove the active constraint at position `k` (Step 2(c)), restoring the
    /// triangular `R` with Givens rotations on rows `(i, i+1)`, `i = k…q−2`.
    fn drop_constraint(&mut self, k: usize) {
        let q = self.active.len();
        let id = self.active.remove(k); // within capacity: no allocation
        self.is_active[id] = false;
        for i in k..(q - 1) {
            self.u[i] = self.u[i + 1];
        }
        // Shift columns k+1..q of R left by one (rows 0..=c+1 are meaningful).
        for c in k..(q - 1) {
            for i in 0..=(c + 1) {
                self.r[(i, c)] = self.r[(i, c + 1)];
            }
        }
        // R is now upper Hessenberg in columns k..q-2: rotate rows (i, i+1).
        for i in k..(q - 1) {
            let (a, b) = (self.r[(i, i)], self.r[(i + 1, i)]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            self.r[(i, i)] = h;
            self.r[(i + 1, i)] = 0.0;
            for col in (i + 1)..(q - 1) {
                let (ri, rj) = (self.r[(i, col)], self.r[(i + 1, col)]);
                self.r[(i, col)] = c * ri + s * rj;
                self.r[(i + 1, col)] = -s * ri + c * rj;
            }
            rotate_columns(&mut self.j, i, i + 1, c, s);
        }
    }

    /// Fill `self.duals` (OSQP signs) from the active set and multipliers.
    fn write_duals(&mut self) {
        self.duals.y_eq.fill(0.0);
        self.duals.z_ineq.fill(0.0);
        self.duals.z_bound.fill(0.0);
        for k in 0..self.active.len() {
            let uk = self.u[k];
            match self.decode(self.active[k]) {
                ConstraintRef::Eq(i) => self.duals.y_eq[i] = -self.eq_sign[i] * uk,
                ConstraintRef::IneqLower(i) => self.duals.z_ineq[i] -= uk,
                ConstraintRef::IneqUpper(i) => self.duals.z_ineq[i] += uk,
                ConstraintRef::BoundLower(j) => self.duals.z_bound[j] -= uk,
                ConstraintRef::BoundUpper(j) => self.duals.z_bound[j] += uk,
            }
        }
    }
}

/// `(col_a, col_b) ← (c·col_a + s·col_b, −s·col_a + c·col_b)`, i.e. `M ← M Gᵀ`.
fn rotate_columns(m: &mut DMatrix<f64>, a: usize, b: usize, c: f64, s: f64) {
    let nrows = m.nrows();
    let data = m.as_mut_slice();
    let (lo, hi) = data.split_at_mut(b * nrows);
    let ca = &mut lo[a * nrows..(a + 1) * nrows];
    let cb = &mut hi[..nrows];
    for (xa, xb) in ca.iter_mut().zip(cb.iter_mut()) {
        let (va, vb) = (*xa, *xb);
        *xa = c * va + s * vb;
        *xb = -s * va + c * vb;
    }
}

impl QpSolver for ActiveSetSolver {
    fn solve(&mut self, problem: &QpProblem, x: &mut DVector<f64>) -> Result<QpInfo, QpError> {
        check_call((self.n, self.n_eq, self.n_ineq), problem, x)?;
        problem.check_sides()?;
        let max_iterations = self.settings.max_iterations.unwrap_or(10 * (self.n + self.n_eq + 2 * self.n_ineq) + 100);

        // Reset the active set (keep the hint).
        for &id in &self.active {
            self.is_active[id] = false;
        }
        self.active.clear();

        // Step 0.
        self.step0(problem, x)?;
        let mut iterations = 0;

        // Step 1, equalities first (in row order).
        for i in 0..self.n_eq {
            self.add_constraint(problem, x, i, &mut iterations, max_iterations)?;
        }
        // Step 1, then the most violated inequality until none is.
        loop {
            if self.n_ineq > 0 {
                self.cx.gemv(1.0, &problem.c, x, 0.0);
            }
            let Some(p) = self.most_violated(problem, x) else { break };
            self.add_constraint(problem, x, p, &mut iterations, max_iterations)?;
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(QpError::NumericalFailure {
                detail: "non-finite solution (NaN or ∞ in q, A_eq, b_eq or C?)"
            });
        }

        self.write_duals();
        if self.settings.warm_start {
            self.clear_hint();
            for &id in &self.active {
                self.hint[id] = id >= self.n_eq;
            }
        }
        Ok(QpInfo {
            iterations,
            objective: problem.objective(x),
            active_set_size: self.active.len(),
            status: QpStatus::Solved,
        })
    }

    fn duals(&self) -> &QpDuals {
        &self.duals
    }

    fn name(&self) -> &'static str {
        "active_set"
    }
}
