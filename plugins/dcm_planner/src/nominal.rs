//! Nominal step values (seed slide "Walking Motion Planner – Step Timing
//! Adjustment (1)"; Khadiv et al., T-RO 2020, §III) and viability bounds on
//! the DCM offset. Pure functions of the parameters, the commanded velocity
//! and the stance side, so they are unit-tested against hand computations.

/// Which foot is the stance foot of the current step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// σ = (−1)ⁿ of the seed's `b_y,nom`: **+1 for left stance, −1 for right stance**.
    ///
    /// Derivation (world/heading frame, y to the left). Let `p_k` be the stance
    /// foot of step k and `b_k = ξ(T) − p_{k+1}` the DCM offset at the end of
    /// step k. The LIPM gives `ξ(T) = p_k + b_{k−1} e^{ω₀T}`, so
    /// `b_k = τ b_{k−1} − Δ_k` with `Δ_k = p_{k+1} − p_k`. In a periodic gait
    /// the lateral step alternates, `Δ_k = −σ_k l_p + W` (left stance ⇒ the
    /// right foot lands at −y). Trying `b_k = α σ_k + c` with `σ_{k−1} = −σ_k`:
    /// `α σ_k + c = τ(−α σ_k + c) + σ_k l_p − W`, hence `α = l_p/(1+τ)` and
    /// `c = −W/(1−τ)`:
    ///
    /// `b_y,nom = σ l_p/(1+τ) − W/(1−τ)`.
    ///
    /// Check: at the end of a left-stance step with W = 0 the DCM must lie
    /// *inside* (left of) the new right foot, so that it diverges back towards
    /// the left during the next step: `b_y > 0` ✓.
    pub fn sigma(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// The parameters the nominal values depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    pub omega: f64,
    /// QP timing bounds [s].
    pub t_min: f64,
    pub t_max: f64,
    /// Upper end of the nominal window `B_u³` [s] (the seed uses `t_max`).
    pub t_nom_max: f64,
    /// Step length bounds (heading x, relative to the stance foot) [m].
    pub l_min: f64,
    pub l_max: f64,
    /// Step width bounds: lateral deviation `W` from the nominal width `l_p`,
    /// measured outwards (towards the swing side) [m].
    pub w_min: f64,
    pub w_max: f64,
    /// Nominal lateral foot spacing [m].
    pub l_p: f64,
}

/// Nominal step timing, location and DCM offset (heading frame, relative to the stance foot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nominal {
    pub t: f64,
    pub tau: f64,
    /// `L_nom = v_x T_nom`, `W_nom = v_y T_nom`.
    pub l: f64,
    pub w: f64,
    /// Nominal next step `u = (L_nom, −σ l_p + W_nom)`.
    pub u: [f64; 2],
    /// Nominal DCM offset `b = (b_x, b_y)`.
    pub b: [f64; 2],
}

impl Gait {
    /// `B_l = max(L_min/|v_x|, W_min/|v_y|, T_min)`, `B_u = min(L_max/|v_x|, W_max/|v_y|, T_nom_max)`,
    /// each velocity term dropped on its own when that velocity is zero.
    pub fn timing_window(&self, v: [f64; 2]) -> (f64, f64) {
        let mut lo = self.t_min;
        let mut hi = self.t_nom_max;
        const V_EPS: f64 = 1e-9;
        let (ax, ay) = (v[0].abs(), v[1].abs());
        if ax > V_EPS {
            lo = lo.max(self.l_min / ax);
            hi = hi.min(self.l_max / ax);
        }
        if ay > V_EPS {
            lo = lo.max(self.w_min / ay);
            hi = hi.min(self.w_max / ay);
        }
        (lo, hi)
    }

    /// The seed's nominal values for commanded heading-frame velocity `v` and stance `side`.
    pub fn nominal(&self, v: [f64; 2], side: Side) -> Nominal {
        let (lo, hi) = self.timing_window(v);
        let t = 0.5 * (lo + hi);
        let tau = (self.omega * t).exp();
        let l = v[0] * t;
        let w = v[1] * t;
        let sigma = side.sigma();
        let bx = l / (tau - 1.0);
        let by = sigma * self.l_p / (1.0 + tau) - w / (1.0 - tau);
        Nominal { t, tau, l, w, u: [l, -sigma * self.l_p + w], b: [bx, by] }
    }

    /// Hard bounds on the next step `u` (heading frame, relative to the stance foot):
    /// `u_x ∈ [L_min, L_max]`; outward width `−σ u_y ∈ [l_p + W_min, l_p + W_max]`.
    pub fn step_bounds(&self, side: Side) -> ([f64; 2], [f64; 2]) {
        let (wlo, whi) = (self.l_p + self.w_min, self.l_p + self.w_max);
        let y = match side {
            Side::Left => [-whi, -wlo],
            Side::Right => [wlo, whi],
        };
        ([self.l_min, self.l_max], y)
    }

    /// Viability bounds on the DCM offset: the range of the nominal offsets
    /// over all step lengths/widths and durations inside the bounds (T-RO 2020,
    /// eq. 19–20 in spirit): `b_x = L/(τ−1)`, `b_y = σ l_p/(1+τ) − W/(1−τ)`,
    /// `L ∈ [L_min, L_max]`, outward `W` in its bounds, `τ ∈ [e^{ω₀T_min}, e^{ω₀T_max}]`
    /// (sampled; both expressions are monotone in L, W).
    pub fn offset_bounds(&self, side: Side) -> ([f64; 2], [f64; 2]) {
        let sigma = side.sigma();
        let mut bx = [f64::INFINITY, f64::NEG_INFINITY];
        let mut by = [f64::INFINITY, f64::NEG_INFINITY];
        // Outward deviation −σW ∈ [w_min, w_max] ⇒ W ∈ −σ·[w_min, w_max].
        let ws = [-sigma * self.w_min, -sigma * self.w_max];
        const N: usize = 16;
        for i in 0..=N {
            let t = self.t_min + (self.t_max - self.t_min) * i as f64 / N as f64;
            let tau = (self.omega * t).exp();
            for l in [self.l_min, self.l_max] {
                let b = l / (tau - 1.0);
                bx = [bx[0].min(b), bx[1].max(b)];
            }
            for w in ws {
                let b = sigma * self.l_p / (1.0 + tau) - w / (1.0 - tau);
                by = [by[0].min(b), by[1].max(b)];
            }
        }
        (bx, by)
    }
}
