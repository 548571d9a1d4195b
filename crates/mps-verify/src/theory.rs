//! Analytical references: the solitary wave of `docs/method.md` §6 and its celerity.

/// Long-wave celerity of a solitary wave, c = sqrt(g (h + H)), m/s (docs/method.md §6).
pub fn celerity(g: f64, depth: f64, height: f64) -> f64 {
    (g * (depth + height)).sqrt()
}

/// Third-order celerity (Grimshaw 1971, in Fenton 1972):
/// c / sqrt(g h) = 1 + ε/2 − (3/20) ε² + (3/56) ε³, ε = H/h, m/s.
pub fn celerity_third_order(g: f64, depth: f64, height: f64) -> f64 {
    let e = height / depth;
    (g * depth).sqrt() * (1.0 + e / 2.0 - 0.15 * e * e + 3.0 / 56.0 * e * e * e)
}

/// Free-surface elevation of a solitary wave with its crest at `crest_x`:
/// η(x) = H / cosh²((x − x0) / sqrt(4 h³ / (3 H))), m (docs/method.md §6).
pub fn solitary_eta(x: f64, crest_x: f64, depth: f64, height: f64) -> f64 {
    let k = (4.0 * depth.powi(3) / (3.0 * height)).sqrt();
    height / ((x - crest_x) / k).cosh().powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solitary_wave_shape() {
        assert_eq!(solitary_eta(2.0, 2.0, 0.5, 0.2), 0.2);
        // Symmetric, and η = H/2 where cosh² = 2, at x0 ± k acosh(√2).
        let k = (4.0 * 0.125f64 / 0.6).sqrt();
        let half = k * 2f64.sqrt().acosh();
        assert!((solitary_eta(2.0 + half, 2.0, 0.5, 0.2) - 0.1).abs() < 1e-12);
        assert!((solitary_eta(2.0 - half, 2.0, 0.5, 0.2) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn celerities_agree_within_one_percent_up_to_0_6() {
        // docs/method.md §6: sqrt(g (h + H)) is within 1 % of third order for ε <= 0.6.
        for k in 1..=12 {
            let h = 0.5;
            let eps = 0.05 * k as f64;
            let (a, b) = (
                celerity(9.81, h, eps * h),
                celerity_third_order(9.81, h, eps * h),
            );
            assert!(((a - b) / b).abs() < 0.01, "ε = {eps}: {a} vs {b}");
        }
        assert!((celerity(9.81, 0.5, 0.2) - (9.81f64 * 0.7).sqrt()).abs() < 1e-15);
    }
}
