//! Error measures and convergence analysis: pure functions over slices.
//!
//! - [`rmse`], [`relative_rmse`]: model against reference, point by point;
//! - [`interpolate_linear`]: evaluates a model between runs, never
//!   extrapolating and never across a gap wider than allowed (`docs/method.md` §9);
//! - [`observed_order`], [`observed_order_general`], [`richardson_extrapolate`],
//!   [`gci_fine`], [`grid_convergence`]: three-grid convergence studies after
//!   Roache and Celik et al.;
//! - [`polyfit`], [`polyval`]: least-squares polynomials;
//! - [`pareto_front`]: the non-dominated settings of a speed–accuracy study;
//! - [`median`], [`power_law_exponent`]: the performance summaries.
//!
//! Every function checks its input and returns a [`MetricError`] that says
//! what was wrong, rather than a `NaN`.

use nalgebra::{DMatrix, DVector};

/// Safety factor F_s of Roache's grid convergence index when the order is
/// observed from three or more grids (Roache 1998; Celik et al. 2008). With
/// only two grids and an assumed order, Roache recommends 3.0.
pub const GCI_SAFETY_FACTOR_THREE_GRIDS: f64 = 1.25;

/// Largest |p| searched by [`observed_order_general`].
pub const MAX_OBSERVED_ORDER: f64 = 20.0;

/// Why a metric could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricError {
    /// An input slice has no elements.
    #[error("{what} is empty")]
    Empty {
        /// Name of the empty input.
        what: &'static str,
    },
    /// Two inputs that must pair up element by element differ in length.
    #[error("length mismatch: {left_name} has {left} values, {right_name} has {right}")]
    LengthMismatch {
        /// Name of the first input.
        left_name: &'static str,
        /// Length of the first input.
        left: usize,
        /// Name of the second input.
        right_name: &'static str,
        /// Length of the second input.
        right: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Name of the input.
        what: &'static str,
        /// Index of the offending value (0 for a scalar).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A reference value is zero, so the relative error is undefined.
    #[error("reference[{index}] is zero: the relative error is undefined")]
    ZeroReference {
        /// Index of the zero reference value.
        index: usize,
    },
    /// The abscissae are not strictly increasing.
    #[error("xs is not strictly increasing: xs[{}] = {prev}, xs[{index}] = {next}", .index - 1)]
    NotIncreasing {
        /// Index of the first value not above its predecessor.
        index: usize,
        /// The predecessor, `xs[index - 1]`.
        prev: f64,
        /// The value, `xs[index]`.
        next: f64,
    },
    /// The requested x lies outside the data; extrapolation is refused.
    #[error("x = {x} is outside the data range [{lo}, {hi}]: extrapolation refused")]
    OutOfRange {
        /// The requested abscissa.
        x: f64,
        /// Smallest abscissa of the data.
        lo: f64,
        /// Largest abscissa of the data.
        hi: f64,
    },
    /// The interval around x is wider than the allowed gap.
    #[error(
        "x = {x} lies between nodes {left} and {right}, {} apart, more than max_gap = {max_gap}: \
         interpolation refused",
        .right - .left
    )]
    GapTooWide {
        /// The requested abscissa.
        x: f64,
        /// Node to the left of x.
        left: f64,
        /// Node to the right of x.
        right: f64,
        /// The largest interval allowed.
        max_gap: f64,
    },
    /// A refinement ratio is not a finite number above 1.
    #[error("refinement ratio {ratio} must be finite and greater than 1")]
    InvalidRatio {
        /// The ratio given.
        ratio: f64,
    },
    /// The differences between successive grids change sign.
    #[error(
        "oscillatory convergence: f_coarse - f_medium = {coarse_diff:e} and \
         f_medium - f_fine = {fine_diff:e} differ in sign, no observed order"
    )]
    Oscillatory {
        /// f_coarse − f_medium.
        coarse_diff: f64,
        /// f_medium − f_fine.
        fine_diff: f64,
    },
    /// Two successive grids give the same value.
    #[error(
        "zero difference between successive grids (f_coarse - f_medium = {coarse_diff:e}, \
         f_medium - f_fine = {fine_diff:e}): the observed order is undefined"
    )]
    ZeroDifference {
        /// f_coarse − f_medium.
        coarse_diff: f64,
        /// f_medium − f_fine.
        fine_diff: f64,
    },
    /// The differences grow under refinement (observed order p ≤ 0), so
    /// there is no Richardson estimate and no GCI.
    #[error(
        "diverging: the difference between the two finer grids is the larger (formal p = {})",
        crate::report::sig(*.order, 3)
    )]
    Diverging {
        /// The formal observed order, ≤ 0.
        order: f64,
    },
    /// No order in [−[`MAX_OBSERVED_ORDER`], [`MAX_OBSERVED_ORDER`]] fits.
    #[error(
        "no observed order in [-{max}, {max}] fits (f_coarse - f_medium) / (f_medium - f_fine) \
         = {diff_ratio}",
        max = MAX_OBSERVED_ORDER
    )]
    NoOrder {
        /// (f_coarse − f_medium) / (f_medium − f_fine).
        diff_ratio: f64,
    },
    /// Fewer points than coefficients.
    #[error("a polynomial of degree {degree} needs at least {} points, got {points}", .degree + 1)]
    TooFewPoints {
        /// Requested degree.
        degree: usize,
        /// Number of points given.
        points: usize,
    },
    /// The least-squares system is rank deficient (too few distinct x).
    #[error(
        "least-squares polynomial of degree {degree} is rank deficient (rank {rank}): \
         too few distinct x values"
    )]
    RankDeficient {
        /// Requested degree.
        degree: usize,
        /// Numerical rank of the Vandermonde matrix.
        rank: usize,
    },
}

fn check_finite(what: &'static str, values: &[f64]) -> Result<(), MetricError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(MetricError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

fn check_pair(
    left_name: &'static str,
    left: &[f64],
    right_name: &'static str,
    right: &[f64],
) -> Result<(), MetricError> {
    if left.is_empty() {
        return Err(MetricError::Empty { what: left_name });
    }
    if left.len() != right.len() {
        return Err(MetricError::LengthMismatch {
            left_name,
            left: left.len(),
            right_name,
            right: right.len(),
        });
    }
    check_finite(left_name, left)?;
    check_finite(right_name, right)
}

fn check_scalar(what: &'static str, value: f64) -> Result<(), MetricError> {
    check_finite(what, &[value])
}

/// Root-mean-square error, in the units of the inputs:
///
/// RMSE = sqrt( (1/N) Σ_k (m_k − r_k)² )
///
/// # Errors
/// Empty or mismatched inputs, or a non-finite value.
pub fn rmse(model: &[f64], reference: &[f64]) -> Result<f64, MetricError> {
    check_pair("model", model, "reference", reference)?;
    let sum: f64 = model
        .iter()
        .zip(reference)
        .map(|(m, r)| (m - r).powi(2))
        .sum();
    Ok((sum / model.len() as f64).sqrt())
}

/// Relative root-mean-square error, as a fraction (multiply by 100 for %):
///
/// RMSE_rel = sqrt( (1/N) Σ_k ((m_k − r_k) / r_k)² )
///
/// # Errors
/// Empty or mismatched inputs, a non-finite value, or a zero reference value.
pub fn relative_rmse(model: &[f64], reference: &[f64]) -> Result<f64, MetricError> {
    check_pair("model", model, "reference", reference)?;
    if let Some(index) = reference.iter().position(|&r| r == 0.0) {
        return Err(MetricError::ZeroReference { index });
    }
    let sum: f64 = model
        .iter()
        .zip(reference)
        .map(|(m, r)| ((m - r) / r).powi(2))
        .sum();
    Ok((sum / model.len() as f64).sqrt())
}

/// Piecewise-linear interpolation of the nodes (`xs`, `ys`) at `x`:
///
/// y(x) = y_i + (x − x_i) (y_{i+1} − y_i) / (x_{i+1} − x_i),  x_i < x < x_{i+1}
///
/// Exact at the nodes. Refuses to extrapolate (x outside [x_0, x_{N−1}]) and
/// to interpolate across an interval wider than `max_gap` (units of x; pass
/// `f64::INFINITY` for no limit). The run-up page (`docs/method.md` §9) uses `max_gap = 0.05` in
/// H/h. A relative tolerance of 1e-9 on the gap absorbs rounding in the node
/// positions, so runs at H/h = 0.40 and 0.45 count as 0.05 apart.
///
/// # Errors
/// Empty or mismatched input, non-finite values, `xs` not strictly
/// increasing, x outside the nodes ([`MetricError::OutOfRange`]) or in too
/// wide an interval ([`MetricError::GapTooWide`]).
pub fn interpolate_linear(
    xs: &[f64],
    ys: &[f64],
    x: f64,
    max_gap: f64,
) -> Result<f64, MetricError> {
    check_pair("xs", xs, "ys", ys)?;
    check_scalar("x", x)?;
    if let Some(k) = xs.windows(2).position(|w| w[1] <= w[0]) {
        return Err(MetricError::NotIncreasing {
            index: k + 1,
            prev: xs[k],
            next: xs[k + 1],
        });
    }
    let (lo, hi) = (xs[0], xs[xs.len() - 1]);
    if x < lo || x > hi {
        return Err(MetricError::OutOfRange { x, lo, hi });
    }
    let i = xs.partition_point(|&v| v < x);
    if xs[i] == x {
        return Ok(ys[i]);
    }
    let (left, right) = (xs[i - 1], xs[i]);
    // A NaN max_gap refuses rather than accepts.
    if max_gap.is_nan() || right - left > max_gap * (1.0 + 1e-9) {
        return Err(MetricError::GapTooWide {
            x,
            left,
            right,
            max_gap,
        });
    }
    let t = (x - left) / (right - left);
    Ok(ys[i - 1] + t * (ys[i] - ys[i - 1]))
}

fn order_differences(coarse: f64, medium: f64, fine: f64) -> Result<(f64, f64), MetricError> {
    check_scalar("coarse", coarse)?;
    check_scalar("medium", medium)?;
    check_scalar("fine", fine)?;
    let (coarse_diff, fine_diff) = (coarse - medium, medium - fine);
    if coarse_diff == 0.0 || fine_diff == 0.0 {
        return Err(MetricError::ZeroDifference {
            coarse_diff,
            fine_diff,
        });
    }
    if coarse_diff.signum() != fine_diff.signum() {
        return Err(MetricError::Oscillatory {
            coarse_diff,
            fine_diff,
        });
    }
    Ok((coarse_diff, fine_diff))
}

fn check_ratio(ratio: f64) -> Result<(), MetricError> {
    if ratio.is_finite() && ratio > 1.0 {
        Ok(())
    } else {
        Err(MetricError::InvalidRatio { ratio })
    }
}

/// Observed order of convergence from three grids refined by a constant
/// ratio r = h_coarse / h_medium = h_medium / h_fine > 1:
///
/// p = ln( (f_c − f_m) / (f_m − f_f) ) / ln r
///
/// A negative p means the differences grow under refinement (divergence).
///
/// References: Roache, P. J. (1998), *Verification and Validation in
/// Computational Science and Engineering*, Hermosa, §5.4; Celik, I. B. et al.
/// (2008), Procedure for estimation and reporting of uncertainty due to
/// discretization in CFD applications, J. Fluids Eng. 130(7), 078001.
///
/// # Errors
/// r not above 1, non-finite values, a zero difference
/// ([`MetricError::ZeroDifference`]) or differences of opposite sign
/// ([`MetricError::Oscillatory`]).
pub fn observed_order(coarse: f64, medium: f64, fine: f64, ratio: f64) -> Result<f64, MetricError> {
    check_ratio(ratio)?;
    let (coarse_diff, fine_diff) = order_differences(coarse, medium, fine)?;
    Ok((coarse_diff / fine_diff).ln() / ratio.ln())
}

/// Observed order of convergence from three grids with different refinement
/// ratios r32 = h_coarse / h_medium and r21 = h_medium / h_fine (both > 1),
/// Celik et al. (2008), eqs. 3–4 with s = +1 (monotone convergence): p solves
///
/// p ln r21 + ln( (r32^p − 1) / (r21^p − 1) ) = ln( (f_c − f_m) / (f_m − f_f) )
///
/// The left side increases strictly with p, so p is found by bisection in
/// [−[`MAX_OBSERVED_ORDER`], [`MAX_OBSERVED_ORDER`]] to about 1e-12. With
/// r32 = r21 it reduces to [`observed_order`].
///
/// # Errors
/// As [`observed_order`], plus [`MetricError::NoOrder`] when no p in the
/// search interval fits.
pub fn observed_order_general(
    coarse: f64,
    medium: f64,
    fine: f64,
    ratio_coarse_medium: f64,
    ratio_medium_fine: f64,
) -> Result<f64, MetricError> {
    check_ratio(ratio_coarse_medium)?;
    check_ratio(ratio_medium_fine)?;
    let (coarse_diff, fine_diff) = order_differences(coarse, medium, fine)?;
    let (ln32, ln21) = (ratio_coarse_medium.ln(), ratio_medium_fine.ln());
    let lhs = |p: f64| {
        if p.abs() < 1e-12 {
            (ln32 / ln21).ln()
        } else {
            p * ln21 + ((p * ln32).exp_m1() / (p * ln21).exp_m1()).ln()
        }
    };
    let target = (coarse_diff / fine_diff).ln();
    let (mut lo, mut hi) = (-MAX_OBSERVED_ORDER, MAX_OBSERVED_ORDER);
    if target < lhs(lo) || target > lhs(hi) {
        return Err(MetricError::NoOrder {
            diff_ratio: coarse_diff / fine_diff,
        });
    }
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if lhs(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// Richardson extrapolation of the grid-independent value from the medium
/// and fine solutions, refinement ratio r = h_medium / h_fine and order p:
///
/// f_exact ≈ f_f + (f_f − f_m) / (r^p − 1)
///
/// Exact when the error is C h^p. References: Roache (1998) §5.4; Celik et
/// al. (2008) eq. 5.
pub fn richardson_extrapolate(medium: f64, fine: f64, ratio: f64, order: f64) -> f64 {
    fine + (fine - medium) / (ratio.powf(order) - 1.0)
}

/// Roache's grid convergence index of the fine grid, relative (a fraction;
/// ×100 for %):
///
/// GCI_fine = F_s |(f_f − f_m) / f_f| / (r^p − 1)
///
/// with r = h_medium / h_fine, p the (observed) order and F_s the safety
/// factor: [`GCI_SAFETY_FACTOR_THREE_GRIDS`] = 1.25 when p is observed from
/// three grids, 3.0 for two grids. It is an error band on f_f that, for
/// F_s = 1.25, holds about 95 % of the time. Infinite when f_f = 0 (use an
/// absolute measure there).
///
/// References: Roache, P. J. (1994), Perspective: a method for uniform
/// reporting of grid refinement studies, J. Fluids Eng. 116, 405–413;
/// Roache (1998); Celik et al. (2008) eq. 7.
pub fn gci_fine(medium: f64, fine: f64, ratio: f64, order: f64, safety_factor: f64) -> f64 {
    safety_factor * ((fine - medium) / fine).abs() / (ratio.powf(order) - 1.0)
}

/// A three-grid convergence study: observed order, Richardson estimate and
/// the fine grid's GCI (docs/method.md §9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridConvergence {
    /// Observed order p (> 0).
    pub order: f64,
    /// Richardson estimate of the grid-independent value.
    pub extrapolated: f64,
    /// GCI of the finest grid with [`GCI_SAFETY_FACTOR_THREE_GRIDS`], a fraction.
    pub gci: f64,
}

/// [`observed_order`], [`richardson_extrapolate`] and [`gci_fine`] of three
/// values (coarse, medium, fine) on the refinement `ratios` r32 = h_coarse /
/// h_medium and r21 = h_medium / h_fine. The order is [`observed_order`]'s
/// closed form when the two are equal, else [`observed_order_general`]'s;
/// the extrapolation and GCI use the two finer grids and r21 (Celik et al.
/// 2008, eqs. 3–6).
///
/// # Errors
/// As [`observed_order_general`], and [`MetricError::Diverging`] when p ≤ 0
/// (the differences grow under refinement: no extrapolation, no GCI).
pub fn grid_convergence(
    values: &[f64; 3],
    ratios: [f64; 2],
) -> Result<GridConvergence, MetricError> {
    let [ratio_coarse_medium, ratio_medium_fine] = ratios;
    let ratio = ratio_medium_fine;
    let order = if ratio_coarse_medium == ratio_medium_fine {
        observed_order(values[0], values[1], values[2], ratio)?
    } else {
        observed_order_general(
            values[0],
            values[1],
            values[2],
            ratio_coarse_medium,
            ratio_medium_fine,
        )?
    };
    if order <= 0.0 {
        return Err(MetricError::Diverging { order });
    }
    Ok(GridConvergence {
        order,
        extrapolated: richardson_extrapolate(values[1], values[2], ratio, order),
        gci: gci_fine(
            values[1],
            values[2],
            ratio,
            order,
            GCI_SAFETY_FACTOR_THREE_GRIDS,
        ),
    })
}

/// Least-squares polynomial of the given degree through (`xs`, `ys`),
/// coefficients in ascending powers: y ≈ c_0 + c_1 x + … + c_d x^d,
/// minimising Σ_k (y_k − p(x_k))². Solved by SVD of the Vandermonde matrix.
/// Fine for low degrees and x of order one; shift and scale x first for high
/// degrees or x far from 0.
///
/// # Errors
/// Empty, mismatched or non-finite input, fewer than d + 1 points, or fewer
/// than d + 1 distinct x ([`MetricError::RankDeficient`]).
pub fn polyfit(xs: &[f64], ys: &[f64], degree: usize) -> Result<Vec<f64>, MetricError> {
    check_pair("xs", xs, "ys", ys)?;
    let n_coef = degree + 1;
    if xs.len() < n_coef {
        return Err(MetricError::TooFewPoints {
            degree,
            points: xs.len(),
        });
    }
    let a = DMatrix::from_fn(xs.len(), n_coef, |i, j| xs[i].powi(j as i32));
    let b = DVector::from_column_slice(ys);
    let svd = a.svd(true, true);
    let s_max = svd.singular_values.max();
    let eps = s_max * xs.len() as f64 * f64::EPSILON;
    let rank = svd.rank(eps);
    if rank < n_coef {
        return Err(MetricError::RankDeficient { degree, rank });
    }
    let coef = svd.solve(&b, eps).expect("SVD was computed with U and V");
    Ok(coef.iter().copied().collect())
}

/// Evaluates c_0 + c_1 x + … + c_d x^d (ascending coefficients, as returned
/// by [`polyfit`]) by Horner's rule; 0 for no coefficients.
pub fn polyval(coefficients: &[f64], x: f64) -> f64 {
    coefficients.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

/// Median of the values (the mean of the two middle ones for an even
/// count), as in the performance summaries of `reports/performance.md`.
///
/// # Errors
/// Empty input or a non-finite value.
pub fn median(values: &[f64]) -> Result<f64, MetricError> {
    if values.is_empty() {
        return Err(MetricError::Empty { what: "values" });
    }
    check_finite("values", values)?;
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Ok(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// Exponent α of the least-squares power law y ∝ x^α through the points
/// (the slope of ln y against ln x): Σ (ln x − mean)(ln y − mean) / Σ (ln x − mean)².
///
/// # Errors
/// Fewer than two points, or a non-finite logarithm (x or y not positive).
pub fn power_law_exponent(points: &[(f64, f64)]) -> Result<f64, MetricError> {
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    check_pair("ln x", &lx, "ln y", &ly)?;
    if lx.len() < 2 {
        return Err(MetricError::TooFewPoints {
            degree: 1,
            points: lx.len(),
        });
    }
    let mx = lx.iter().sum::<f64>() / lx.len() as f64;
    let my = ly.iter().sum::<f64>() / ly.len() as f64;
    let num: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let den: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    Ok(num / den)
}

/// Round-off spread (docs/method.md §9): max − min of an ensemble's values,
/// if none is missing.
pub fn spread(row: &[Option<f64>]) -> Option<f64> {
    let vals: Vec<f64> = row.iter().flatten().copied().collect();
    (vals.len() == row.len()).then(|| {
        vals.iter().copied().fold(f64::MIN, f64::max)
            - vals.iter().copied().fold(f64::MAX, f64::min)
    })
}

/// Indices of the non-dominated points of (cost, error) pairs, sorted by
/// increasing cost (ties by error, then index). Lower is better in both: a
/// point is dominated when another is no worse in both and better in one.
/// Identical points are all kept. Points with a NaN coordinate are never on
/// the front. Units are the caller's (e.g. wall time in s, error in h).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| !points[i].0.is_nan() && !points[i].1.is_nan())
        .collect();
    order.sort_by(|&a, &b| {
        let (pa, pb) = (points[a], points[b]);
        pa.0.total_cmp(&pb.0)
            .then(pa.1.total_cmp(&pb.1))
            .then(a.cmp(&b))
    });
    let mut front: Vec<usize> = Vec::new();
    for i in order {
        let p = points[i];
        let keep = match front.last() {
            None => true,
            Some(&last) => p.1 < points[last].1 || p == points[last],
        };
        if keep {
            front.push(i);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::RunupData;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn spread_is_max_minus_min_and_needs_every_member() {
        assert_eq!(spread(&[Some(1.0), Some(0.75), Some(1.25)]), Some(0.5));
        assert_eq!(spread(&[Some(1.0), None, Some(1.25)]), None);
    }

    #[test]
    fn rmse_matches_hand_computation() {
        let e = rmse(&[1.0, 2.0, 3.0], &[1.0, 2.0, 5.0]).unwrap();
        assert!(close(e, (4.0f64 / 3.0).sqrt(), 1e-15), "{e}");
        assert_eq!(rmse(&[2.5], &[2.5]).unwrap(), 0.0);
    }

    #[test]
    fn relative_rmse_is_a_fraction() {
        let e = relative_rmse(&[1.1, 1.8], &[1.0, 2.0]).unwrap();
        assert!(close(e, 0.1, 1e-15), "{e}");
    }

    #[test]
    fn rmse_rejects_bad_input() {
        assert_eq!(rmse(&[], &[]), Err(MetricError::Empty { what: "model" }));
        assert!(matches!(
            rmse(&[1.0, 2.0], &[1.0]),
            Err(MetricError::LengthMismatch {
                left: 2,
                right: 1,
                ..
            })
        ));
        assert!(matches!(
            rmse(&[1.0, f64::NAN], &[1.0, 2.0]),
            Err(MetricError::NonFinite {
                what: "model",
                index: 1,
                ..
            })
        ));
        assert_eq!(
            relative_rmse(&[1.0, 2.0], &[1.0, 0.0]),
            Err(MetricError::ZeroReference { index: 1 })
        );
    }

    #[test]
    fn interpolation_is_exact_at_nodes_and_linear_between() {
        let xs = [0.0, 1.0, 3.0];
        let ys = [2.0, 4.0, 0.0];
        for (x, y) in xs.iter().zip(&ys) {
            assert_eq!(interpolate_linear(&xs, &ys, *x, 2.0).unwrap(), *y);
        }
        assert!(close(
            interpolate_linear(&xs, &ys, 0.25, 2.0).unwrap(),
            2.5,
            1e-15
        ));
        assert!(close(
            interpolate_linear(&xs, &ys, 2.5, 2.0).unwrap(),
            1.0,
            1e-15
        ));
    }

    #[test]
    fn interpolation_refuses_extrapolation() {
        let xs = [0.3, 0.35];
        let ys = [0.7, 0.9];
        let err = interpolate_linear(&xs, &ys, 0.29, 0.05).unwrap_err();
        assert_eq!(
            err,
            MetricError::OutOfRange {
                x: 0.29,
                lo: 0.3,
                hi: 0.35
            }
        );
        assert!(err.to_string().contains("x = 0.29"), "{err}");
        assert!(err.to_string().contains("extrapolation"), "{err}");
        assert!(interpolate_linear(&xs, &ys, 0.351, 0.05).is_err());
    }

    #[test]
    fn interpolation_refuses_wide_gaps_but_accepts_rounded_ones() {
        let xs = [0.30, 0.40, 0.45];
        let ys = [0.7, 1.0, 1.1];
        let err = interpolate_linear(&xs, &ys, 0.33, 0.05).unwrap_err();
        assert!(matches!(
            err,
            MetricError::GapTooWide {
                left: 0.30,
                right: 0.40,
                ..
            }
        ));
        assert!(err.to_string().contains("x = 0.33"), "{err}");
        assert!(err.to_string().contains("max_gap = 0.05"), "{err}");
        // At a node the gap does not matter.
        assert_eq!(interpolate_linear(&xs, &ys, 0.30, 0.05).unwrap(), 0.7);
        // 0.45 - 0.40 is not exactly 0.05 in binary, yet must count as 0.05.
        let y = interpolate_linear(&xs, &ys, 0.42, 0.05).unwrap();
        assert!(close(y, 1.04, 1e-12), "{y}");
    }

    #[test]
    fn interpolation_requires_strictly_increasing_nodes() {
        let err = interpolate_linear(&[0.0, 1.0, 1.0], &[0.0; 3], 0.5, 1.0).unwrap_err();
        assert_eq!(
            err,
            MetricError::NotIncreasing {
                index: 2,
                prev: 1.0,
                next: 1.0
            }
        );
        assert!(interpolate_linear(&[1.0, 0.0], &[0.0; 2], 0.5, 1.0).is_err());
        assert!(interpolate_linear(&[0.0, 1.0], &[0.0; 2], f64::NAN, 1.0).is_err());
    }

    /// f(h) = 1 + 0.5 h^p: every three-grid estimate is exact.
    fn model(h: f64, p: f64) -> f64 {
        1.0 + 0.5 * h.powf(p)
    }

    #[test]
    fn observed_order_recovers_the_exponent() {
        let p = observed_order(model(0.4, 2.0), model(0.2, 2.0), model(0.1, 2.0), 2.0).unwrap();
        assert!(close(p, 2.0, 1e-10), "{p}");
        let p = observed_order(model(0.9, 1.3), model(0.6, 1.3), model(0.4, 1.3), 1.5).unwrap();
        assert!(close(p, 1.3, 1e-10), "{p}");
        // Differences growing under refinement give a negative order.
        let p = observed_order(1.0, 1.1, 1.3, 2.0).unwrap();
        assert!(close(p, -1.0, 1e-10), "{p}");
    }

    #[test]
    fn observed_order_rejects_oscillation_zero_differences_and_bad_ratio() {
        assert!(matches!(
            observed_order(1.0, 0.9, 0.95, 2.0),
            Err(MetricError::Oscillatory { .. })
        ));
        assert!(matches!(
            observed_order(1.0, 1.0, 0.95, 2.0),
            Err(MetricError::ZeroDifference { .. })
        ));
        assert_eq!(
            observed_order(1.2, 1.1, 1.05, 1.0),
            Err(MetricError::InvalidRatio { ratio: 1.0 })
        );
    }

    #[test]
    fn general_order_recovers_the_exponent_with_unequal_ratios() {
        // h = 0.1, 0.15, 0.27: r21 = 1.5, r32 = 1.8.
        for p_true in [0.8, 1.7, 3.0] {
            let (f1, f2, f3) = (model(0.1, p_true), model(0.15, p_true), model(0.27, p_true));
            let p = observed_order_general(f3, f2, f1, 1.8, 1.5).unwrap();
            assert!(close(p, p_true, 1e-9), "{p} vs {p_true}");
        }
        let (c, m, f) = (1.3, 1.1, 1.04);
        let p_const = observed_order(c, m, f, 2.0).unwrap();
        let p_gen = observed_order_general(c, m, f, 2.0, 2.0).unwrap();
        assert!(close(p_const, p_gen, 1e-10), "{p_const} vs {p_gen}");
        assert!(matches!(
            observed_order_general(1.0, 0.9, 0.95, 2.0, 1.5),
            Err(MetricError::Oscillatory { .. })
        ));
    }

    #[test]
    fn richardson_and_gci_are_exact_for_a_power_law_error() {
        let (m, f) = (model(0.2, 2.0), model(0.1, 2.0));
        let exact = richardson_extrapolate(m, f, 2.0, 2.0);
        assert!(close(exact, 1.0, 1e-14), "{exact}");
        // With an exact extrapolation, GCI / Fs = |f_f − f_exact| / |f_f|.
        let gci = gci_fine(m, f, 2.0, 2.0, GCI_SAFETY_FACTOR_THREE_GRIDS);
        let expected = 1.25 * 0.005 / 1.005;
        assert!(close(gci, expected, 1e-14), "{gci} vs {expected}");
    }

    #[test]
    fn grid_convergence_on_unequal_ratios_finds_the_order_and_limit_of_exact_data() {
        // f = 1 + 3 h^1.5 at h = 1/10, 1/14, 1/20 (ratios 1.4 and 10/7).
        let f = |n: f64| 1.0 + 3.0 * (1.0 / n).powf(1.5);
        let g = grid_convergence(&[f(10.0), f(14.0), f(20.0)], [1.4, 20.0 / 14.0]).unwrap();
        assert!((g.order - 1.5).abs() < 1e-9, "{}", g.order);
        assert!((g.extrapolated - 1.0).abs() < 1e-9, "{}", g.extrapolated);
        let equal = grid_convergence(&[17.0, 5.0, 2.0], [2.0, 2.0]).unwrap();
        assert_eq!(equal.order, observed_order(17.0, 5.0, 2.0, 2.0).unwrap());
    }

    #[test]
    fn grid_convergence_of_second_order_data_gives_p_2_and_the_limit() {
        // f(h) = 1 + h², h = 4, 2, 1.
        let g = grid_convergence(&[17.0, 5.0, 2.0], [2.0, 2.0]).unwrap();
        assert!(close(g.order, 2.0, 1e-12));
        assert!(close(g.extrapolated, 1.0, 1e-12));
        assert!(close(g.gci, 1.25 * 1.5 / 3.0, 1e-12), "{g:?}");
    }

    #[test]
    fn growing_differences_are_diverging_and_sign_changes_oscillatory() {
        // The quick profile's run-up values at 0.05, 0.035, 0.025 m.
        let e = grid_convergence(&[0.8903, 0.8942, 0.9732], [0.05 / 0.035; 2]).unwrap_err();
        assert!(
            matches!(e, MetricError::Diverging { order } if order < 0.0),
            "{e}"
        );
        assert!(e.to_string().starts_with("diverging"), "{e}");
        assert!(matches!(
            grid_convergence(&[1.0, 0.9, 0.95], [2.0, 2.0]),
            Err(MetricError::Oscillatory { .. })
        ));
    }

    #[test]
    fn polyfit_recovers_a_cubic_and_a_known_line() {
        let c_true = [1.0, -2.0, 0.5, 3.0];
        let xs: Vec<f64> = (0..7).map(|i| -1.0 + 0.4 * i as f64).collect();
        let ys: Vec<f64> = xs.iter().map(|&x| polyval(&c_true, x)).collect();
        let c = polyfit(&xs, &ys, 3).unwrap();
        for (a, b) in c.iter().zip(&c_true) {
            assert!(close(*a, *b, 1e-12), "{c:?}");
        }
        // Least squares through (0,1), (1,3), (2,2), (3,5): y = 1.1 + 1.1 x.
        let c = polyfit(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.0, 2.0, 5.0], 1).unwrap();
        assert!(close(c[0], 1.1, 1e-12) && close(c[1], 1.1, 1e-12), "{c:?}");
    }

    #[test]
    fn polyfit_rejects_underdetermined_systems() {
        assert_eq!(
            polyfit(&[0.0, 1.0], &[0.0, 1.0], 2),
            Err(MetricError::TooFewPoints {
                degree: 2,
                points: 2
            })
        );
        assert!(matches!(
            polyfit(&[1.0, 1.0, 1.0], &[0.0, 1.0, 2.0], 1),
            Err(MetricError::RankDeficient { degree: 1, rank: 1 })
        ));
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]).unwrap(), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]).unwrap(), 2.5);
        assert_eq!(median(&[]), Err(MetricError::Empty { what: "values" }));
    }

    #[test]
    fn power_law_exponent_recovers_the_exponent() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(1.5)))
            .collect();
        assert!(close(power_law_exponent(&pts).unwrap(), 1.5, 1e-12));
        assert!(power_law_exponent(&pts[..1]).is_err());
        assert!(power_law_exponent(&[(1.0, 1.0), (2.0, 0.0)]).is_err());
    }

    #[test]
    fn polyval_uses_ascending_coefficients() {
        assert_eq!(polyval(&[1.0, 2.0, 3.0], 2.0), 17.0);
        assert_eq!(polyval(&[], 2.0), 0.0);
    }

    #[test]
    fn pareto_front_keeps_non_dominated_points_by_cost() {
        let pts = [
            (1.0, 0.5),
            (2.0, 0.3),
            (1.5, 0.6), // dominated by (1.0, 0.5)
            (3.0, 0.3), // dominated by (2.0, 0.3)
            (4.0, 0.1),
            (0.5, 0.9),
            (f64::NAN, 0.0),
            (4.0, 0.1), // identical to index 4: kept
        ];
        assert_eq!(pareto_front(&pts), vec![5, 0, 1, 4, 7]);
        assert!(pareto_front(&[]).is_empty());
    }

    /// docs/method.md §7.3: the best least-squares cubic through the 16 laboratory
    /// points with 0.29 <= H/h <= 0.61 has an RMSE of about 0.041 h.
    #[test]
    fn cubic_through_laboratory_runup_has_rmse_about_0_041() {
        let pts = RunupData::embedded().in_range(0.29, 0.61);
        assert_eq!(pts.len(), 16);
        let xs: Vec<f64> = pts.iter().map(|p| p.h_over_h).collect();
        let ys: Vec<f64> = pts.iter().map(|p| p.r_over_h).collect();
        let c = polyfit(&xs, &ys, 3).unwrap();
        let fit: Vec<f64> = xs.iter().map(|&x| polyval(&c, x)).collect();
        let e = rmse(&fit, &ys).unwrap();
        eprintln!("cubic {c:?}: RMSE = {e:.5} h");
        assert!(close(e, 0.041, 0.0015), "RMSE of the cubic = {e}");
    }
}
