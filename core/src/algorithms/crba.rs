//! Composite rigid body algorithm: the joint-space mass matrix, in joint
//! frames (Featherstone *RBDA* Table 6.2; pinocchio's `crba` with its default
//! `Convention::LOCAL`).

use super::kinematics::joint_placement;
use crate::model::{Data, JointKind, Model};
use crate::spatial::{Force, Inertia, SpatialInertia};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Joint-space mass matrix `M(q)` into `data.mass_matrix`, both triangles:
/// [`crba_upper`] with every entry also written to its mirror image.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DMatrix<f64> {
    mass_matrix::<true>(model, data, q);
    &data.mass_matrix
}

/// The upper triangle (row ≤ column) of the joint-space mass matrix `M(q)`
/// into `data.mass_matrix`, as pinocchio's `crba` computes it; the strictly
/// lower triangle is not written. `M_{jk} = S_jᵀ I^c_i S_k` for every column
/// j of a joint that supports joint i and every column k of joint i, whose
/// composite inertia is `I^c_i` (Featherstone *RBDA* eq. 6.14).
///
/// Writes no placements (neither `data.li_m_i` nor `data.o_m_i`): call
/// [`forward_kinematics`](crate::algorithms::forward_kinematics) for those.
pub fn crba_upper<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> &'d DMatrix<f64> {
    mass_matrix::<false>(model, data, q);
    &data.mass_matrix
}

/// The pass behind [`crba`] (`SYMMETRIC`) and [`crba_upper`], in joint
/// frames (Featherstone *RBDA* Table 6.2): joints are visited leaves first;
/// at joint i, `data.ycrb[i]` is its composite inertia `I^c_i` and the
/// columns `F_k = I^c_{j(k)} S_k` of its subtree (`data.ycrb_columns`,
/// contiguous in depth-first order) are all in frame i, so row `S_iᵀ F_k`
/// is a dot product with the joint's constant local axis (a copy for a
/// free-flyer, whose `S` is the identity: its diagonal block is `I^c_i`
/// itself). Then `I^c_λ(i) += X_i I^c_i` and `F_k ← X_i F_k` move the
/// composite and the columns to the parent's frame, `X_i` = `li_m_i`, whose
/// rotation is a plane rotation for a joint with a
/// [`principal_axis`](crate::model::Joint::principal_axis). No world
/// placement or world inertia is needed. Entries between joints on
/// different branches stay zero.
fn mass_matrix<const SYMMETRIC: bool>(model: &Model, data: &mut Data, q: &DVector<f64>) {
    let q = q.as_slice();
    for i in 1..model.njoints() {
        data.ycrb[i] = about_origin(&model.inertias[i]);
    }
    let nv = model.nv;
    let m = data.mass_matrix.as_mut_slice(); // column-major: (row r, column c) at c * nv + r
    for i in (1..model.njoints()).rev() {
        let joint = &model.joints[i];
        let start = joint.idx_v;
        let end = model.joints.get(model.subtree_end[i]).map_or(nv, |next| next.idx_v);
        let ycrb = data.ycrb[i];
        let columns = &mut data.ycrb_columns[start..end];
        let mut row = |k: usize, x: f64| {
            m[k * nv + start] = x;
            if SYMMETRIC {
                m[start * nv + k] = x;
            }
        };
        match joint.kind {
            JointKind::Universe => {}
            JointKind::FreeFlyer => {
                debug_assert_eq!(joint.parent, 0, "a free-flyer is the root joint");
                let block = ycrb.matrix();
                for c in 0..6 {
                    for r in 0..=c {
                        m[(start + c) * nv + start + r] = block[(r, c)];
                        if SYMMETRIC {
                            m[(start + r) * nv + start + c] = block[(r, c)];
                        }
                    }
                }
                for (k, f) in (start..end).zip(columns.iter()).skip(6) {
                    let f = f.to_vector6();
                    m[k * nv + start..k * nv + start + 6].copy_from_slice(f.as_slice());
                    if SYMMETRIC {
                        for (r, x) in f.iter().enumerate() {
                            m[(start + r) * nv + k] = *x;
                        }
                    }
                }
            }
            JointKind::Revolute | JointKind::RevoluteUnbounded => {
                // S = [0; a]: I^c S = [a × h; I_O a], Sᵀ F = a · n.
                let a = &joint.axis;
                columns[0] = Force { linear: a.cross(&ycrb.moment), angular: ycrb.rotational * a };
                for (k, f) in (start..end).zip(columns.iter()) {
                    row(k, a.dot(&f.angular));
                }
            }
            JointKind::Prismatic => {
                // S = [a; 0]: I^c S = [m a; h × a], Sᵀ F = a · f.
                let a = &joint.axis;
                columns[0] = Force { linear: a * ycrb.mass, angular: ycrb.moment.cross(a) };
                for (k, f) in (start..end).zip(columns.iter()) {
                    row(k, a.dot(&f.linear));
                }
            }
        }
        if joint.parent > 0 {
            let parent = &mut data.ycrb[joint.parent];
            let q = &q[joint.idx_q..];
            let p = &joint.placement.translation;
            match joint.principal_axis {
                Some((k, sign)) => {
                    let (s, c) = (sign * q[0]).sin_cos();
                    match k {
                        0 => to_parent(&PlaneRotation::<0> { c, s }, p, &ycrb, parent, columns),
                        1 => to_parent(&PlaneRotation::<1> { c, s }, p, &ycrb, parent, columns),
                        _ => to_parent(&PlaneRotation::<2> { c, s }, p, &ycrb, parent, columns),
                    }
                }
                None => {
                    let x = joint_placement(joint, q);
                    to_parent(&x.rotation, &x.translation, &ycrb, parent, columns);
                }
            }
        }
    }
}

/// The rotation `R` of a joint frame in its parent's.
trait Rotation {
    /// `R v`.
    fn rotate(&self, v: &Vector3<f64>) -> Vector3<f64>;
    /// `R S Rᵀ` for a symmetric `S` (read from its upper triangle).
    fn congruence(&self, s: &Matrix3<f64>) -> Matrix3<f64>;
}

impl Rotation for Matrix3<f64> {
    #[inline]
    fn rotate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self * v
    }

    /// `A = R S`, then entry (i, j) from row i of A and row j of R: only the
    /// six distinct entries.
    #[inline]
    fn congruence(&self, o: &Matrix3<f64>) -> Matrix3<f64> {
        let rows = [self.row(0), self.row(1), self.row(2)];
        let a = rows.map(|ri| {
            [
                ri[0] * o.m11 + ri[1] * o.m12 + ri[2] * o.m13,
                ri[0] * o.m12 + ri[1] * o.m22 + ri[2] * o.m23,
                ri[0] * o.m13 + ri[1] * o.m23 + ri[2] * o.m33,
            ]
        });
        let e = |i: usize, j: usize| a[i][0] * rows[j][0] + a[i][1] * rows[j][1] + a[i][2] * rows[j][2];
        let (xy, xz, yz) = (e(0, 1), e(0, 2), e(1, 2));
        Matrix3::new(e(0, 0), xy, xz, xy, e(1, 1), yz, xz, yz, e(2, 2))
    }
}

/// The rotation by an angle with cosine `c` and sine `s` about `e_K`: with
/// `(i, j, K)` a cyclic order, `e_i ↦ c e_i + s e_j`, `e_j ↦ −s e_i + c e_j`.
/// `K` is a constant so that the indices are.
struct PlaneRotation<const K: usize> {
    c: f64,
    s: f64,
}

impl<const K: usize> Rotation for PlaneRotation<K> {
    #[inline]
    fn rotate(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let (i, j) = ((K + 1) % 3, (K + 2) % 3);
        let mut out = *v;
        out[i] = self.c * v[i] - self.s * v[j];
        out[j] = self.s * v[i] + self.c * v[j];
        out
    }

    /// Row and column k turn in the (i, j) plane; the (i, j) block is
    /// `Q B Qᵀ` for the 2 × 2 rotation `Q`.
    #[inline]
    fn congruence(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        let (k, c, s) = (K, self.c, self.s);
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (cc, ss, cs) = (c * c, s * s, c * s);
        let (sii, sjj, sij, ski, skj) = (m[(i, i)], m[(j, j)], m[(i, j)], m[(k, i)], m[(k, j)]);
        let mut out = Matrix3::zeros();
        out[(k, k)] = m[(k, k)];
        let (ki, kj) = (c * ski - s * skj, s * ski + c * skj);
        let tsij = 2.0 * cs * sij;
        let ij = cs * (sii - sjj) + (cc - ss) * sij;
        out[(k, i)] = ki;
        out[(i, k)] = ki;
        out[(k, j)] = kj;
        out[(j, k)] = kj;
        out[(i, i)] = cc * sii - tsij + ss * sjj;
        out[(j, j)] = ss * sii + tsij + cc * sjj;
        out[(i, j)] = ij;
        out[(j, i)] = ij;
        out
    }
}

/// Moves joint i's composite inertia and its subtree's momentum columns from
/// its frame to its parent's (`I^c_λ(i) += X_i I^c_i`, `F_k ← X_i F_k`,
/// Featherstone *RBDA* Table 6.2), for `X_i = (r, p)`.
#[inline]
fn to_parent<R: Rotation>(
    r: &R,
    p: &Vector3<f64>,
    ycrb: &SpatialInertia,
    parent: &mut SpatialInertia,
    columns: &mut [Force],
) {
    *parent += act_inertia(r, p, ycrb);
    for f in columns {
        *f = act_force(r, p, f);
    }
}

/// A body's inertia about its own frame's origin: `h = m c`,
/// `I_O = I_c + m (|c|² 1 − c cᵀ)` (parallel axes, Featherstone eq. 2.63).
#[inline]
fn about_origin(body: &Inertia) -> SpatialInertia {
    let c = &body.lever;
    let h = c * body.mass;
    let d = h.dot(c);
    let i = &body.inertia;
    let (xy, xz, yz) = (i.m12 - h.x * c.y, i.m13 - h.x * c.z, i.m23 - h.y * c.z);
    let rotational =
        Matrix3::new(i.m11 + d - h.x * c.x, xy, xz, xy, i.m22 + d - h.y * c.y, yz, xz, yz, i.m33 + d - h.z * c.z);
    SpatialInertia { mass: body.mass, moment: h, rotational }
}

/// A spatial inertia given in a child frame (about its origin) expressed in
/// the parent frame, about the parent's origin, for `(r, p)` mapping child to
/// parent coordinates (`X* I X⁻¹`, Featherstone eq. 2.66): with `g = R h`,
/// `h' = g + m p` and
/// `I' = R I_O Rᵀ + (2 g·p + m|p|²) 1 − p h'ᵀ − g pᵀ`
/// (from `−[R x + p]×²` integrated over the body). Only the six distinct
/// entries of the symmetric `I'` are computed.
#[inline]
fn act_inertia<R: Rotation>(r: &R, p: &Vector3<f64>, y: &SpatialInertia) -> SpatialInertia {
    let g = r.rotate(&y.moment);
    let h = g + p * y.mass;
    let d = 2.0 * g.dot(p) + y.mass * p.norm_squared();
    let o = r.congruence(&y.rotational);
    // Entry (i, j) of I' without the diagonal d.
    let e = |i: usize, j: usize| o[(i, j)] - p[i] * h[j] - g[i] * p[j];
    let (xy, xz, yz) = (e(0, 1), e(0, 2), e(1, 2));
    let rotational = Matrix3::new(e(0, 0) + d, xy, xz, xy, e(1, 1) + d, yz, xz, yz, e(2, 2) + d);
    SpatialInertia { mass: y.mass, moment: h, rotational }
}

/// A force given in a child frame (about its origin) in the parent frame,
/// about the parent's origin, for `(r, p)` mapping child to parent
/// coordinates: `[R f; R n + p × R f]` (Featherstone eq. 2.25).
#[inline]
fn act_force<R: Rotation>(r: &R, p: &Vector3<f64>, f: &Force) -> Force {
    let linear = r.rotate(&f.linear);
    Force { linear, angular: r.rotate(&f.angular) + p.cross(&linear) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::forward_kinematics;
    use crate::spatial::{Motion, Se3};

    fn humanoid() -> (Model, DVector<f64>) {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/wheel_legged_humanoid");
        let model = crate::robot::Robot::load(&dir).unwrap().model;
        let q = DVector::from_fn(model.nq, |k, _| if (3..7).contains(&k) { 0.5 } else { 0.3 - 0.11 * k as f64 });
        (model, q)
    }

    #[test]
    fn upper_triangle_is_crba_s() {
        let (model, q) = humanoid();
        let mut data = Data::new(&model);
        let full = crba(&model, &mut data, &q).clone();
        assert!((&full - full.transpose()).amax() == 0.0, "crba: both triangles, mirrored exactly");
        let mut data = Data::new(&model);
        let upper = crba_upper(&model, &mut data, &q);
        assert_eq!(upper, &full.upper_triangle());
    }

    /// The joint-frame pass against the world-frame definition
    /// `M_jk = S_jᵀ I^c S_k`, with every body's inertia and every joint's
    /// motion column taken to the world by `o_m_i`.
    /// A chain off the base with a rotated placement, a skew axis, a
    /// negative principal axis and a prismatic joint: the general path.
    fn skew_chain() -> (Model, DVector<f64>) {
        let link = |name: &str, m: f64| {
            format!(
                r#"<link name="{name}"><inertial><origin xyz="0.02 -0.03 0.1" rpy="0.1 0.2 0.3"/><mass value="{m}"/>
                <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.003" izz="0.025"/></inertial></link>"#
            )
        };
        let joint = |name: &str, kind: &str, parent: &str, child: &str, rpy: &str, axis: &str| {
            format!(
                r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
                <origin xyz="0.1 0.05 -0.2" rpy="{rpy}"/><axis xyz="{axis}"/>
                <limit lower="-2" upper="2" effort="10" velocity="10"/></joint>"#
            )
        };
        let urdf = [
            "<robot name=\"skew\">".to_string(),
            link("base", 3.0),
            link("a", 1.0),
            link("b", 0.8),
            link("c", 0.5),
            link("d", 0.4),
            joint("ja", "revolute", "base", "a", "0.3 -0.2 0.5", "0 0 1"),
            joint("jb", "continuous", "a", "b", "0 0 0", "0.6 0 0.8"),
            joint("jc", "revolute", "b", "c", "0 0 0", "0 -1 0"),
            joint("jd", "prismatic", "c", "d", "0 0.4 0", "1 0 0"),
            "</robot>".to_string(),
        ]
        .concat();
        let model = crate::model::build_model_from_urdf_str(&urdf).unwrap();
        let principal: Vec<_> = model.joints.iter().map(|j| j.principal_axis).collect();
        assert_eq!(principal, [None, None, None, None, Some((1, -1.0)), None]);
        let q = DVector::from_fn(model.nq, |k, _| if (3..7).contains(&k) { 0.5 } else { 0.3 - 0.11 * k as f64 });
        (model, q)
    }

    #[test]
    fn matches_the_world_frame_sum() {
        world_frame_sum(humanoid());
        world_frame_sum(skew_chain());
    }

    fn world_frame_sum((model, q): (Model, DVector<f64>)) {
        let mut data = Data::new(&model);
        let m = crba(&model, &mut data, &q).clone();
        forward_kinematics(&model, &mut data, &q, None, None);
        let mut want = DMatrix::zeros(model.nv, model.nv);
        for i in 1..model.njoints() {
            let body = SpatialInertia::from_body(&model.inertias[i], &data.o_m_i[i]);
            // Every pair of columns that both move body i contributes S_jᵀ I_i S_k.
            for &a in &model.supports[i] {
                for &b in &model.supports[i] {
                    let (ja, jb) = (&model.joints[a], &model.joints[b]);
                    for j in ja.idx_v..ja.idx_v + ja.nv() {
                        for k in jb.idx_v..jb.idx_v + jb.nv() {
                            want[(j, k)] += data.joint_columns[j].dot(&body.act(&data.joint_columns[k]));
                        }
                    }
                }
            }
        }
        assert!((&m - &want).amax() < 1e-12 * want.amax(), "{}", (&m - &want).amax());
    }

    #[test]
    fn plane_rotation_is_the_rotation_matrix() {
        let s = Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25);
        let v = Vector3::new(0.2, -0.1, 0.4);
        let (sn, c) = 0.7f64.sin_cos();
        let check = |k: usize, plane: &dyn Rotation| {
            let r = crate::spatial::axis_angle(&Vector3::ith(k, 1.0), 0.7);
            assert!((plane.rotate(&v) - r.rotate(&v)).amax() < 1e-15);
            assert!((plane.congruence(&s) - r * s * r.transpose()).amax() < 1e-15);
        };
        check(0, &PlaneRotation::<0> { c, s: sn });
        check(1, &PlaneRotation::<1> { c, s: sn });
        check(2, &PlaneRotation::<2> { c, s: sn });
    }

    #[test]
    fn spatial_transforms_match_from_body() {
        let body = Inertia {
            mass: 1.7,
            lever: Vector3::new(0.1, -0.2, 0.05),
            inertia: Matrix3::new(0.3, 0.01, -0.02, 0.01, 0.2, 0.03, -0.02, 0.03, 0.25),
        };
        let x = Se3::new(crate::spatial::axis_angle(&Vector3::new(0.6, 0.0, 0.8), 0.9), Vector3::new(0.3, 0.4, -0.5));
        let y = act_inertia(&x.rotation, &x.translation, &about_origin(&body));
        let want = SpatialInertia::from_body(&body, &x);
        assert!((y.moment - want.moment).amax() < 1e-15 && (y.rotational - want.rotational).amax() < 1e-15);
        // X* (I v) = (X* I X⁻¹)(X v): momentum moves with the inertia.
        let v = Motion::new(Vector3::new(0.2, -0.1, 0.4), Vector3::new(-0.3, 0.5, 0.1));
        let xv =
            Motion::new(x.rotation * v.linear + x.translation.cross(&(x.rotation * v.angular)), x.rotation * v.angular);
        let (got, want) = (act_force(&x.rotation, &x.translation, &about_origin(&body).act(&v)), y.act(&xv));
        assert!((got.linear - want.linear).amax() < 1e-15 && (got.angular - want.angular).amax() < 1e-15);
    }
}
