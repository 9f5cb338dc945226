//! The benchmark cases shared by `benches/dynamics.rs` (criterion) and
//! `examples/bench_dynamics.rs` (side-by-side table with pinocchio): one
//! robot at a fixed random state, and one closure-free function per
//! algorithm, named as in `core/benches/pinocchio/bench.cpp`.

#![allow(dead_code)]

use nalgebra::{DVector, Matrix6xX, UnitQuaternion};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use stride_core::algorithms::*;
use stride_core::model::{Data, Model};
use stride_core::robot::Robot;

/// A robot at a fixed random state, with the scratch every case writes to.
pub struct Bench {
    pub name: String,
    pub model: Model,
    pub data: Data,
    /// Frame of the first contact (its Jacobian is the `frame_jacobian` case).
    pub contact_frame: usize,
    pub q: DVector<f64>,
    pub v: DVector<f64>,
    pub a: DVector<f64>,
    /// A second configuration (`difference(q, q1)`).
    pub q1: DVector<f64>,
    pub jac: Matrix6xX<f64>,
    pub out_q: DVector<f64>,
    pub out_v: DVector<f64>,
}

pub fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

/// Uniform in [-1, 1] for every joint and velocity; a random unit quaternion
/// and a position within a metre for the base.
fn random_q(model: &Model, rng: &mut StdRng) -> DVector<f64> {
    let mut q = DVector::from_fn(model.nq, |_, _| rng.random_range(-1.0..1.0));
    let quat = UnitQuaternion::from_euler_angles(
        rng.random_range(-3.0..3.0),
        rng.random_range(-1.5..1.5),
        rng.random_range(-3.0..3.0),
    );
    q[3] = quat.i;
    q[4] = quat.j;
    q[5] = quat.k;
    q[6] = quat.w;
    q
}

impl Bench {
    pub fn new(dir: &Path) -> Bench {
        let robot = Robot::load(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        let model = robot.model;
        let mut rng = StdRng::seed_from_u64(20240611);
        let q = random_q(&model, &mut rng);
        let q1 = random_q(&model, &mut rng);
        let v = DVector::from_fn(model.nv, |_, _| rng.random_range(-1.0..1.0));
        let a = DVector::from_fn(model.nv, |_, _| rng.random_range(-1.0..1.0));
        let nv = model.nv;
        let mut b = Bench {
            name: robot.name,
            data: Data::new(&model),
            contact_frame: robot.contacts[0].frame,
            jac: Matrix6xX::zeros(nv),
            out_q: DVector::zeros(model.nq),
            out_v: DVector::zeros(nv),
            model,
            q,
            v,
            a,
            q1,
        };
        b.prepare();
        b
    }

    /// Leaves `data` with the kinematics at `q` (what `frame_jacobian` needs).
    pub fn prepare(&mut self) {
        forward_kinematics(&self.model, &mut self.data, &self.q, None, None);
    }

    pub fn contact_frame_name(&self) -> &str {
        &self.model.frames[self.contact_frame].name
    }

    /// The state in a plain text form for `core/benches/pinocchio/bench`: stride's
    /// `q` (one angle per continuous joint), `v`, `a`, `q1`, one per line.
    pub fn state_text(&self) -> String {
        let line = |x: &DVector<f64>| x.iter().map(|v| format!("{v:.17e}")).collect::<Vec<_>>().join(" ");
        format!("{}\n{}\n{}\n{}\n", line(&self.q), line(&self.v), line(&self.a), line(&self.q1))
    }
}

pub type Case = (&'static str, fn(&mut Bench));

/// Every case, in table order. Each runs one algorithm exactly as a
/// controller would call it (pinocchio's counterpart in brackets).
pub const CASES: &[Case] = &[
    // forwardKinematics(q) + updateFramePlacements
    ("fk+frames", |b| {
        forward_kinematics(&b.model, &mut b.data, black_box(&b.q), None, None);
        update_frame_placements(&b.model, &mut b.data);
    }),
    // computeJointJacobians(q): our forward kinematics fills the world-frame
    // joint columns (data.J) as it goes.
    ("joint jacobians", |b| forward_kinematics(&b.model, &mut b.data, black_box(&b.q), None, None)),
    // getFrameJacobian(LOCAL_WORLD_ALIGNED) after the kinematics
    ("frame jacobian", |b| {
        frame_jacobian(&b.model, &b.data, black_box(b.contact_frame), ReferenceFrame::LocalWorldAligned, &mut b.jac)
    }),
    // crba(q): the upper triangle of M on both sides
    ("crba", |b| {
        black_box(crba_upper(&b.model, &mut b.data, black_box(&b.q)));
    }),
    // crba(q), then M's strictly lower triangle from the upper one
    ("crba, both triangles", |b| {
        black_box(crba(&b.model, &mut b.data, black_box(&b.q)));
    }),
    // rnea(q, v, a)
    ("rnea", |b| {
        black_box(rnea(&b.model, &mut b.data, black_box(&b.q), &b.v, &b.a));
    }),
    // nonLinearEffects(q, v)
    ("nle", |b| {
        black_box(nonlinear_effects(&b.model, &mut b.data, black_box(&b.q), &b.v));
    }),
    // computeGeneralizedGravity(q)
    ("gravity", |b| {
        black_box(generalized_gravity(&b.model, &mut b.data, black_box(&b.q)));
    }),
    // centerOfMass(q)
    ("com", |b| {
        black_box(center_of_mass(&b.model, &mut b.data, black_box(&b.q), None));
    }),
    // jacobianCenterOfMass(q) (also gives the CoM)
    ("com + J_com", |b| jacobian_center_of_mass(&b.model, &mut b.data, black_box(&b.q))),
    // ccrba(q, v)
    ("ccrba", |b| ccrba(&b.model, &mut b.data, black_box(&b.q), &b.v)),
    // dccrba(q, v): A_G and dA_G; we give A_G and dA_G v.
    ("dccrba", |b| {
        ccrba(&b.model, &mut b.data, black_box(&b.q), &b.v);
        black_box(centroidal_momentum_drift(&b.model, &mut b.data, &b.q, &b.v));
    }),
    // integrate(q, v)
    ("integrate", |b| integrate(&b.model, black_box(&b.q), &b.v, &mut b.out_q)),
    // difference(q, q1)
    ("difference", |b| difference(&b.model, black_box(&b.q), &b.q1, &mut b.out_v)),
];
