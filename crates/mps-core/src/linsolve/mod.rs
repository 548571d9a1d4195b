//! Linear algebra of the pressure solve (`docs/method.md` §5): sparse
//! matrices in compressed-row form, the preconditioned conjugate gradient,
//! the smoothed-aggregation multigrid preconditioner, Cholesky
//! factorisations, and the pinning of groups of unknowns that nothing
//! grounds.
//!
//! Nothing here knows about particles: a [`LinearSystem`] is a matrix, a
//! right-hand side and a solution, with the reusable scratch of its solvers.
//! Every parallel reduction is over fixed blocks added in order, so results
//! do not depend on the thread count.

mod amg;
mod cholesky;
mod csr;
mod pcg;
mod pinning;

pub use amg::{KeptHierarchy, MultigridCache, MAX_COARSE};
pub use cholesky::sparse_cholesky;
pub use csr::{CsrMatrix, INTERLEAVED_MAX_ENTRIES};
pub use pinning::Pinning;

use crate::{LinearSolver, Preconditioner};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// A failed linear solve.
#[derive(Debug, Clone, PartialEq)]
pub enum SolveError {
    /// CG reached its iteration cap.
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
        /// Tolerance asked for.
        tolerance: f64,
    },
    /// The factorisation or the iteration broke down (matrix not SPD or
    /// non-finite values); the text says where.
    Breakdown(String),
}

/// What a solve did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveStats {
    /// Iterations (0 for Cholesky or a zero right-hand side).
    pub iterations: usize,
    /// Final relative residual ‖b − A x‖ / ‖b‖.
    pub residual: f64,
}

/// A x = b with its diagonal, the solution, and the solvers' buffers,
/// all kept between solves so that a steady step allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct LinearSystem {
    /// A, symmetric.
    pub matrix: CsrMatrix,
    /// Right-hand side b.
    pub rhs: Vec<f64>,
    /// The diagonal of A.
    pub diag: Vec<f64>,
    /// The solution x; its value on entry to [`LinearSystem::solve`] is
    /// the initial guess of CG.
    pub x: Vec<f64>,
    /// For each unknown, the unknown of the previous solve that it
    /// continues (`u32::MAX` for a new one); empty when not known. A
    /// reused multigrid hierarchy follows its unknowns through it.
    pub previous_unknown: Vec<u32>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    partial: Vec<f64>,
    partial_pairs: Vec<(f64, f64)>,
    amg: amg::Hierarchy,
    setup_time: Duration,
}

impl LinearSystem {
    /// Number of unknowns.
    pub fn n(&self) -> usize {
        self.rhs.len()
    }

    /// Sets [`LinearSystem::diag`] from the matrix (rows in parallel).
    pub fn diagonal_from_matrix(&mut self) {
        let a = &self.matrix;
        set_len_for_overwrite(&mut self.diag, a.n(), 0.0);
        self.diag
            .par_iter_mut()
            .enumerate()
            .for_each(|(u, d)| *d = a.diagonal(u));
    }

    /// Solves A x = b from the guess in `x` with `solver`. `par` is the
    /// parallelism of a Cholesky factorisation.
    pub fn solve(
        &mut self,
        solver: &LinearSolver,
        par: faer::Par,
    ) -> Result<SolveStats, SolveError> {
        match *solver {
            LinearSolver::ConjugateGradient {
                tolerance,
                max_iterations,
                preconditioner,
                multigrid_reuse,
            } => {
                let (iterations, residual) =
                    self.pcg(tolerance, max_iterations, preconditioner, multigrid_reuse)?;
                Ok(SolveStats {
                    iterations,
                    residual,
                })
            }
            LinearSolver::Cholesky => {
                sparse_cholesky(&self.matrix, &self.rhs, &mut self.x, par)?;
                Ok(SolveStats {
                    iterations: 0,
                    residual: self.relative_residual(),
                })
            }
        }
    }

    /// ‖b − A x‖ / ‖b‖ of the current solution.
    fn relative_residual(&mut self) -> f64 {
        let m = self.n();
        self.q.resize(m, 0.0);
        self.matrix.mul_vec(&self.x, &mut self.q);
        for u in 0..m {
            self.q[u] = self.rhs[u] - self.q[u];
        }
        let bn = dot(&self.rhs, &self.rhs, &mut self.partial).sqrt();
        let rn = dot(&self.q, &self.q, &mut self.partial).sqrt();
        if bn > 0.0 {
            rn / bn
        } else {
            rn
        }
    }

    /// Sets the preconditioner up for the matrix (the multigrid hierarchy,
    /// built or reused as `reuse` says; nothing for Jacobi) and records how
    /// long that took.
    fn set_up(&mut self, pre: Preconditioner, reuse: usize) -> Result<(), SolveError> {
        let t = Instant::now();
        if pre == Preconditioner::SmoothedAggregation {
            let previous =
                (!self.previous_unknown.is_empty()).then_some(&self.previous_unknown[..]);
            self.amg
                .setup_reused(&self.matrix, &self.diag, reuse, previous)?;
        }
        self.setup_time = t.elapsed();
        Ok(())
    }

    /// Wall time of the last preconditioner setup (the multigrid hierarchy;
    /// zero for Jacobi), part of the solve time.
    pub fn last_setup_time(&self) -> Duration {
        self.setup_time
    }

    /// (unknowns, nonzeros) of each multigrid level of the last setup
    /// (empty unless [`Preconditioner::SmoothedAggregation`] was used).
    pub fn multigrid_levels(&self) -> Vec<(usize, usize)> {
        self.amg.shape(&self.matrix)
    }

    /// What the multigrid preconditioner carries from one solve to the
    /// next (empty unless it was used).
    pub fn multigrid_cache(&self) -> MultigridCache {
        self.amg.cache()
    }

    /// Restores [`LinearSystem::multigrid_cache`] of another system.
    pub fn restore_multigrid_cache(&mut self, cache: &MultigridCache) {
        self.amg.restore_cache(cache);
    }

    /// z = M⁻¹ r for the matrix (sets the preconditioner up first, as a
    /// solve with multigrid reuse `reuse` would): for tests of the
    /// preconditioner's symmetry.
    pub fn apply_preconditioner(
        &mut self,
        pre: Preconditioner,
        reuse: usize,
        r: &[f64],
        z: &mut [f64],
    ) -> Result<(), SolveError> {
        match pre {
            Preconditioner::Jacobi => {
                for ((zi, ri), di) in z.iter_mut().zip(r).zip(&self.diag) {
                    *zi = ri / di;
                }
            }
            Preconditioner::SmoothedAggregation => {
                self.set_up(pre, reuse)?;
                self.amg.apply(&self.matrix, r, z);
            }
        }
        Ok(())
    }
}

/// x·y summed over fixed chunks, then the chunk sums in order: the same
/// bits at any thread count.
fn dot(x: &[f64], y: &[f64], partial: &mut Vec<f64>) -> f64 {
    const CHUNK: usize = 4096;
    x.par_chunks(CHUNK)
        .zip(y.par_chunks(CHUNK))
        .map(|(a, b)| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>())
        .collect_into_vec(partial);
    partial.iter().sum()
}
/// Makes room for `n` elements with 1/4 (and at least 64) slack, growing
/// geometrically like `Vec::reserve`, so that sizes that wander from step
/// to step (the PPE's unknowns and nonzeros do, by several per cent) stop
/// reallocating once warmed up.
pub(crate) fn room<T>(v: &mut Vec<T>, n: usize) {
    if v.capacity() < n {
        v.reserve(n + n / 4 + 64 - v.len());
    }
}

/// `to` = `from`, in `to`'s buffer (with [`room`]'s slack).
pub(crate) fn copy_into<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    room(to, from.len());
    to.extend_from_slice(from);
}

/// Length `n` for a buffer that the caller overwrites entirely: only the
/// part beyond the old length is initialised.
pub(crate) fn set_len_for_overwrite<T: Clone>(v: &mut Vec<T>, n: usize, value: T) {
    if v.len() >= n {
        v.truncate(n);
    } else {
        room(v, n);
        v.resize(n, value);
    }
}

fn set_len<T: Clone>(v: &mut Vec<T>, n: usize, value: T) {
    v.clear();
    room(v, n);
    v.resize(n, value);
}
