//! Cholesky factorisations (`docs/method.md` §5): the sparse one of faer as
//! a direct solver, and a dense one for the coarsest multigrid level.

use super::{set_len, CsrMatrix, SolveError};

/// x = A⁻¹ b by faer's sparse Cholesky factorisation of the symmetric A
/// (its upper triangle is read). `par` is faer's parallelism for the
/// factorisation and the solve; [`faer::Par::Seq`] gives results that do
/// not depend on the thread count.
pub fn sparse_cholesky(
    a: &CsrMatrix,
    b: &[f64],
    x: &mut [f64],
    par: faer::Par,
) -> Result<(), SolveError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor::LltRegularization;
    use faer::sparse::linalg::cholesky::factorize_symbolic_cholesky;
    use faer::sparse::{SparseColMat, Triplet};
    let m = a.n();
    let mut trips = Vec::with_capacity(a.nnz() / 2 + m);
    for u in 0..m {
        for (c, v) in a.entries(u) {
            if c == u || (c > u && v != 0.0) {
                // Row-major upper = column-major lower of the symmetric A.
                trips.push(Triplet::new(c, u, v));
            }
        }
    }
    let brk = |e: &dyn std::fmt::Debug| SolveError::Breakdown(format!("Cholesky: {e:?}"));
    let mat =
        SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &trips).map_err(|e| brk(&e))?;
    let side = faer::Side::Lower;
    let symbolic =
        factorize_symbolic_cholesky(mat.symbolic(), side, Default::default(), Default::default())
            .map_err(|e| brk(&e))?;
    let mut values = vec![0.0; symbolic.len_val()];
    let mut factor_stack =
        MemBuffer::try_new(symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()))
            .map_err(|e| brk(&e))?;
    let llt = symbolic
        .factorize_numeric_llt(
            &mut values,
            mat.as_ref(),
            side,
            LltRegularization::default(),
            par,
            MemStack::new(&mut factor_stack),
            Default::default(),
        )
        .map_err(|e| brk(&e))?;
    let mut rhs = faer::Mat::<f64>::from_fn(m, 1, |i, _| b[i]);
    let mut solve_stack = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par));
    llt.solve_in_place_with_conj(
        faer::Conj::No,
        rhs.as_mut(),
        par,
        MemStack::new(&mut solve_stack),
    );
    for (u, xu) in x.iter_mut().enumerate().take(m) {
        *xu = rhs[(u, 0)];
    }
    Ok(())
}

/// A = L Lᵀ of a small dense matrix (the coarsest multigrid level), L
/// stored row-major; the buffer is kept between factorisations.
#[derive(Debug, Clone, Default)]
pub struct DenseCholesky {
    l: Vec<f64>,
}

impl DenseCholesky {
    /// Factors the symmetric positive-definite `a` (its lower triangle is read).
    pub fn factor(&mut self, a: &CsrMatrix) -> Result<(), SolveError> {
        let l = &mut self.l;
        let n = a.n();
        set_len(l, n * n, 0.0);
        for i in 0..n {
            for (c, v) in a.entries(i) {
                // Lower triangle only: the Galerkin product is symmetric to
                // round-off; using one triangle makes the factor exactly so.
                if c <= i {
                    l[i * n + c] = v;
                }
            }
        }
        for j in 0..n {
            let mut d = l[j * n + j];
            for k in 0..j {
                d -= l[j * n + k] * l[j * n + k];
            }
            if !(d.is_finite() && d > 0.0) {
                return Err(SolveError::Breakdown(format!(
                    "multigrid: coarsest level ({n} unknowns) not positive definite at pivot {j} ({d:e})"
                )));
            }
            let d = d.sqrt();
            l[j * n + j] = d;
            for i in j + 1..n {
                let mut s = l[i * n + j];
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                l[i * n + j] = s / d;
            }
        }
        Ok(())
    }

    /// x ← A⁻¹ x with the last factor.
    pub fn solve(&self, x: &mut [f64]) {
        let l = &self.l;
        let n = x.len();
        for i in 0..n {
            let mut s = x[i];
            for k in 0..i {
                s -= l[i * n + k] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[k * n + i] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
    }
}
