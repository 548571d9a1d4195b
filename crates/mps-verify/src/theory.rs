//! Analytical references: the celerity of the solitary wave of
//! `docs/method.md` §6. Its elevation η(x) and velocities live in
//! [`mps_cases::solitary`], shared with the scene builder.

use mps_cases::scene::SolitaryProfile;
use mps_cases::solitary::SolitaryWave;

/// Long-wave celerity of a solitary wave, c = sqrt(g (h + H)), m/s
/// ([`SolitaryWave::celerity`], `docs/method.md` §6).
pub fn celerity(g: f64, depth: f64, height: f64) -> f64 {
    SolitaryWave::first_order(depth, height, 0.0).celerity(g)
}

/// Third-order celerity (Grimshaw 1971, in Fenton 1972):
/// c / sqrt(g h) = 1 + ε/2 − (3/20) ε² + (3/56) ε³, ε = H/h, m/s (the
/// third-order wave's [`SolitaryWave::celerity`]).
pub fn celerity_third_order(g: f64, depth: f64, height: f64) -> f64 {
    SolitaryWave {
        depth,
        height,
        crest_x: 0.0,
        profile: SolitaryProfile::ThirdOrder,
    }
    .celerity(g)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn celerities_agree_within_one_percent_up_to_0_6() {
        // docs/method.md §6: sqrt(g (h + H)) is within 1 % of third order
        // for ε <= 0.6.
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
