//! Small dense linear algebra that never allocates (for `process`/`update`).

use nalgebra::DMatrix;

/// In-place Cholesky `A = L Lᵀ` of the leading `n × n` block of `a` (lower
/// triangle written, upper left untouched). Returns `false` if a pivot is not
/// positive and finite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>, n: usize) -> bool {
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !d.is_finite() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place (`x` holds `b` on entry), `L` from [`cholesky_in_place`].
pub fn cholesky_solve(l: &DMatrix<f64>, n: usize, x: &mut [f64]) {
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[(i, k)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[(k, i)] * x[k];
        }
        x[i] = s / l[(i, i)];
    }
}

/// Symmetric eigen-decomposition of the leading `n × n` block of `a` by cyclic
/// Jacobi rotations, in place: on return the diagonal of `a` holds the
/// eigenvalues and the columns of `v` (≥ n × n) the eigenvectors. Returns
/// `false` if it did not converge or met a non-finite entry.
pub fn jacobi_eigen(a: &mut DMatrix<f64>, v: &mut DMatrix<f64>, n: usize) -> bool {
    for i in 0..n {
        for j in 0..n {
            v[(i, j)] = if i == j { 1.0 } else { 0.0 };
        }
    }
    let mut scale = 0.0;
    for i in 0..n {
        for j in 0..n {
            scale += a[(i, j)] * a[(i, j)];
        }
    }
    if !scale.is_finite() {
        return false;
    }
    for _sweep in 0..60 {
        let mut off = 0.0;
        for p in 0..n {
            for q in p + 1..n {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off <= 1e-30 * scale || off == 0.0 {
            return true;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[(p, k)], a[(q, k)]);
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[(k, p)], v[(k, q)]);
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    false
}

/// Truncated, damped inverse of a symmetric PSD `n × n` matrix `A = J Jᵀ`
/// (for the pseudo-inverse `J† = Jᵀ A⁺`): with `A = V diag(λ) Vᵀ`,
/// `A⁺ = V diag(w) Vᵀ`, `w_i = 1 / (λ_i + damping²)` if `λ_i > threshold²`
/// (a singular value of J above `threshold`), else 0. `a` is destroyed, `v`
/// is scratch, `out` receives `A⁺`. Returns the rank kept, or `None` if the
/// decomposition failed.
pub fn sym_pinv(
    a: &mut DMatrix<f64>,
    v: &mut DMatrix<f64>,
    out: &mut DMatrix<f64>,
    n: usize,
    threshold: f64,
    damping: f64,
) -> Option<usize> {
    if !jacobi_eigen(a, v, n) {
        return None;
    }
    let (t2, l2) = (threshold * threshold, damping * damping);
    let mut rank = 0;
    for i in 0..n {
        for j in 0..n {
            out[(i, j)] = 0.0;
        }
    }
    for k in 0..n {
        let lam = a[(k, k)];
        if lam.is_nan() || lam <= t2 {
            continue;
        }
        rank += 1;
        let w = 1.0 / (lam + l2);
        for i in 0..n {
            let vi = v[(i, k)] * w;
            for j in 0..n {
                out[(i, j)] += vi * v[(j, k)];
            }
        }
    }
    Some(rank)
}

/// `out = α a b + β out`, plain loops: nalgebra's dynamic `gemm` goes through
/// `matrixmultiply`, which allocates packing buffers above small sizes.
pub fn gemm_into(out: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert!(b.nrows() == k && out.nrows() == m && out.ncols() == n);
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for l in 0..k {
                s += a[(i, l)] * b[(l, j)];
            }
            out[(i, j)] = if beta == 0.0 { alpha * s } else { alpha * s + beta * out[(i, j)] };
        }
    }
}

/// Whether every entry is finite.
pub fn all_finite(s: &[f64]) -> bool {
    s.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a.clone();
        assert!(cholesky_in_place(&mut l, 3));
        let mut x = [1.0, 2.0, 3.0];
        cholesky_solve(&l, 3, &mut x);
        let r = &a * nalgebra::DVector::from_row_slice(&x);
        assert!((r - nalgebra::DVector::from_row_slice(&[1.0, 2.0, 3.0])).norm() < 1e-12);
        let mut bad = DMatrix::from_element(2, 2, f64::NAN);
        assert!(!cholesky_in_place(&mut bad, 2));
    }

    #[test]
    fn jacobi_and_pinv() {
        let j = DMatrix::from_row_slice(3, 4, &[1.0, 2.0, 0.0, 1.0, 0.5, -1.0, 3.0, 0.0, 1.5, 1.0, 3.0, 1.0]); // row 3 = row 1 + row 2
        let a0 = &j * j.transpose();
        let (mut a, mut v, mut p) = (a0.clone(), DMatrix::zeros(3, 3), DMatrix::zeros(3, 3));
        let rank = sym_pinv(&mut a, &mut v, &mut p, 3, 1e-6, 0.0).unwrap();
        assert_eq!(rank, 2);
        let jp = j.transpose() * &p;
        assert!((&j * &jp * &j - &j).norm() < 1e-10);
        assert!((&jp * &j * &jp - &jp).norm() < 1e-10);
        let (mut a, mut v) = (a0.clone(), DMatrix::zeros(3, 3));
        assert!(jacobi_eigen(&mut a, &mut v, 3));
        let d = DMatrix::from_diagonal(&a.diagonal());
        assert!((&v * d * v.transpose() - &a0).norm() < 1e-10);
    }
}
