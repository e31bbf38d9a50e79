//! Central finite differences: the defaults behind every derivative method of
//! [`Dynamics`](crate::Dynamics), [`ContinuousDynamics`](crate::ContinuousDynamics)
//! and [`Cost`](crate::Cost). Scratch comes from a per-thread pool, so these
//! allocate nothing after their first call.

use crate::error::{outside_domain, ModelResult};
use crate::linalg;
use crate::problem::dynamics::Hessians;
use crate::scratch::with_scratch;

/// Relative step for first derivatives of a function: ε^(1/3).
const STEP_FIRST: f64 = 6.055_454_452_393_343e-6;
/// Relative step for second derivatives from function values: ε^(1/4).
const STEP_SECOND: f64 = 1.220_703_125e-4;

/// The corners of the four-point formula, `(±, ±)` in the order `++`,
/// `+−`, `−+`, `−−`.
const CORNERS: [(f64, f64); 4] = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];

/// Step for component value `v`: `rel · max(1, |v|)`, rounded so that
/// `v + h` and `v - h` are exactly `2h` apart.
fn step_for(v: f64, rel: f64) -> f64 {
    let h = rel * v.abs().max(1.0);
    (v + h) - v
}

/// Jacobians of a vector function `g(x, u)` with `n_out` outputs:
/// `jx = ∂g/∂x` (n_out × n) and `ju = ∂g/∂u` (n_out × m), row-major.
pub(crate) fn jacobians(
    n_out: usize,
    x: &[f64],
    u: &[f64],
    mut g: impl FnMut(&[f64], &[f64], &mut [f64]) -> ModelResult<()>,
    jx: &mut [f64],
    ju: &mut [f64],
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    with_scratch(n + m + 2 * n_out, |s| {
        let (z, s) = s.split_at_mut(n + m);
        let (fp, fm) = s.split_at_mut(n_out);
        z[..n].copy_from_slice(x);
        z[n..].copy_from_slice(u);
        for j in 0..n + m {
            let v = z[j];
            let mut h = 0.0;
            shrinking(|scale| {
                h = step_for(v, STEP_FIRST * scale);
                z[j] = v + h;
                let plus = probe(&mut g, z, n, fp)?;
                z[j] = v - h;
                let minus = probe(&mut g, z, n, fm)?;
                z[j] = v;
                Ok(plus && minus)
            })?;
            for i in 0..n_out {
                let d = (fp[i] - fm[i]) / (2.0 * h);
                if j < n {
                    jx[i * n + j] = d;
                } else {
                    ju[i * m + j - n] = d;
                }
            }
        }
        Ok(())
    })
}

/// How many times [`shrinking`] makes the steps ten times smaller before
/// it gives up.
const MAX_SHRINK: usize = 6;

/// Runs `attempt(scale)` — finite-difference probes with every step scaled
/// by `scale` — with the scales 1, 0.1, 0.01, … while it reports that a
/// probe left the model's domain or gave a non-finite value, at most
/// [`MAX_SHRINK`] times more; so a point within a step of its domain's
/// edge (a log barrier, a muscle length near 0) still gets finite
/// differences, and every other point the same ones as without it. Once a
/// smaller scale works, a tenth of it is tried too (a step just inside the
/// domain differences a function that changes fast there; ten times
/// smaller, the central difference's error falls a hundredfold) and kept
/// if it works. Returns the scale of the last attempt, whose values are
/// then in the caller's buffers (non-finite if it gave up).
fn shrinking(mut attempt: impl FnMut(f64) -> ModelResult<bool>) -> ModelResult<f64> {
    if attempt(1.0)? {
        return Ok(1.0);
    }
    let mut scale = 1.0;
    for _ in 0..MAX_SHRINK {
        scale *= 0.1;
        if attempt(scale)? {
            if attempt(0.1 * scale)? {
                return Ok(0.1 * scale);
            }
            attempt(scale)?;
            return Ok(scale);
        }
    }
    Ok(scale)
}

/// `g` at the point `z = (x, u)` (`x` its first `n` entries) into `out`:
/// whether it is in the domain and finite (outside the domain, `out` is NaN).
fn probe(
    g: &mut impl FnMut(&[f64], &[f64], &mut [f64]) -> ModelResult<()>,
    z: &[f64],
    n: usize,
    out: &mut [f64],
) -> ModelResult<bool> {
    match outside_domain(g(&z[..n], &z[n..], out))? {
        Some(()) => Ok(linalg::all_finite(out)),
        None => {
            out.fill(f64::NAN);
            Ok(false)
        }
    }
}

/// The scalar `c` at `z = (x, u)` (`x` its first `n` entries): NaN outside
/// the domain.
fn probe_scalar(
    c: &mut impl FnMut(&[f64], &[f64]) -> ModelResult<f64>,
    z: &[f64],
    n: usize,
) -> ModelResult<f64> {
    Ok(outside_domain(c(&z[..n], &z[n..]))?.unwrap_or(f64::NAN))
}

/// Second derivatives of `w · g(x, u)` by central differences of the
/// Jacobians `jac(x, u, A, B)` of `g` (`n_out` outputs), one point at a time.
pub(crate) fn contracted_second_derivatives(
    n_out: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    mut jac: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    out: Hessians<'_>,
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    let along = |xs: &[f64], us: &[f64], a: &mut [f64], b: &mut [f64]| {
        let points = xs.chunks_exact(n.max(1)).zip(us.chunks_exact(m.max(1)));
        let blocks = a
            .chunks_exact_mut((n_out * n).max(1))
            .zip(b.chunks_exact_mut((n_out * m).max(1)));
        for ((x, u), (a, b)) in points.zip(blocks) {
            jac(x, u, a, b)?;
        }
        Ok(())
    };
    contracted_second_derivatives_along(n_out, x, u, w, along, out)
}

/// [`contracted_second_derivatives`] with the Jacobians at all 2 (n + m)
/// perturbed points from one call `jac_along(xs, us, A, B)` (points
/// `x ± h_j e_j`, then `u ± h_j e_j`, each `+` before its `−`; `A`, `B`
/// point after point), so that a vectorized model is called once.
pub(crate) fn contracted_second_derivatives_along(
    n_out: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    jac_along: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    out: Hessians<'_>,
) -> ModelResult<()> {
    second_derivatives_along(n_out, x, u, w, x.len() + u.len(), jac_along, out)
}

/// [`contracted_second_derivatives_along`] along the first `directions`
/// coordinates of `(x, u)` only (the derivatives along the others taken as
/// zero: `2 · directions` points), and with `w` weighting the first
/// `w.len()` of the `n_out` rows only (the rest weigh 0).
pub(crate) fn second_derivatives_along(
    n_out: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    directions: usize,
    mut jac_along: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    out: Hessians<'_>,
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    let directions = directions.min(n + m);
    let points = 2 * directions;
    let len = points * (n + m + n_out * (n + m)) + 2 * (n + m) + (n + m);
    with_scratch(len, |s| {
        let (xs, s) = s.split_at_mut(points * n);
        let (us, s) = s.split_at_mut(points * m);
        let (a, s) = s.split_at_mut(points * n_out * n);
        let (b, s) = s.split_at_mut(points * n_out * m);
        let (grad, steps) = s.split_at_mut(2 * (n + m));
        perturbed_points(x, u, directions, xs, us, &mut steps[..directions]);
        jac_along(xs, us, a, b)?;
        contract_differences(n_out, (n, m), w, (a, b), &steps[..directions], grad, out);
        Ok(())
    })
}

/// The 2 · `directions` points of [`second_derivatives_along`] along the
/// first `directions` coordinates of `(x, u)`: `x ± h_j e_j`, then
/// `u ± h_j e_j`, each `+` before its `−`, written to `xs` (points × n) and
/// `us` (points × m), with the steps `h_j` written to `steps[..directions]`.
pub(crate) fn perturbed_points(
    x: &[f64],
    u: &[f64],
    directions: usize,
    xs: &mut [f64],
    us: &mut [f64],
    steps: &mut [f64],
) {
    let (n, m) = (x.len(), u.len());
    for j in 0..directions {
        let h = step_for(if j < n { x[j] } else { u[j - n] }, STEP_SECOND);
        steps[j] = h;
        for (p, sign) in [(2 * j, 1.0), (2 * j + 1, -1.0)] {
            let (xp, up) = (&mut xs[p * n..(p + 1) * n], &mut us[p * m..(p + 1) * m]);
            xp.copy_from_slice(x);
            up.copy_from_slice(u);
            if j < n {
                xp[j] = x[j] + sign * h;
            } else {
                up[j - n] = u[j - n] + sign * h;
            }
        }
    }
}

/// The second derivatives of `w · g(x, u)` (`x` of length n, `u` of m)
/// from the Jacobians `a` (n_out × n per point) and `b` (n_out × m per
/// point) of `g` at the [`perturbed_points`] with these `steps` (one per
/// direction); `grad` is scratch of 2 (n + m).
pub(crate) fn contract_differences(
    n_out: usize,
    (n, m): (usize, usize),
    w: &[f64],
    (a, b): (&[f64], &[f64]),
    steps: &[f64],
    grad: &mut [f64],
    out: Hessians<'_>,
) {
    let directions = steps.len();
    let (gp, gm) = grad.split_at_mut(n + m);
    // ∇(w·g) = [Aᵀw; Bᵀw]; differentiate it along each coordinate.
    let contract = |p: usize, grad: &mut [f64]| {
        let a = &a[p * n_out * n..(p + 1) * n_out * n];
        let b = &b[p * n_out * m..(p + 1) * n_out * m];
        grad.fill(0.0);
        for i in 0..n_out.min(w.len()) {
            let wi = w[i];
            for j in 0..n {
                grad[j] += a[i * n + j] * wi;
            }
            for j in 0..m {
                grad[n + j] += b[i * m + j] * wi;
            }
        }
    };
    if directions < n + m {
        out.xx.fill(0.0);
        out.ux.fill(0.0);
        out.uu.fill(0.0);
    }
    for (j, &h) in steps.iter().enumerate() {
        contract(2 * j, &mut gp[..]);
        contract(2 * j + 1, &mut gm[..]);
        if j < n {
            for i in 0..n {
                out.xx[i * n + j] = (gp[i] - gm[i]) / (2.0 * h);
            }
            for i in 0..m {
                out.ux[i * n + j] = (gp[n + i] - gm[n + i]) / (2.0 * h);
            }
        } else {
            for i in 0..m {
                out.uu[i * m + (j - n)] = (gp[n + i] - gm[n + i]) / (2.0 * h);
            }
        }
    }
    linalg::symmetrize(out.xx, n);
    linalg::symmetrize(out.uu, m);
}

/// Gradient and Hessian blocks of a scalar function `c(x, u)` from function
/// values: `gx` (n), `gu` (m) and the three Hessian blocks. `u` may be empty
/// (a terminal cost), and then `gu` and the `ux`, `uu` blocks are empty too.
pub(crate) fn gradient_hessian(
    x: &[f64],
    u: &[f64],
    mut c: impl FnMut(&[f64], &[f64]) -> ModelResult<f64>,
    gx: &mut [f64],
    gu: &mut [f64],
    out: Hessians<'_>,
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    let d = n + m;
    with_scratch(d + d * d, |s| {
        let (z, hess) = s.split_at_mut(d);
        z[..n].copy_from_slice(x);
        z[n..].copy_from_slice(u);
        // gradient by central differences
        for j in 0..d {
            let v = z[j];
            let (mut fp, mut fm, mut h) = (f64::NAN, f64::NAN, 0.0);
            shrinking(|scale| {
                h = step_for(v, STEP_FIRST * scale);
                z[j] = v + h;
                fp = probe_scalar(&mut c, z, n)?;
                z[j] = v - h;
                fm = probe_scalar(&mut c, z, n)?;
                z[j] = v;
                Ok(fp.is_finite() && fm.is_finite())
            })?;
            let g = (fp - fm) / (2.0 * h);
            if j < n {
                gx[j] = g;
            } else {
                gu[j - n] = g;
            }
        }
        // Hessian by the four-point formula (both steps shrunk together)
        for i in 0..d {
            let vi = z[i];
            for j in i..d {
                let vj = z[j];
                let (mut corners, mut hi, mut hj) = ([f64::NAN; 4], 0.0, 0.0);
                shrinking(|scale| {
                    hi = step_for(vi, STEP_SECOND * scale);
                    hj = step_for(vj, STEP_SECOND * scale);
                    for (f, (si, sj)) in corners.iter_mut().zip(CORNERS) {
                        z[i] += si * hi;
                        z[j] += sj * hj;
                        *f = probe_scalar(&mut c, z, n)?;
                        z[i] = vi;
                        z[j] = vj;
                    }
                    Ok(corners.iter().all(|f| f.is_finite()))
                })?;
                let [fpp, fpm, fmp, fmm] = corners;
                let h = (fpp - fpm - fmp + fmm) / (4.0 * hi * hj);
                hess[i * d + j] = h;
                hess[j * d + i] = h;
            }
        }
        for i in 0..n {
            out.xx[i * n..(i + 1) * n].copy_from_slice(&hess[i * d..i * d + n]);
        }
        for i in 0..m {
            let row = &hess[(n + i) * d..(n + i + 1) * d];
            out.ux[i * n..(i + 1) * n].copy_from_slice(&row[..n]);
            out.uu[i * m..(i + 1) * m].copy_from_slice(&row[n..]);
        }
        Ok(())
    })
}

/// The Hessian blocks of a scalar function of `(x, u)` (`x` of length n,
/// `u` of m) from the Jacobian of its gradient `g = (g_x, g_u)`: `jx`
/// ((n + m) × n) and `ju` ((n + m) × m), row `i` the derivatives of `g_i`;
/// each block the symmetric part (`½ (H_ij + H_ji)`).
fn hessians_of_gradient(n: usize, m: usize, jx: &[f64], ju: &[f64], out: Hessians<'_>) {
    // H_ij = ∂g_i/∂z_j
    let h = |i: usize, j: usize| {
        if j < n {
            jx[i * n + j]
        } else {
            ju[i * m + j - n]
        }
    };
    for i in 0..n {
        for j in 0..n {
            out.xx[i * n + j] = 0.5 * (h(i, j) + h(j, i));
        }
    }
    for i in 0..m {
        for j in 0..n {
            out.ux[i * n + j] = 0.5 * (h(n + i, j) + h(j, n + i));
        }
        for j in 0..m {
            out.uu[i * m + j] = 0.5 * (h(n + i, n + j) + h(n + j, n + i));
        }
    }
}

/// The gradient of a scalar function from `gradient(x, u, gx, gu)` at
/// `(x, u)` into `gx`, `gu`, and its Hessian blocks by central differences
/// of the gradient (the [`jacobians`] of `g = (g_x, g_u)`, with their
/// shrinking steps), symmetrized. `u` may be empty (a terminal cost).
pub(crate) fn hessians_from_gradient(
    x: &[f64],
    u: &[f64],
    mut gradient: impl FnMut(&[f64], &[f64], &mut [f64], &mut [f64]) -> ModelResult<()>,
    gx: &mut [f64],
    gu: &mut [f64],
    out: Hessians<'_>,
) -> ModelResult<()> {
    let (n, m) = (x.len(), u.len());
    let d = n + m;
    gradient(x, u, gx, gu)?;
    with_scratch(d * d, |s| {
        let (jx, ju) = s.split_at_mut(d * n);
        let g = |x: &[f64], u: &[f64], out: &mut [f64]| {
            let (ox, ou) = out.split_at_mut(n);
            gradient(x, u, ox, ou)
        };
        jacobians(d, x, u, g, jx, ju)?;
        hessians_of_gradient(n, m, jx, ju, out);
        Ok(())
    })
}

/// At most this many floats of points and gradients are held at once by
/// [`hessians_from_gradient_along`] (8 MB); more knots are done in chunks.
const MAX_ALONG_FLOATS: usize = 1 << 20;

/// [`hessians_from_gradient`] at the K knots `xs` (K × n), `us` (K × m)
/// (knots `first..first + K`), with the gradients at every knot and its
/// 2 (n + m) perturbed points from one call `gradient_along(first_knot,
/// rows_per_knot, xs, us, gx, gu)` per chunk of knots; a knot with a
/// non-finite row (or a chunk whose call leaves the domain) is done again
/// by [`hessians_from_gradient`] with calls of one row. The slices'
/// lengths are the caller's to check.
#[allow(clippy::too_many_arguments)]
pub(crate) fn hessians_from_gradient_along(
    first: usize,
    (n, m): (usize, usize),
    xs: &[f64],
    us: &[f64],
    mut gradient_along: impl FnMut(
        usize,
        usize,
        &[f64],
        &[f64],
        &mut [f64],
        &mut [f64],
    ) -> ModelResult<()>,
    lx: &mut [f64],
    lu: &mut [f64],
    out: Hessians<'_>,
) -> ModelResult<()> {
    let d = n + m;
    let knots = xs.len().checked_div(n).unwrap_or(0);
    let per = 1 + 2 * d;
    // points and gradients of one knot's rows, and its Jacobian of the gradient
    let per_knot = 2 * per * d + d * d;
    let chunk = (MAX_ALONG_FLOATS / per_knot).clamp(1, knots.max(1));
    with_scratch(chunk * 2 * per * d + d * d, |s| {
        let (rows, jac) = s.split_at_mut(chunk * 2 * per * d);
        for start in (0..knots).step_by(chunk) {
            let count = chunk.min(knots - start);
            let r = count * per;
            let (pxs, rest) = rows.split_at_mut(r * n);
            let (pus, rest) = rest.split_at_mut(r * m);
            let (gxs, rest) = rest.split_at_mut(r * n);
            let gus = &mut rest[..r * m];
            for k in 0..count {
                let (x, u) = (
                    &xs[(start + k) * n..(start + k + 1) * n],
                    &us[(start + k) * m..(start + k + 1) * m],
                );
                for row in k * per..(k + 1) * per {
                    pxs[row * n..(row + 1) * n].copy_from_slice(x);
                    pus[row * m..(row + 1) * m].copy_from_slice(u);
                }
                for j in 0..d {
                    let v = if j < n { x[j] } else { u[j - n] };
                    let h = step_for(v, STEP_FIRST);
                    for (row, sign) in [(k * per + 1 + 2 * j, 1.0), (k * per + 2 + 2 * j, -1.0)] {
                        if j < n {
                            pxs[row * n + j] = v + sign * h;
                        } else {
                            pus[row * m + j - n] = v + sign * h;
                        }
                    }
                }
            }
            let inside =
                outside_domain(gradient_along(first + start, per, pxs, pus, gxs, gus))?.is_some();
            for k in 0..count {
                let knot = start + k;
                let (x, u) = (&xs[knot * n..(knot + 1) * n], &us[knot * m..(knot + 1) * m]);
                let (kx, ku) = (
                    &mut lx[knot * n..(knot + 1) * n],
                    &mut lu[knot * m..(knot + 1) * m],
                );
                let hess = Hessians {
                    xx: &mut out.xx[knot * n * n..(knot + 1) * n * n],
                    ux: &mut out.ux[knot * m * n..(knot + 1) * m * n],
                    uu: &mut out.uu[knot * m * m..(knot + 1) * m * m],
                };
                let (bx, bu) = (
                    &gxs[k * per * n..(k + 1) * per * n],
                    &gus[k * per * m..(k + 1) * per * m],
                );
                if !(inside && linalg::all_finite(bx) && linalg::all_finite(bu)) {
                    let one_row = |x: &[f64], u: &[f64], gx: &mut [f64], gu: &mut [f64]| {
                        gradient_along(first + knot, 1, x, u, gx, gu)
                    };
                    hessians_from_gradient(x, u, one_row, kx, ku, hess)?;
                    continue;
                }
                kx.copy_from_slice(&bx[..n]);
                ku.copy_from_slice(&bu[..m]);
                let (jx, ju) = jac.split_at_mut(d * n);
                for j in 0..d {
                    let v = if j < n { x[j] } else { u[j - n] };
                    let h = step_for(v, STEP_FIRST);
                    let (p, q) = (1 + 2 * j, 2 + 2 * j);
                    for i in 0..d {
                        let (gp, gm) = if i < n {
                            (bx[p * n + i], bx[q * n + i])
                        } else {
                            (bu[p * m + i - n], bu[q * m + i - n])
                        };
                        let g = (gp - gm) / (2.0 * h);
                        if j < n {
                            jx[i * n + j] = g;
                        } else {
                            ju[i * m + j - n] = g;
                        }
                    }
                }
                hessians_of_gradient(n, m, jx, ju, hess);
            }
        }
        Ok(())
    })
}
