//! `wbic` (kind `dynamic_wbc`): whole-body impulse control, seed slide
//! "Dynamic-level Whole-Body Control" (Kim et al. 2019, "Highly Dynamic
//! Quadruped Locomotion via Whole-Body Impulse Control and MPC"; Cheetah-Software WBIC).
//!
//! ```text
//!   q̈_cmd = q̈ᵈ + k_d (q̇ᵈ − q̇) + k_p (qᵈ ⊖ q)
//!   min_{δ_q̈, δ_f}  ½ δ_q̈ᵀ W_q δ_q̈ + ½ δ_fᵀ W_f δ_f
//!   s.t.  M_f (q̈_cmd + [δ_q̈; 0]) + h_f = J_c,fᵀ (f_qp + δ_f)      (6 floating-base rows)
//!         f_qp + δ_f in the m-edge friction pyramid, f_min ≤ f_n ≤ f_max   (stance contacts)
//!   τ = M_j q̈ + h_j − J_c,jᵀ f,   q̈ = q̈_cmd + [δ_q̈; 0],  f = f_qp + δ_f   (actuated rows)
//! ```
//! `f_qp` is `frame.forces` (world, from the balance stage; 0 where none).
//! δ_f is a 3D world force per contact; the pyramid is written by its face
//! normals (`wbc_tasks::cone::face_normal`), the same pyramid the balance QP
//! uses. There is deliberately **no** hard contact-acceleration equality
//! (as in Cheetah-Software's WBIC: on top of the dynamics' rows it leaves only
//! the 6 floating-base relaxations to satisfy 3 rows per stance contact, so in
//! double support it forces them to zero and can make the QP infeasible);
//! contacts are the kinematic WBC's top-priority task, so q̈ᵈ already keeps
//! them still.
//!
//! TOML parameters (defaults): `accel_kp = 100`, `accel_kd = 20` (k_p, k_d,
//! all nv), `accel_weight = 0.1` (W_q = w I₆; or six weights, base linear x, y, z, angular x, y, z), `force_weight = 1.0` (W_f),
//! `moment_weight = [0, 0, 0]` (weights of the moment of δ_f about the CoM, world x, y, z: keep the
//! balance stage's centroidal moment, e.g. its yaw moment), `mu = 0.6`, `edges = 6`, `cone_frame = "world"`, `min_normal_force = 0`,
//! `max_normal_force` (none), `joint_kp = 0`, `joint_kd = 0` (low-level PD on
//! top, sent with the command), `backend = "active_set"`.
//!
//! Output `frame.command` (mode Torque, `tau_ff` clamped to each joint's
//! `torque_limit`, `q_des`/`qd_des` from `frame.joints`). Counters:
//! `qp_failures` (solved with δ = 0 instead), `torque_clamps` (joint-ticks
//! clamped), `fallbacks` (non-finite result: damping command sent).

use nalgebra::{DVector, Vector3};
use serde::Deserialize;
use stride_core::algorithms::difference;
use stride_core::config::ConfigError;
use stride_core::control::{Claims, FrameAccess, Params, Slot, Stage, StageError, StageKind, StagePlugin, TickContext};
use stride_core::model::JointKind;
use stride_core::qp::{QpBackend, QpError, QpProblem, QpSolver, make_solver};
use stride_core::robot::Robot;
use stride_core::wire::CommandMode;
use wbc_tasks::cone::{ConeFrame, face_normal};
use wbc_tasks::linalg::all_finite;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WbicParams {
    #[serde(default = "d_kp")]
    accel_kp: f64,
    #[serde(default = "d_kd")]
    accel_kd: f64,
    #[serde(default = "d_wq")]
    accel_weight: BaseWeights,
    #[serde(default = "d_wf")]
    force_weight: f64,
    #[serde(default = "d_mu")]
    mu: f64,
    #[serde(default = "d_edges")]
    edges: usize,
    #[serde(default)]
    cone_frame: ConeFrame,
    #[serde(default)]
    min_normal_force: f64,
    #[serde(default)]
    max_normal_force: Option<f64>,
    #[serde(default)]
    joint_kp: f64,
    #[serde(default)]
    joint_kd: f64,
    #[serde(default = "d_backend")]
    backend: QpBackend,
    /// `floating_base` (seed: δ on the 6 base accelerations) or `full` (δ on all nv, plus a
    /// soft contact-acceleration constraint `J_c q̈ + J̇_c v = −k_c J_c v`).
    #[serde(default)]
    relax: Relax,
    #[serde(default = "d_wj")]
    joint_accel_weight: f64,
    #[serde(default = "d_wc")]
    contact_weight: f64,
    #[serde(default = "d_kc")]
    contact_kd: f64,
    #[serde(default)]
    moment_weight: [f64; 3],
}

/// Weights of the 6 floating-base acceleration relaxations (base frame:
/// linear x, y, z, angular x, y, z): one number for all, or one per axis.
/// A large yaw weight makes the QP realise the commanded base yaw
/// acceleration through the contact forces (the only yaw actuator of a
/// point-foot robot without hip yaw) instead of relaxing it.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
enum BaseWeights {
    All(f64),
    PerAxis([f64; 6]),
}

impl BaseWeights {
    fn axis(&self, i: usize) -> f64 {
        match self {
            BaseWeights::All(w) => *w,
            BaseWeights::PerAxis(w) => w[i],
        }
    }
}

/// Which accelerations the QP may relax.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Relax {
    #[default]
    FloatingBase,
    Full,
}

fn d_wj() -> f64 {
    1.0
}
fn d_wc() -> f64 {
    1.0e4
}
fn d_kc() -> f64 {
    0.0
}

fn d_kp() -> f64 {
    100.0
}
fn d_kd() -> f64 {
    20.0
}
fn d_wq() -> BaseWeights {
    BaseWeights::All(0.1)
}
fn d_wf() -> f64 {
    1.0
}
fn d_mu() -> f64 {
    0.6
}
fn d_edges() -> usize {
    6
}
fn d_backend() -> QpBackend {
    QpBackend::ActiveSet
}

/// The WBIC stage.
pub struct Wbic {
    kp: f64,
    kd: f64,
    mu: f64,
    edges: usize,
    cone_frame: ConeFrame,
    f_min: f64,
    f_max: f64,
    joint_kp: f64,
    joint_kd: f64,
    /// (idx_q, idx_v, torque limit, safe-mode kd) per actuated joint, model order.
    act: Vec<(usize, usize, f64, f64)>,
    qp: QpProblem,
    solver: Box<dyn QpSolver>,
    x: DVector<f64>,
    dqe: DVector<f64>,
    qdd_cmd: DVector<f64>,
    qdd: DVector<f64>,
    tau_full: DVector<f64>,
    rhs: DVector<f64>,
    f_qp: Vec<Vector3<f64>>,
    f: Vec<Vector3<f64>>,
    stance: Vec<bool>,
    relax: Relax,
    nrel: usize,
    w_diag: DVector<f64>,
    w_contact: f64,
    contact_kd: f64,
    /// Weights of the moment of δ_f about the CoM (world x, y, z) and its row scratch.
    moment_weight: Vector3<f64>,
    moment_row: DVector<f64>,
    qp_failures: u64,
    torque_clamps: u64,
    fallbacks: u64,
}

impl StagePlugin for Wbic {
    const NAME: &'static str = "wbic";
    const KIND: StageKind = StageKind::DynamicWbc;
    /// Reads the plan (stance), the joint reference and the contact forces; writes the command.
    const CLAIMS: Claims = Claims::new(&[Slot::Plan, Slot::Joints, Slot::Forces], &[Slot::Command]);

    fn create(params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        let p: WbicParams = params.parse()?;
        let key = |k: &str| format!("{}.{k}", params.key);
        for (name, v) in
            [("accel_kp", p.accel_kp), ("accel_kd", p.accel_kd), ("joint_kp", p.joint_kp), ("joint_kd", p.joint_kd)]
        {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(params.error(&key(name), "must be finite and ≥ 0"));
            }
        }
        if !(0..6).all(|i| p.accel_weight.axis(i) > 0.0 && p.accel_weight.axis(i).is_finite()) {
            return Err(params.error(
                &key("accel_weight"),
                "must be finite and > 0 (one number, or six: base linear x, y, z, angular x, y, z)",
            ));
        }
        for (name, v) in [("force_weight", p.force_weight), ("mu", p.mu)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(params.error(&key(name), "must be finite and > 0"));
            }
        }
        if p.edges < 3 {
            return Err(params.error(&key("edges"), "a friction pyramid needs at least 3 edges"));
        }
        let f_max = p.max_normal_force.unwrap_or(f64::INFINITY);
        if !(p.min_normal_force >= 0.0 && p.min_normal_force.is_finite() && f_max >= p.min_normal_force) {
            return Err(params.error(&key("min_normal_force"), "need 0 ≤ min_normal_force ≤ max_normal_force"));
        }
        let model = &robot.model;
        let act: Vec<_> = model
            .joints
            .iter()
            .filter(|j| !matches!(j.kind, JointKind::Universe | JointKind::FreeFlyer))
            .zip(&robot.joints)
            .map(|(j, spec)| (j.idx_q, j.idx_v, spec.torque_limit, spec.kd))
            .collect();
        if act.len() != model.n_actuated() || model.joints.get(1).is_none_or(|j| j.kind != JointKind::FreeFlyer) {
            return Err(params.error(params.key, "wbic needs a free-flyer base and 1-DoF actuated joints"));
        }
        for (name, v) in [("joint_accel_weight", p.joint_accel_weight), ("contact_weight", p.contact_weight)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(params.error(&key(name), "must be finite and > 0"));
            }
        }
        if !p.moment_weight.iter().all(|w| *w >= 0.0 && w.is_finite()) {
            return Err(params.error(&key("moment_weight"), "must be finite and ≥ 0 (world x, y, z)"));
        }
        if !(p.contact_kd >= 0.0 && p.contact_kd.is_finite()) {
            return Err(params.error(&key("contact_kd"), "must be finite and ≥ 0"));
        }
        let nc = robot.contacts.len();
        let nv = model.nv;
        let nrel = match p.relax {
            Relax::FloatingBase => 6,
            Relax::Full => nv,
        };
        let n = nrel + 3 * nc;
        let n_ineq = nc * (p.edges + 1);
        let mut qp = QpProblem::new(n, 6, n_ineq);
        let mut w_diag = DVector::zeros(n);
        for i in 0..n {
            w_diag[i] = if i < 6 {
                p.accel_weight.axis(i)
            } else if i < nrel {
                p.joint_accel_weight
            } else {
                p.force_weight
            };
            qp.p[(i, i)] = w_diag[i];
        }
        Ok(Wbic {
            kp: p.accel_kp,
            kd: p.accel_kd,
            mu: p.mu,
            edges: p.edges,
            cone_frame: p.cone_frame,
            f_min: p.min_normal_force,
            f_max,
            joint_kp: p.joint_kp,
            joint_kd: p.joint_kd,
            act,
            qp,
            solver: make_solver(p.backend, n, 6, n_ineq),
            x: DVector::zeros(n),
            dqe: DVector::zeros(nv),
            qdd_cmd: DVector::zeros(nv),
            qdd: DVector::zeros(nv),
            tau_full: DVector::zeros(nv),
            rhs: DVector::zeros(6),
            f_qp: vec![Vector3::zeros(); nc],
            f: vec![Vector3::zeros(); nc],
            stance: vec![false; nc],
            relax: p.relax,
            nrel,
            w_diag,
            w_contact: p.contact_weight,
            contact_kd: p.contact_kd,
            moment_weight: p.moment_weight.into(),
            moment_row: DVector::zeros(3 * nc),
            qp_failures: 0,
            torque_clamps: 0,
            fallbacks: 0,
        })
    }
}

impl Wbic {
    /// q̈_cmd of the last tick.
    pub fn qdd_cmd(&self) -> &DVector<f64> {
        &self.qdd_cmd
    }
    /// q̈ = q̈_cmd + [δ_q̈; 0] of the last tick.
    pub fn qdd(&self) -> &DVector<f64> {
        &self.qdd
    }
    /// Contact forces f = f_qp + δ_f of the last tick (world).
    pub fn forces(&self) -> &[Vector3<f64>] {
        &self.f
    }
    /// Whether each contact was in stance last tick.
    pub fn stance(&self) -> &[bool] {
        &self.stance
    }
    /// `M q̈ + h − J_cᵀ f` of the last tick (nv; its actuated rows are τ before clamping).
    pub fn generalized_torque(&self) -> &DVector<f64> {
        &self.tau_full
    }

    fn fill_qp(&mut self, ctx: &TickContext) {
        let dy = ctx.dynamics;
        let m = &dy.data.mass_matrix;
        // rhs = −(M_f q̈_cmd + h_f − J_c,fᵀ f_qp)
        for r in 0..6 {
            let mut s = dy.data.nle[r];
            for c in 0..m.ncols() {
                s += m[(r, c)] * self.qdd_cmd[c];
            }
            self.rhs[r] = s;
        }
        for (k, jac) in dy.contact_jacobians.iter().enumerate() {
            if self.stance[k] {
                for r in 0..6 {
                    self.rhs[r] -= (0..3).map(|a| jac[(a, r)] * self.f_qp[k][a]).sum::<f64>();
                }
            }
        }
        let nrel = self.nrel;
        for r in 0..6 {
            self.qp.b_eq[r] = -self.rhs[r];
            for c in 0..nrel {
                self.qp.a_eq[(r, c)] = m[(r, c)];
            }
        }
        let moments = self.moment_weight.iter().any(|w| *w > 0.0);
        if self.relax == Relax::Full || moments {
            let n = self.qp.p.nrows();
            for i in 0..n {
                for j in 0..n {
                    self.qp.p[(i, j)] = if i == j { self.w_diag[i] } else { 0.0 };
                }
                self.qp.q[i] = 0.0;
            }
        }
        if moments {
            // ½ Σ_a w_a (e_a · Σ_k (p_k − c) × δf_k)²: keeps the balance stage's moment about
            // the CoM; row a over δf_k is e_a × (p_k − c).
            let c = dy.data.com;
            for a in 0..3 {
                let w = self.moment_weight[a];
                if w == 0.0 {
                    continue;
                }
                let e = Vector3::ith(a, 1.0);
                for (k, cp) in dy.contact_points.iter().enumerate() {
                    let g = if self.stance[k] { e.cross(&(cp.position - c)) } else { Vector3::zeros() };
                    self.moment_row.fixed_rows_mut::<3>(3 * k).copy_from(&g);
                }
                let m = self.moment_row.len();
                for i in 0..m {
                    for j in 0..m {
                        self.qp.p[(nrel + i, nrel + j)] += w * self.moment_row[i] * self.moment_row[j];
                    }
                }
            }
        }
        if self.relax == Relax::Full {
            // Soft contact acceleration: w_c ‖J_c δ + r_c‖², r_c = J_c q̈_cmd + J̇_c v + k_c J_c v.
            for (k, jac) in dy.contact_jacobians.iter().enumerate() {
                if !self.stance[k] {
                    continue;
                }
                let mut r = Vector3::zeros();
                for a in 0..3 {
                    let mut s = dy.contact_drifts[k].linear[a];
                    for c in 0..nrel {
                        s += jac[(a, c)] * (self.qdd_cmd[c] + self.contact_kd * ctx.v[c]);
                    }
                    r[a] = s;
                }
                for i in 0..nrel {
                    let mut qi = 0.0;
                    for a in 0..3 {
                        qi += jac[(a, i)] * r[a];
                    }
                    self.qp.q[i] += self.w_contact * qi;
                    for j in 0..nrel {
                        let mut s = 0.0;
                        for a in 0..3 {
                            s += jac[(a, i)] * jac[(a, j)];
                        }
                        self.qp.p[(i, j)] += self.w_contact * s;
                    }
                }
            }
        }
        let rows = self.edges + 1;
        for (k, jac) in dy.contact_jacobians.iter().enumerate() {
            let on = self.stance[k];
            for a in 0..3 {
                for r in 0..6 {
                    self.qp.a_eq[(r, nrel + 3 * k + a)] = if on { -jac[(a, r)] } else { 0.0 };
                }
            }
            let rc = self.cone_frame.rotation(&dy.contact_points[k].rotation);
            for i in 0..rows {
                let row = k * rows + i;
                // world-frame row vector: n_cᵀ R_Cᵀ
                let nrm = if i < self.edges { face_normal(self.mu, self.edges, i) } else { Vector3::z() };
                let w = rc * nrm;
                for a in 0..3 {
                    self.qp.c[(row, nrel + 3 * k + a)] = if on { w[a] } else { 0.0 };
                }
                let base = w.dot(&self.f_qp[k]);
                if on {
                    if i < self.edges {
                        self.qp.l[row] = -base;
                        self.qp.u[row] = f64::INFINITY;
                    } else {
                        self.qp.l[row] = self.f_min - base;
                        self.qp.u[row] = self.f_max - base;
                    }
                } else {
                    self.qp.l[row] = f64::NEG_INFINITY;
                    self.qp.u[row] = f64::INFINITY;
                }
            }
        }
    }

    /// τ_full = M q̈ + h − Σ J_kᵀ f_k.
    fn inverse_dynamics(&mut self, ctx: &TickContext) {
        let dy = ctx.dynamics;
        self.tau_full.copy_from(&dy.data.nle);
        self.tau_full.gemv(1.0, &dy.data.mass_matrix, &self.qdd, 1.0);
        for (k, jac) in dy.contact_jacobians.iter().enumerate() {
            if self.stance[k] {
                self.tau_full.gemv_tr(-1.0, &jac.fixed_rows::<3>(0), &self.f[k], 1.0);
            }
        }
    }

    fn solve(&mut self) -> Result<(), QpError> {
        if !all_finite(self.qp.b_eq.as_slice()) || !all_finite(self.qp.a_eq.as_slice()) {
            return Err(QpError::NumericalFailure { detail: "non-finite WBIC data" });
        }
        self.solver.solve(&self.qp, &mut self.x)?;
        if !all_finite(self.x.as_slice()) {
            return Err(QpError::NumericalFailure { detail: "non-finite WBIC solution" });
        }
        Ok(())
    }
}

impl Stage for Wbic {
    fn process(&mut self, ctx: &TickContext, frame: &mut FrameAccess) -> Result<(), StageError> {
        let model = &ctx.robot.model;
        let nc = self.stance.len();
        let (plan, forces) = (frame.plan.read()?, frame.forces.read()?);
        // q̈_cmd = q̈ᵈ + k_d (q̇ᵈ − q̇) + k_p (qᵈ ⊖ q); an invalid reference holds (q_d = q, v_d = a_d = 0).
        let j = frame.joints.read()?;
        if j.valid {
            difference(model, ctx.q, &j.q, &mut self.dqe);
            for i in 0..self.qdd_cmd.len() {
                self.qdd_cmd[i] = j.a[i] + self.kd * (j.v[i] - ctx.v[i]) + self.kp * self.dqe[i];
            }
        } else {
            for i in 0..self.qdd_cmd.len() {
                self.qdd_cmd[i] = -self.kd * ctx.v[i];
            }
        }
        for k in 0..nc {
            self.stance[k] = plan.contacts.get(k).is_some_and(|c| c.stance);
            let fk = forces.get(k).filter(|f| f.active && self.stance[k]).map_or(Vector3::zeros(), |f| f.force);
            self.f_qp[k] = if fk.iter().all(|x| x.is_finite()) { fk } else { Vector3::zeros() };
        }
        self.fill_qp(ctx);
        let solved = self.solve();
        if solved.is_err() {
            self.qp_failures += 1;
            self.x.fill(0.0);
        }
        self.qdd.copy_from(&self.qdd_cmd);
        for i in 0..self.nrel {
            self.qdd[i] += self.x[i];
        }
        for k in 0..nc {
            self.f[k] = if self.stance[k] {
                self.f_qp[k] + self.x.fixed_rows::<3>(self.nrel + 3 * k)
            } else {
                Vector3::zeros()
            };
        }
        self.inverse_dynamics(ctx);
        if !all_finite(self.tau_full.as_slice()) {
            // q̈ = 0, f = f_qp: gravity/bias compensation with the planned forces.
            self.qdd.fill(0.0);
            for k in 0..nc {
                self.f[k] = self.f_qp[k];
            }
            self.inverse_dynamics(ctx);
        }
        let cmd = frame.command.write()?;
        if !all_finite(self.tau_full.as_slice()) || !all_finite(ctx.q.as_slice()) {
            self.fallbacks += 1;
            cmd.mode = CommandMode::Damping;
            for (i, &(_, _, _, kd)) in self.act.iter().enumerate() {
                cmd.tau_ff[i] = 0.0;
                cmd.q_des[i] = 0.0;
                cmd.qd_des[i] = 0.0;
                cmd.kp[i] = 0.0;
                cmd.kd[i] = kd;
            }
            return Ok(());
        }
        cmd.mode = CommandMode::Torque;
        for (i, &(iq, iv, limit, _)) in self.act.iter().enumerate() {
            let t = self.tau_full[iv];
            let tc = t.clamp(-limit, limit);
            if tc != t {
                self.torque_clamps += 1;
            }
            cmd.tau_ff[i] = tc;
            cmd.q_des[i] = if j.valid { j.q[iq] } else { ctx.q[iq] };
            cmd.qd_des[i] = if j.valid { j.v[iv] } else { 0.0 };
            cmd.kp[i] = self.joint_kp;
            cmd.kd[i] = self.joint_kd;
        }
        Ok(())
    }

    fn counters(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("qp_failures", self.qp_failures as f64),
            ("torque_clamps", self.torque_clamps as f64),
            ("fallbacks", self.fallbacks as f64),
        ]
    }
}

#[cfg(test)]
mod tests;

stride_core::export_plugin! { stages: [Wbic], tasks: [] }
