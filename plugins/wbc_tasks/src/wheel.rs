//! Task kinds of rolling wheels, for any robot whose `robot.toml` declares
//! `kind = "wheel"` contacts: the rolling contact's constraint rows and the
//! drive (the axle's speed over the ground).
//!
//! A wheel's contact frame (`Contact::point`) has `t = normalize(a × n)` (the
//! rolling direction, a the wheel's axis in the world, n the ground normal),
//! `s = n × t` (lateral) and n. As the axis turns (`ȧ = ω × a`, ω the
//! wheel's angular velocity; the spin about a does not move it), so do t and
//! s: `ṫ = (ṫ_u − t (t·ṫ_u)) / |t_u|` with `t_u = a × n`, `ṫ_u = ȧ × n`.

use nalgebra::{Matrix3, Matrix6xX, Vector3};
use serde::Deserialize;
use stride_core::algorithms::{ReferenceFrame, frame_classical_acceleration, frame_jacobian};
use stride_core::config::ConfigError;
use stride_core::control::{FrameAccess, Params, Slot, Slots, StageError, Task, TaskOutput, TaskPlugin, TickContext};
use stride_core::model::{Data, Model};
use stride_core::robot::{Contact, ContactGeometry, Robot};

use crate::tasks::{add_feedback, any_in_stance, check_gains, contact_index};

/// The wheels a task selects: the named contacts, each a wheel, or by
/// default every wheel contact of the robot.
fn wheels(robot: &Robot, params: &Params, names: &Option<Vec<String>>) -> Result<Vec<usize>, ConfigError> {
    let is_wheel = |k: usize| matches!(robot.contacts[k].geometry, ContactGeometry::Wheel { .. });
    let picked = match names {
        None => (0..robot.contacts.len()).filter(|&k| is_wheel(k)).collect(),
        Some(names) => {
            let mut out = Vec::with_capacity(names.len());
            for (i, n) in names.iter().enumerate() {
                let k = contact_index(robot, params, "contacts", n)?;
                if !is_wheel(k) {
                    return Err(params.error(
                        &format!("{}.contacts[{i}]", params.key),
                        format!("contact '{n}' is not a wheel (robot.toml kind = \"wheel\")"),
                    ));
                }
                out.push(k);
            }
            out
        }
    };
    if picked.is_empty() {
        return Err(params.error(
            &format!("{}.contacts", params.key),
            format!("no wheel contacts selected (robot '{}' has none, or the list is empty)", robot.name),
        ));
    }
    Ok(picked)
}

/// Rate of change `Ṙ = [ṫ, ṡ, 0]` of a wheel's contact frame `R = [t, s, n]`
/// (module docs). Needs FK at (q, v).
fn contact_frame_rate(model: &Model, data: &Data, contact: &Contact, r: &Matrix3<f64>) -> Matrix3<f64> {
    let Some(a) = contact.wheel_axis(model, data) else {
        return Matrix3::zeros();
    };
    let w = data.ov[model.frames[contact.frame].parent_joint].angular;
    let n = Vector3::z();
    let t_u = a.cross(&n);
    let norm = t_u.norm();
    if norm < 1e-9 {
        return Matrix3::zeros();
    }
    let t = r.column(0).into_owned();
    let t_u_dot = w.cross(&a).cross(&n);
    let t_dot = (t_u_dot - t * t.dot(&t_u_dot)) / norm;
    Matrix3::from_columns(&[t_dot, n.cross(&t_dot), Vector3::zeros()])
}

// ---------------------------------------------------------------- rolling_contact

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RollingContactParams {
    /// Wheel contact names; default: every wheel contact.
    #[serde(default)]
    contacts: Option<Vec<String>>,
    #[serde(default)]
    kp: f64,
    #[serde(default)]
    kd: f64,
}

/// The rolling contact's constraint rows, per wheel in stance, in its
/// contact frame: `tᵀ v_p = 0` (rolling along the heading, no longitudinal
/// slip), `sᵀ v_p = 0` (no lateral slip: the non-holonomic row) and
/// `nᵀ v_p = 0` (the normal row), with `v_p = J_c v` the velocity of the
/// body point at the contact (which includes the wheel's spin: rolling
/// moves the axle by r·θ̇ while `v_p` stays 0). Rows `Rᵀ J_c`, drift
/// `Rᵀ J̇_c v + Ṙᵀ J_c v` (J̇_c v from `Contact::jdot_v`, d/dt of the moving
/// contact point's Jacobian, without the rim's centripetal term). All three
/// are held at velocity and acceleration level: the contact's x, y position
/// is never pinned, only its slip is zero. Rows of wheels not in stance are
/// zero; the task is inactive when none is in stance.
///
/// TOML: `contacts = [names]` (default every wheel), `kp = 0`, `kd = 0`.
pub struct RollingContactTask {
    contacts: Vec<usize>,
    kp: f64,
    kd: f64,
}

impl TaskPlugin for RollingContactTask {
    const NAME: &'static str = "rolling_contact";
    /// The plan's stance flags.
    const READS: Slots = Slots::of(&[Slot::Plan]);
    fn create(params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        let p: RollingContactParams = params.parse()?;
        check_gains(params, p.kp, p.kd)?;
        Ok(RollingContactTask { contacts: wheels(robot, params, &p.contacts)?, kp: p.kp, kd: p.kd })
    }
}

impl Task for RollingContactTask {
    fn dim(&self) -> usize {
        3 * self.contacts.len()
    }
    fn active(&self, _ctx: &TickContext, frame: &FrameAccess) -> Result<bool, StageError> {
        any_in_stance(frame, &self.contacts)
    }
    fn update(&mut self, ctx: &TickContext, frame: &FrameAccess, out: &mut TaskOutput) -> Result<(), StageError> {
        let dy = ctx.dynamics;
        let plan = frame.plan.read()?;
        let nv = out.jacobian.ncols();
        for (s, &k) in self.contacts.iter().enumerate() {
            let r0 = 3 * s;
            out.error.fixed_rows_mut::<3>(r0).fill(0.0);
            out.velocity.fixed_rows_mut::<3>(r0).fill(0.0);
            out.acceleration.fixed_rows_mut::<3>(r0).fill(0.0);
            if !plan.contacts.get(k).is_some_and(|c| c.stance) {
                out.jacobian.view_mut((r0, 0), (3, nv)).fill(0.0);
                out.drift.fixed_rows_mut::<3>(r0).fill(0.0);
                continue;
            }
            let r = dy.contact_points[k].rotation;
            let r_dot = contact_frame_rate(&ctx.robot.model, &dy.data, &ctx.robot.contacts[k], &r);
            let jc = dy.contact_jacobians[k].fixed_rows::<3>(0);
            let mut rows = out.jacobian.view_mut((r0, 0), (3, nv));
            rows.gemm_tr(1.0, &r, &jc, 0.0);
            let mut vp = Vector3::zeros();
            vp.gemv(1.0, &jc, ctx.v, 0.0);
            let drift = r.transpose() * dy.contact_drifts[k].linear + r_dot.transpose() * vp;
            out.drift.fixed_rows_mut::<3>(r0).copy_from(&drift);
        }
        add_feedback(out, ctx.v, self.kp, self.kd);
        Ok(())
    }
}

// ---------------------------------------------------------------- wheel_drive

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WheelDriveParams {
    /// Wheel contact names; default: every wheel contact.
    #[serde(default)]
    contacts: Option<Vec<String>>,
    #[serde(default)]
    kd: f64,
}

/// The drive: per wheel, the axle's speed over the ground along the
/// rolling direction, `x = tᵀ v_c` (v_c the velocity of the wheel frame's
/// origin, the axle centre), to the plan's `rolling_velocity` and
/// `rolling_acceleration` of that contact. Rows `tᵀ J_c,centre`, drift
/// `tᵀ a_c + ṫᵀ v_c` (a_c the centre's classical acceleration at q̈ = 0).
/// With the rolling contact above it in the stack, the drive is the wheels'
/// spin; the yaw rate (the wheels' speed difference) is the base
/// orientation's, when that task ranks above this one.
///
/// TOML: `contacts = [names]` (default every wheel), `kd = 0` (feedback on
/// the speed error: `ẍ += kd (ẋ_d − ẋ)`).
pub struct WheelDriveTask {
    contacts: Vec<usize>,
    kd: f64,
    /// Wheel-centre Jacobian (6 × nv, world axes), scratch.
    jac: Matrix6xX<f64>,
}

impl TaskPlugin for WheelDriveTask {
    const NAME: &'static str = "wheel_drive";
    /// The plan's rolling velocity and acceleration per contact.
    const READS: Slots = Slots::of(&[Slot::Plan]);
    fn create(params: &Params, robot: &Robot) -> Result<Self, ConfigError> {
        let p: WheelDriveParams = params.parse()?;
        check_gains(params, 0.0, p.kd)?;
        Ok(WheelDriveTask {
            contacts: wheels(robot, params, &p.contacts)?,
            kd: p.kd,
            jac: Matrix6xX::zeros(robot.model.nv),
        })
    }
}

impl Task for WheelDriveTask {
    fn dim(&self) -> usize {
        self.contacts.len()
    }
    fn update(&mut self, ctx: &TickContext, frame: &FrameAccess, out: &mut TaskOutput) -> Result<(), StageError> {
        let dy = ctx.dynamics;
        let model = &ctx.robot.model;
        let plan = frame.plan.read()?;
        for (row, &k) in self.contacts.iter().enumerate() {
            let contact = &ctx.robot.contacts[k];
            let r = dy.contact_points[k].rotation;
            let t = r.column(0).into_owned();
            let t_dot = contact_frame_rate(model, &dy.data, contact, &r).column(0).into_owned();
            frame_jacobian(model, &dy.data, contact.frame, ReferenceFrame::LocalWorldAligned, &mut self.jac);
            let mut vc = Vector3::zeros();
            vc.gemv(1.0, &self.jac.fixed_rows::<3>(0), ctx.v, 0.0);
            for c in 0..out.jacobian.ncols() {
                out.jacobian[(row, c)] = t.x * self.jac[(0, c)] + t.y * self.jac[(1, c)] + t.z * self.jac[(2, c)];
            }
            let ac = frame_classical_acceleration(model, &dy.data, contact.frame, ReferenceFrame::LocalWorldAligned);
            out.drift[row] = t.dot(&ac.linear) + t_dot.dot(&vc);
            out.error[row] = 0.0;
            let cp = plan.contacts.get(k).ok_or_else(|| StageError::new("wheel_drive: contact plan missing"))?;
            out.velocity[row] = cp.rolling_velocity;
            out.acceleration[row] = cp.rolling_acceleration;
        }
        add_feedback(out, ctx.v, 0.0, self.kd);
        Ok(())
    }
}
