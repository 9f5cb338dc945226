//! MuJoCo's free joint ↔ pinocchio's free flyer, operation for operation as
//! `bridges/mujoco/stride_mujoco/convention.py` does it (same formulas, same
//! order of floating-point operations), so both backends give the same bits.
//!
//! pinocchio: q = [x y z, qx qy qz qw], v = [v_lin (base frame), ω (base frame)]
//! MuJoCo:    qpos = [x y z, qw qx qy qz], qvel = [v_lin (world frame), ω (body frame)]

/// Rotates `v` by the unit quaternion (x y z w): t = 2 u×v; v' = v + w t + u×t (`_rotate`).
pub fn rotate(qx: f64, qy: f64, qz: f64, qw: f64, v: [f64; 3]) -> [f64; 3] {
    let [vx, vy, vz] = v;
    let (tx, ty, tz) = (2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx));
    [vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz), vz + qw * tz + (qx * ty - qy * tx)]
}

/// MuJoCo free joint (qpos 7, qvel 6) → pinocchio free flyer (q 7, v 6) (`free_mj_to_pin`).
///
/// q keeps MuJoCo's quaternion as stored (reordered, not normalised); the
/// velocity rotation uses the normalised quaternion.
pub fn free_mj_to_pin(qpos7: &[f64], qvel6: &[f64], q: &mut [f64], v: &mut [f64]) {
    let (mut w, mut x, mut y, mut z) = (qpos7[3], qpos7[4], qpos7[5], qpos7[6]);
    let n2 = w * w + x * x + y * y + z * z;
    if n2 > 0.0 && (n2 - 1.0).abs() > 1e-12 {
        // Python's `n2 ** 0.5` is C pow(n2, 0.5); powf is the same libm call.
        let n = n2.powf(0.5);
        (w, x, y, z) = (w / n, x / n, y / n, z / n);
    }
    q[..7].copy_from_slice(&[qpos7[0], qpos7[1], qpos7[2], qpos7[4], qpos7[5], qpos7[6], qpos7[3]]);
    let lin = rotate(-x, -y, -z, w, [qvel6[0], qvel6[1], qvel6[2]]);
    v[..6].copy_from_slice(&[lin[0], lin[1], lin[2], qvel6[3], qvel6[4], qvel6[5]]);
}

/// Rotation matrix (body → world) of a quaternion x y z w (`quat_xyzw_to_rot`).
pub fn quat_xyzw_to_rot(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    let n = x * x + y * y + z * z + w * w;
    let s = if n > 0.0 { 2.0 / n } else { 0.0 };
    [
        [1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)],
    ]
}

/// pinocchio free flyer (q 7, v 6) → MuJoCo free joint (qpos 7, qvel 6) (`free_pin_to_mj`).
pub fn free_pin_to_mj(q7: &[f64], v6: &[f64], qpos7: &mut [f64], qvel6: &mut [f64]) {
    let r = quat_xyzw_to_rot([q7[3], q7[4], q7[5], q7[6]]);
    qpos7[..7].copy_from_slice(&[q7[0], q7[1], q7[2], q7[6], q7[3], q7[4], q7[5]]);
    for i in 0..3 {
        // numpy's `r @ v` for 3×3: a dot product per row, summed left to right.
        qvel6[i] = r[i][0] * v6[0] + r[i][1] * v6[1] + r[i][2] * v6[2];
    }
    qvel6[3..6].copy_from_slice(&v6[3..6]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_frames() {
        // A rotation of 0.7 rad about a tilted axis, world linear velocity (1, -2, 0.5).
        let (s, c) = (0.35f64.sin(), 0.35f64.cos());
        let a: [f64; 3] = [0.3, -0.5, 0.81];
        let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let q7 = [0.1, 0.2, 0.9, s * a[0] / na, s * a[1] / na, s * a[2] / na, c];
        let v6 = [1.0, -2.0, 0.5, 0.3, 0.2, -0.1];
        let (mut qpos, mut qvel) = ([0.0; 7], [0.0; 6]);
        free_pin_to_mj(&q7, &v6, &mut qpos, &mut qvel);
        assert_eq!(qpos[3], q7[6]);
        let (mut q, mut v) = ([0.0; 7], [0.0; 6]);
        free_mj_to_pin(&qpos, &qvel, &mut q, &mut v);
        for i in 0..7 {
            assert!((q[i] - q7[i]).abs() < 1e-15);
        }
        for i in 0..6 {
            assert!((v[i] - v6[i]).abs() < 1e-14, "{i}: {} vs {}", v[i], v6[i]);
        }
        // R maps the base-frame velocity to the world: |v| is kept.
        let n = |x: &[f64]| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        assert!((n(&qvel[..3]) - n(&v6[..3])).abs() < 1e-14);
    }
}
