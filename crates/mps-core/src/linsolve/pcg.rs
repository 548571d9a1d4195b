//! The preconditioned conjugate gradient (`docs/method.md` §5).

use super::{dot, CsrMatrix, LinearSystem, SolveError};
use crate::neighbours::BLOCK;
use crate::Preconditioner;
use rayon::prelude::*;

impl LinearSystem {
    /// Preconditioned conjugate gradient from the guess in `x`; returns the
    /// iterations and the final relative residual. `reuse` is the multigrid
    /// hierarchy's number of solves per build.
    pub(super) fn pcg(
        &mut self,
        tol: f64,
        max_it: usize,
        pre: Preconditioner,
        reuse: usize,
    ) -> Result<(usize, f64), SolveError> {
        let m = self.n();
        self.set_up(pre, reuse)?;
        let (a, b) = (&self.matrix, &self.rhs);
        let (x, r, z, p, q) = (
            &mut self.x,
            &mut self.r,
            &mut self.z,
            &mut self.p,
            &mut self.q,
        );
        for v in [&mut *r, &mut *z, &mut *p, &mut *q] {
            v.clear();
            v.resize(m, 0.0);
        }
        let partial = &mut self.partial;
        let bnorm = dot(b, b, partial).sqrt();
        if bnorm == 0.0 {
            x.iter_mut().for_each(|v| *v = 0.0);
            return Ok((0, 0.0));
        }
        a.mul_vec(x, q);
        r.par_iter_mut()
            .zip(b.par_iter().zip(q.par_iter()))
            .for_each(|(ri, (bi, qi))| *ri = bi - qi);
        let diag = &self.diag;
        let amg = &mut self.amg;
        let mut precondition = |r: &[f64], z: &mut [f64]| match pre {
            Preconditioner::Jacobi => {
                z.par_iter_mut()
                    .zip(r.par_iter().zip(diag.par_iter()))
                    .for_each(|(zi, (ri, di))| *zi = ri / di);
            }
            Preconditioner::SmoothedAggregation => amg.apply(a, r, z),
        };
        precondition(r, z);
        p.copy_from_slice(z);
        let mut rz = dot(r, z, partial);
        let mut res = dot(r, r, partial).sqrt() / bnorm;
        let mut it = 0;
        // Each iteration is three passes over the unknowns for Jacobi
        // (q = A p with p·q; x, r, z with r·r and r·z; p), plus the V-cycle
        // and r·z for multigrid. Partial sums are over fixed blocks of rows,
        // added in order: the same bits at any thread count.
        let pairs = &mut self.partial_pairs;
        while res > tol {
            if it >= max_it {
                return Err(SolveError::NotConverged {
                    iterations: it,
                    residual: res,
                    tolerance: tol,
                });
            }
            let pq = product_and_dot(a, p, q, partial);
            if pq.is_nan() || pq <= 0.0 || !rz.is_finite() {
                return Err(SolveError::Breakdown(format!(
                    "conjugate gradient: p·Ap = {pq:e} at iteration {it} (matrix not positive definite or non-finite input)"
                )));
            }
            let alpha = rz / pq;
            let jacobi = pre == Preconditioner::Jacobi;
            x.par_chunks_mut(BLOCK)
                .zip(r.par_chunks_mut(BLOCK))
                .zip(z.par_chunks_mut(BLOCK))
                .enumerate()
                .map(|(bk, ((xs, rs), zs))| {
                    let (mut rr, mut rzb) = (0.0, 0.0);
                    let o = bk * BLOCK;
                    for k in 0..xs.len() {
                        xs[k] += alpha * p[o + k];
                        let ri = rs[k] - alpha * q[o + k];
                        rs[k] = ri;
                        rr += ri * ri;
                        if jacobi {
                            let zi = ri / diag[o + k];
                            zs[k] = zi;
                            rzb += ri * zi;
                        }
                    }
                    (rr, rzb)
                })
                .collect_into_vec(pairs);
            let rr: f64 = pairs.iter().map(|e| e.0).sum();
            let rz_new = if jacobi {
                pairs.iter().map(|e| e.1).sum()
            } else {
                precondition(r, z);
                dot(r, z, partial)
            };
            let beta = rz_new / rz;
            rz = rz_new;
            p.par_iter_mut()
                .zip(z.par_iter())
                .for_each(|(pi, zi)| *pi = zi + beta * *pi);
            res = rr.sqrt() / bnorm;
            it += 1;
        }
        Ok((it, res))
    }
}

/// q = A p, and p·q summed over fixed blocks of rows, added in order.
fn product_and_dot(a: &CsrMatrix, p: &[f64], q: &mut [f64], partial: &mut Vec<f64>) -> f64 {
    q.par_chunks_mut(BLOCK)
        .enumerate()
        .map(|(bk, out)| {
            let o = bk * BLOCK;
            a.rows_dot(o, p, out);
            let mut s = 0.0;
            for (k, qi) in out.iter().enumerate() {
                s += p[o + k] * qi;
            }
            s
        })
        .collect_into_vec(partial);
    partial.iter().sum()
}
