//! Small dense kernels on row-major slices, written to allocate nothing.
//!
//! Entry `(i, j)` of an `r × c` matrix is at `i * c + j`.
//!
//! Products at least [`FAER_MIN_WORK`] multiply–adds go to faer's
//! allocation-free `matmul` (views over the same slices, sequential); below
//! that, faer's fixed cost per call (≈ 100 ns) exceeds the work and plain
//! loops are faster (measured: BENCHMARKS.md, `backward_kernels`).
//!
//! The banded LU of the boundary-value method is in `banded`.

pub(crate) mod banded;

use faer::{Accum, MatMut, MatRef, Par};

/// Smallest number of rows of a Cholesky solve handed to faer.
pub(crate) const SOLVE_MIN_ROWS: usize = 16;

/// Smallest product (in multiply–adds) handed to faer.
pub(crate) const FAER_MIN_WORK: usize = 256;

/// `a = I` (n × n).
pub(crate) fn set_identity(a: &mut [f64], n: usize) {
    a.fill(0.0);
    for i in 0..n {
        a[i * n + i] = 1.0;
    }
}

/// `c = a b` with `a` r × k, `b` k × cc.
pub(crate) fn matmul(c: &mut [f64], a: &[f64], b: &[f64], r: usize, k: usize, cc: usize) {
    if r * k * cc >= FAER_MIN_WORK {
        faer::linalg::matmul::matmul(
            MatMut::from_row_major_slice_mut(&mut c[..r * cc], r, cc),
            Accum::Replace,
            MatRef::from_row_major_slice(&a[..r * k], r, k),
            MatRef::from_row_major_slice(&b[..k * cc], k, cc),
            1.0,
            Par::Seq,
        );
        return;
    }
    c[..r * cc].fill(0.0);
    for i in 0..r {
        let ci = &mut c[i * cc..(i + 1) * cc];
        for (&ail, bl) in a[i * k..(i + 1) * k].iter().zip(b.chunks_exact(cc)) {
            for (cv, bv) in ci.iter_mut().zip(bl) {
                *cv += ail * bv;
            }
        }
    }
}

/// `c += aᵀ b` with `a` k × r, `b` k × cc (so `c` is r × cc).
pub(crate) fn add_matmul_tn(c: &mut [f64], a: &[f64], b: &[f64], k: usize, r: usize, cc: usize) {
    if r * k * cc >= FAER_MIN_WORK {
        faer::linalg::matmul::matmul(
            MatMut::from_row_major_slice_mut(&mut c[..r * cc], r, cc),
            Accum::Add,
            MatRef::from_row_major_slice(&a[..k * r], k, r).transpose(),
            MatRef::from_row_major_slice(&b[..k * cc], k, cc),
            1.0,
            Par::Seq,
        );
        return;
    }
    for (al, bl) in a.chunks_exact(r).zip(b.chunks_exact(cc)).take(k) {
        for (&ali, ci) in al.iter().zip(c.chunks_exact_mut(cc)) {
            for (cv, bv) in ci.iter_mut().zip(bl) {
                *cv += ali * bv;
            }
        }
    }
}

/// `y += aᵀ x` with `a` r × c (so `y` has length c).
pub(crate) fn add_matvec_t(y: &mut [f64], a: &[f64], x: &[f64], r: usize, c: usize) {
    for i in 0..r {
        let xi = x[i];
        if xi != 0.0 {
            for (yv, av) in y.iter_mut().zip(&a[i * c..(i + 1) * c]) {
                *yv += av * xi;
            }
        }
    }
}

/// `y += a x` with `a` r × c.
pub(crate) fn add_matvec(y: &mut [f64], a: &[f64], x: &[f64], r: usize, c: usize) {
    for i in 0..r {
        y[i] += dot(&a[i * c..(i + 1) * c], x);
    }
}

/// Whether every entry is finite, as a branch-free reduction that the
/// compiler vectorises (`x · 0` is 0 for finite `x`, NaN for NaN and ±∞).
pub(crate) fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for i in 0..8 {
            acc[i] += c[i] * 0.0;
        }
    }
    for (i, x) in rest.iter().enumerate() {
        acc[i] += x * 0.0;
    }
    acc.iter().sum::<f64>() == 0.0
}

/// Replaces a square row-major matrix by its symmetric part.
pub(crate) fn symmetrize(a: &mut [f64], n: usize) {
    for i in 0..n {
        for j in i + 1..n {
            let s = 0.5 * (a[i * n + j] + a[j * n + i]);
            a[i * n + j] = s;
            a[j * n + i] = s;
        }
    }
}

/// Dot product.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// In-place Cholesky factorization `a = L Lᵀ` of a symmetric n × n matrix;
/// `L` is left in the lower triangle (the upper triangle is not read).
/// On a non-positive pivot returns its index.
pub(crate) fn cholesky(a: &mut [f64], n: usize) -> Result<(), usize> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for l in 0..j {
            d -= a[j * n + l] * a[j * n + l];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(j);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for l in 0..j {
                s -= a[i * n + l] * a[j * n + l];
            }
            a[i * n + j] = s / d;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ y = b` in place, `L` from [`cholesky`].
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    cholesky_solve_rows(l, n, &mut b[..n], 1);
}

/// Solves `L Lᵀ X = B` in place for `B` of `m` rows and `ncols` columns
/// (row-major), `L` from [`cholesky`]: from [`SOLVE_MIN_ROWS`] rows up with
/// faer's blocked triangular solves (allocation-free), below that with row
/// operations, which vectorise.
pub(crate) fn cholesky_solve_rows(l: &[f64], m: usize, b: &mut [f64], ncols: usize) {
    if m >= SOLVE_MIN_ROWS {
        use faer::linalg::triangular_solve as ts;
        let lower = MatRef::from_row_major_slice(&l[..m * m], m, m);
        let mut rhs = MatMut::from_row_major_slice_mut(&mut b[..m * ncols], m, ncols);
        ts::solve_lower_triangular_in_place(lower, rhs.as_mut(), Par::Seq);
        ts::solve_upper_triangular_in_place(lower.transpose(), rhs, Par::Seq);
        return;
    }
    for i in 0..m {
        let (done, rest) = b.split_at_mut(i * ncols);
        let row = &mut rest[..ncols];
        for j in 0..i {
            let f = l[i * m + j];
            if f != 0.0 {
                for (r, d) in row.iter_mut().zip(&done[j * ncols..(j + 1) * ncols]) {
                    *r -= f * d;
                }
            }
        }
        let d = 1.0 / l[i * m + i];
        row.iter_mut().for_each(|r| *r *= d);
    }
    for i in (0..m).rev() {
        let (head, done) = b.split_at_mut((i + 1) * ncols);
        let row = &mut head[i * ncols..];
        for j in i + 1..m {
            let f = l[j * m + i];
            if f != 0.0 {
                let dj = &done[(j - i - 1) * ncols..(j - i) * ncols];
                for (r, d) in row.iter_mut().zip(dj) {
                    *r -= f * d;
                }
            }
        }
        let d = 1.0 / l[i * m + i];
        row.iter_mut().for_each(|r| *r *= d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_spd_system_and_reports_pivot() {
        let a = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let mut l = a;
        cholesky(&mut l, 3).unwrap();
        let x = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        add_matvec(&mut b, &a, &x, 3, 3);
        cholesky_solve(&l, 3, &mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        // several right-hand sides as rows: the same as column by column
        let mut rows = [0.0; 6]; // X is 3 × 2
        let x2 = [[1.0, 0.5], [-2.0, 1.5], [0.5, -1.0]];
        for i in 0..3 {
            for c in 0..2 {
                rows[i * 2 + c] = (0..3).map(|j| a[i * 3 + j] * x2[j][c]).sum();
            }
        }
        cholesky_solve_rows(&l, 3, &mut rows, 2);
        for i in 0..3 {
            for c in 0..2 {
                assert!((rows[i * 2 + c] - x2[i][c]).abs() < 1e-14);
            }
        }
        let mut bad = [1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky(&mut bad, 2), Err(1));
        let mut v = vec![1e300; 19];
        assert!(all_finite(&v));
        for (i, bad) in [(3, f64::NAN), (18, f64::INFINITY), (8, f64::NEG_INFINITY)] {
            let keep = v[i];
            v[i] = bad;
            assert!(!all_finite(&v), "{i}");
            v[i] = keep;
        }
    }

    #[test]
    fn products_agree() {
        // a: 2x3, b: 3x2
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.5, -1.0, 2.0, 0.0, 1.0];
        let mut c = [0.0; 4];
        matmul(&mut c, &a, &b, 2, 3, 2);
        assert_eq!(c, [-1.0, 7.5, -1.0, 18.0]);
        // aᵀ (3x2) times a 2x1 vector
        let mut y = [0.0; 3];
        add_matvec_t(&mut y, &a, &[1.0, -1.0], 2, 3);
        assert_eq!(y, [-3.0, -3.0, -3.0]);
        // aᵀ a via add_matmul_tn equals explicit
        let mut ata = [0.0; 9];
        add_matmul_tn(&mut ata, &a, &a, 2, 3, 3);
        assert_eq!(ata[1], 1.0 * 2.0 + 4.0 * 5.0);
    }
}
