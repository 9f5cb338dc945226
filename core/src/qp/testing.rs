//! Test and benchmark helpers: seeded random QPs, a friction-cone QP, KKT residuals.
//!
//! Kept in the library (dependency-free, with its own tiny RNG) so that unit tests,
//! integration tests, benches and plug-in crates all build the same problems.

use super::{QpDuals, QpProblem};
use nalgebra::DVector;

/// SplitMix64: a tiny seeded generator, good enough for test data.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }
}

/// A random strictly convex, feasible QP of the given size (see
/// [`fill_random_problem`]).
pub fn random_problem(n: usize, n_eq: usize, n_ineq: usize, seed: u64) -> QpProblem {
    let mut qp = QpProblem::new(n, n_eq, n_ineq);
    fill_random_problem(&mut qp, seed);
    qp
}

/// Overwrite `qp` (any size) with a random strictly convex QP that is feasible by
/// construction: a random point `x_f` satisfies every constraint, `P = MᵀM/n + 0.5 I`,
/// and `q` is large enough that many constraints are active at the optimum.
/// Inequality rows are two-sided, lower-only or upper-only at random; about half the
/// variables get bounds (some one-sided). Does not allocate.
pub fn fill_random_problem(qp: &mut QpProblem, seed: u64) {
    let (n, n_eq, n_ineq) = qp.dims();
    let mut rng = SplitMix64::new(seed);
    // P = MᵀM / n + 0.5 I, accumulated one random row m of M at a time
    // (q serves as scratch for m; it is drawn afterwards).
    qp.p.fill(0.0);
    for _ in 0..n {
        for j in 0..n {
            qp.q[j] = rng.uniform(-1.0, 1.0);
        }
        for i in 0..n {
            for j in 0..n {
                qp.p[(i, j)] += qp.q[i] * qp.q[j] / n as f64;
            }
        }
    }
    for i in 0..n {
        qp.p[(i, i)] += 0.5;
    }
    for i in 0..n {
        qp.q[i] = rng.uniform(-5.0, 5.0);
    }
    // x_f, stored temporarily in lb (overwritten below).
    for j in 0..n {
        qp.lb[j] = rng.uniform(-1.0, 1.0);
    }
    for i in 0..n_eq {
        let mut b = 0.0;
        for j in 0..n {
            let a = rng.uniform(-1.0, 1.0);
            qp.a_eq[(i, j)] = a;
            b += a * qp.lb[j];
        }
        qp.b_eq[i] = b;
    }
    for i in 0..n_ineq {
        let mut cx = 0.0;
        for j in 0..n {
            let c = rng.uniform(-1.0, 1.0);
            qp.c[(i, j)] = c;
            cx += c * qp.lb[j];
        }
        let kind = rng.next_u64() % 3;
        let lo = cx - rng.uniform(0.05, 1.0);
        let hi = cx + rng.uniform(0.05, 1.0);
        qp.l[i] = if kind == 2 { f64::NEG_INFINITY } else { lo };
        qp.u[i] = if kind == 1 { f64::INFINITY } else { hi };
    }
    for j in 0..n {
        let xf = qp.lb[j];
        let kind = rng.next_u64() % 6;
        let lo = xf - rng.uniform(0.1, 1.0);
        let hi = xf + rng.uniform(0.1, 1.0);
        qp.lb[j] = if kind == 0 || kind == 1 { lo } else { f64::NEG_INFINITY };
        qp.ub[j] = if kind == 0 || kind == 2 { hi } else { f64::INFINITY };
    }
}

/// A centroidal balance QP: contact-force weights `ρ ≥ 0` on the 6 edges of a
/// friction pyramid at each of 2 point contacts, fitting a desired wrench.
///
/// Edge `i` of a pyramid is `uᵢ = [μ cos(2π i/6), μ sin(2π i/6), 1]` (an inner,
/// conservative pyramid). Contacts sit at `(0, ±0.1, −0.68)` from the CoM. The wrench
/// of `ρ` about the CoM is `W ρ` (`W` is 6×12: forces over moments `p × f`).
///
/// `min ½‖W ρ − w_des‖² + ½ ε‖ρ‖²`, i.e. `P = WᵀW + εI`, `q = −Wᵀ w_des`,
/// subject to `ρ ≥ 0` (bounds) and, per contact, a normal force limit
/// `Σ_edges ρ ≤ f_max` (one-sided inequality rows, `l = −∞`).
/// Returns the problem and `W` (row-major, 6×12) for checking the fit.
pub fn friction_cone_problem(mu: f64, w_des: [f64; 6], f_max: f64, eps: f64) -> (QpProblem, [[f64; 12]; 6]) {
    let mut w = [[0.0; 12]; 6];
    let contacts = [[0.0, 0.1, -0.68], [0.0, -0.1, -0.68]];
    for (c, p) in contacts.iter().enumerate() {
        for i in 0..6 {
            let th = 2.0 * std::f64::consts::PI * i as f64 / 6.0;
            let u = [mu * th.cos(), mu * th.sin(), 1.0];
            let m = [p[1] * u[2] - p[2] * u[1], p[2] * u[0] - p[0] * u[2], p[0] * u[1] - p[1] * u[0]];
            let col = 6 * c + i;
            for k in 0..3 {
                w[k][col] = u[k];
                w[3 + k][col] = m[k];
            }
        }
    }
    let mut qp = QpProblem::new(12, 0, 2);
    for a in 0..12 {
        for b in 0..12 {
            qp.p[(a, b)] = (0..6).map(|k| w[k][a] * w[k][b]).sum::<f64>() + if a == b { eps } else { 0.0 };
        }
        qp.q[a] = -(0..6).map(|k| w[k][a] * w_des[k]).sum::<f64>();
        qp.lb[a] = 0.0;
    }
    for c in 0..2 {
        for i in 0..6 {
            qp.c[(c, 6 * c + i)] = 1.0;
        }
        qp.u[c] = f_max;
    }
    (qp, w)
}

/// Largest violations of the KKT conditions at `(x, duals)` (∞-norms), with the
/// sign convention of [`QpDuals`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktResiduals {
    /// `‖P x + q + A_eqᵀ y + Cᵀ z + z_bound‖∞` (P symmetrised from its upper triangle).
    pub stationarity: f64,
    /// Largest violation of `A_eq x = b_eq`, `l ≤ C x ≤ u`, `lb ≤ x ≤ ub`.
    pub primal: f64,
    /// Largest `|z⁺ (u − Cx)|`, `|z⁻ (Cx − l)|` (same for bounds) over finite sides.
    pub complementarity: f64,
    /// Largest multiplier pushing against a side that does not exist
    /// (`z > 0` with `u = ∞`, `z < 0` with `l = −∞`).
    pub dual_sign: f64,
}

impl KktResiduals {
    /// The largest of the four.
    pub fn max(&self) -> f64 {
        self.stationarity.max(self.primal).max(self.complementarity).max(self.dual_sign)
    }
}

/// KKT residuals of a candidate primal–dual pair.
pub fn kkt_residuals(qp: &QpProblem, x: &DVector<f64>, duals: &QpDuals) -> KktResiduals {
    let (n, n_eq, n_ineq) = qp.dims();
    let mut r = KktResiduals { stationarity: 0.0, primal: 0.0, complementarity: 0.0, dual_sign: 0.0 };
    // stationarity
    for i in 0..n {
        let mut g = qp.q[i] + duals.z_bound[i];
        for j in 0..n {
            let pij = if i <= j { qp.p[(i, j)] } else { qp.p[(j, i)] };
            g += pij * x[j];
        }
        for k in 0..n_eq {
            g += qp.a_eq[(k, i)] * duals.y_eq[k];
        }
        for k in 0..n_ineq {
            g += qp.c[(k, i)] * duals.z_ineq[k];
        }
        r.stationarity = r.stationarity.max(g.abs());
    }
    for k in 0..n_eq {
        let ax: f64 = (0..n).map(|j| qp.a_eq[(k, j)] * x[j]).sum();
        r.primal = r.primal.max((ax - qp.b_eq[k]).abs());
    }
    let side = |v: f64, lo: f64, hi: f64, z: f64, r: &mut KktResiduals| {
        r.primal = r.primal.max(lo - v).max(v - hi);
        if hi.is_finite() {
            r.complementarity = r.complementarity.max((z.max(0.0) * (hi - v)).abs());
        } else {
            r.dual_sign = r.dual_sign.max(z.max(0.0));
        }
        if lo.is_finite() {
            r.complementarity = r.complementarity.max((z.min(0.0) * (v - lo)).abs());
        } else {
            r.dual_sign = r.dual_sign.max((-z).max(0.0));
        }
    };
    for k in 0..n_ineq {
        let cx: f64 = (0..n).map(|j| qp.c[(k, j)] * x[j]).sum();
        side(cx, qp.l[k], qp.u[k], duals.z_ineq[k], &mut r);
    }
    for j in 0..n {
        side(x[j], qp.lb[j], qp.ub[j], duals.z_bound[j], &mut r);
    }
    r
}
