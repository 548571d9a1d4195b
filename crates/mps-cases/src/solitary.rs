//! The solitary wave of `docs/method.md` §6: elevation η(x) of either
//! width, the velocity fields of the initial condition, and the celerity.
//!
//! One home for the formulas, used by the scene builder (the initial
//! condition) and by the verification suite (the analytical reference).

use crate::scene::{SolitaryProfile, SolitaryVelocity};

/// A solitary wave of height H on still water of depth h, crest at x0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolitaryWave {
    /// Still-water depth h, m.
    pub depth: f64,
    /// Wave height H above still water, m.
    pub height: f64,
    /// Crest position x0, m.
    pub crest_x: f64,
    /// The width of the sech² profile.
    pub profile: SolitaryProfile,
}

impl SolitaryWave {
    /// The first-order (Boussinesq) wave of height H on depth h, crest at x0.
    pub fn first_order(depth: f64, height: f64, crest_x: f64) -> Self {
        Self {
            depth,
            height,
            crest_x,
            profile: SolitaryProfile::FirstOrder,
        }
    }

    /// Length scale k of the sech² profile, m: sqrt(4 h³ / (3 H)) to first
    /// order, sqrt(4 h² (h + H) / (3 H)) for Serre's wave, and 1/α of the
    /// third-order wave, α h = sqrt(3ε/4) (1 − 5ε/8 + 71ε²/128) (method §6).
    pub fn length_scale(&self) -> f64 {
        let (h, big_h) = (self.depth, self.height);
        match self.profile {
            SolitaryProfile::FirstOrder => (4.0 * h * h * h / (3.0 * big_h)).sqrt(),
            SolitaryProfile::Serre => (4.0 * h * h * (h + big_h) / (3.0 * big_h)).sqrt(),
            SolitaryProfile::ThirdOrder => {
                let e = big_h / h;
                h / ((0.75 * e).sqrt() * (1.0 - 0.625 * e + 71.0 / 128.0 * e * e))
            }
        }
    }

    /// Slope dη/dx, m/m: −2 η tanh((x − x0) / k) / k for a sech² profile.
    pub fn slope(&self, x: f64) -> f64 {
        let k = self.length_scale();
        let t = ((x - self.crest_x) / k).tanh();
        match self.profile {
            SolitaryProfile::FirstOrder | SolitaryProfile::Serre => -2.0 * self.eta(x) * t / k,
            SolitaryProfile::ThirdOrder => {
                // d/dξ of s², s²t², s⁴t² with ds/dξ = −s t, dt/dξ = s².
                let s2 = 1.0 - t * t;
                let (a, b) = self.third_order_coefficients();
                let e = self.height / self.depth;
                self.depth / k
                    * (-2.0 * e * s2 * t
                        + a * 2.0 * s2 * t * (s2 - t * t)
                        + b * 2.0 * s2 * s2 * t * (s2 - 2.0 * t * t))
            }
        }
    }

    /// The third-order profile's coefficients (a, b) of s² t² and s⁴ t²:
    /// η/h = ε s² + a s² t² + b s⁴ t², a = −(3/4) ε² + (5/8) ε³,
    /// b = −(101/80) ε³.
    fn third_order_coefficients(&self) -> (f64, f64) {
        let e = self.height / self.depth;
        (-0.75 * e * e + 0.625 * e * e * e, -101.0 / 80.0 * e * e * e)
    }

    /// Elevation η(x) above still water, m: H / cosh²((x − x0) / k) for a
    /// sech² profile; the third-order wave adds its corrections (method §6).
    pub fn eta(&self, x: f64) -> f64 {
        let c = ((x - self.crest_x) / self.length_scale()).cosh();
        match self.profile {
            SolitaryProfile::FirstOrder | SolitaryProfile::Serre => self.height / (c * c),
            SolitaryProfile::ThirdOrder => {
                let s2 = 1.0 / (c * c);
                let t2 = 1.0 - s2;
                let (a, b) = self.third_order_coefficients();
                self.height * s2 + self.depth * (a * s2 * t2 + b * s2 * s2 * t2)
            }
        }
    }

    /// Distance from the crest at which η falls to `fraction` of H, m:
    /// k acosh(1 / sqrt(fraction)) for a sech² profile (acosh(10) k for 1 %,
    /// docs/method.md §7.5); bisection on η for the third-order one.
    pub fn tail_distance(&self, fraction: f64) -> f64 {
        let k = self.length_scale();
        let sech2 = k * (1.0 / fraction.sqrt()).acosh();
        if self.profile != SolitaryProfile::ThirdOrder {
            return sech2;
        }
        // η is monotone in |x − x0| and below the sech² of height H there.
        let (mut lo, mut hi) = (0.0, sech2);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.eta(self.crest_x + mid) > fraction * self.height {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }

    /// Celerity, m/s, for gravity `g` (m/s²): the long-wave c = sqrt(g (h + H))
    /// of the sech² profiles, the third-order c / sqrt(g h) = 1 + ε/2 −
    /// 3ε²/20 + 3ε³/56 of the third-order wave.
    pub fn celerity(&self, g: f64) -> f64 {
        match self.profile {
            SolitaryProfile::FirstOrder | SolitaryProfile::Serre => {
                (g * (self.depth + self.height)).sqrt()
            }
            SolitaryProfile::ThirdOrder => {
                let e = self.height / self.depth;
                (g * self.depth).sqrt() * (1.0 + 0.5 * e - 0.15 * e * e + 3.0 / 56.0 * e * e * e)
            }
        }
    }

    /// The paper's horizontal velocity u = (η / h) sqrt(g h), m/s.
    pub fn velocity_paper(&self, g: f64, x: f64) -> f64 {
        let h = self.depth;
        self.eta(x) / h * (g * h).sqrt()
    }

    /// The permanent-form (mass-consistent) horizontal velocity
    /// u = c η / (h + η), m/s: mass conservation in the frame moving with
    /// the crest.
    pub fn velocity_permanent_form(&self, g: f64, x: f64) -> f64 {
        let eta = self.eta(x);
        self.celerity(g) * eta / (self.depth + eta)
    }

    /// The velocity (u, v) of `field` at (x, y), m/s, y above the bed's
    /// wall row (the height from which h is counted).
    pub fn velocity(&self, field: SolitaryVelocity, g: f64, x: f64, y: f64) -> (f64, f64) {
        match field {
            SolitaryVelocity::Paper => (self.velocity_paper(g, x), 0.0),
            SolitaryVelocity::MassConsistent => (self.velocity_permanent_form(g, x), 0.0),
            SolitaryVelocity::DivergenceFree => {
                // ∂u/∂x + ∂v/∂y = 0 with v = 0 on the bed; at the surface
                // v = (u − c) dη/dx, the kinematic condition of a wave of
                // permanent form (method §6).
                let (h, eta) = (self.depth, self.eta(x));
                let du_dx = self.celerity(g) * h * self.slope(x) / ((h + eta) * (h + eta));
                (self.velocity_permanent_form(g, x), -y * du_dx)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WAVE: SolitaryWave = SolitaryWave {
        depth: 0.5,
        height: 0.2,
        crest_x: 2.0,
        profile: SolitaryProfile::FirstOrder,
    };

    #[test]
    fn the_crest_is_at_x0_and_the_half_height_at_k_acosh_sqrt2() {
        assert_eq!(WAVE.eta(2.0), 0.2);
        let half = WAVE.length_scale() * 2f64.sqrt().acosh();
        assert!((WAVE.eta(2.0 + half) - 0.1).abs() < 1e-12);
        assert!((WAVE.eta(2.0 - half) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_tail_distance_of_one_percent_is_acosh_10_over_k() {
        // k = sqrt(3 H / (4 h³)) in the closed form; length_scale is 1 / k.
        let k = (3.0 * 0.2 / (4.0 * 0.5f64.powi(3))).sqrt();
        let d = WAVE.tail_distance(0.01);
        assert!((d - 10f64.acosh() / k).abs() < 1e-12, "{d}");
        assert!((WAVE.eta(2.0 + d) - 0.002).abs() < 1e-12);
        assert!((WAVE.eta(2.0 - d) - 0.002).abs() < 1e-12);
    }

    #[test]
    fn the_two_velocities_differ_by_sqrt_1_plus_h_over_h_at_the_crest() {
        let g = 9.81;
        let paper = WAVE.velocity(SolitaryVelocity::Paper, g, 2.0, 0.3).0;
        let permanent = WAVE
            .velocity(SolitaryVelocity::MassConsistent, g, 2.0, 0.3)
            .0;
        assert!((paper / permanent - (1.0f64 + 0.2 / 0.5).sqrt()).abs() < 1e-12);
        assert!((WAVE.celerity(g) - (g * 0.7).sqrt()).abs() < 1e-15);
    }

    const PROFILES: [SolitaryProfile; 3] = [
        SolitaryProfile::FirstOrder,
        SolitaryProfile::Serre,
        SolitaryProfile::ThirdOrder,
    ];

    #[test]
    fn the_slope_is_the_derivative_of_eta() {
        for profile in PROFILES {
            let wave = SolitaryWave { profile, ..WAVE };
            for x in [0.5, 1.7, 2.0, 2.4, 3.9] {
                let d = 1e-6;
                let fd = (wave.eta(x + d) - wave.eta(x - d)) / (2.0 * d);
                assert!(
                    (wave.slope(x) - fd).abs() < 1e-8,
                    "{profile:?} {x}: {} {fd}",
                    wave.slope(x)
                );
            }
        }
    }

    #[test]
    fn every_profile_peaks_at_h_on_the_crest_and_its_tail_distance_is_where_eta_is_that_fraction() {
        for profile in PROFILES {
            let wave = SolitaryWave { profile, ..WAVE };
            assert!((wave.eta(2.0) - 0.2).abs() < 1e-15, "{profile:?}");
            for fraction in [0.5, 0.01] {
                let d = wave.tail_distance(fraction);
                for x in [2.0 + d, 2.0 - d] {
                    let rel = wave.eta(x) / (fraction * 0.2) - 1.0;
                    assert!(rel.abs() < 1e-9, "{profile:?} {fraction}: {rel}");
                }
            }
        }
    }

    #[test]
    fn the_third_order_wave_has_grimshaws_celerity_and_the_closed_form_volume() {
        let wave = SolitaryWave {
            profile: SolitaryProfile::ThirdOrder,
            ..WAVE
        };
        let (g, h, e): (f64, f64, f64) = (9.81, 0.5, 0.4);
        let c = (g * h).sqrt() * (1.0 + e / 2.0 - 3.0 / 20.0 * e * e + 3.0 / 56.0 * e * e * e);
        assert!((wave.celerity(g) - c).abs() < 1e-14);
        // ∫ s² dξ = 2, ∫ s² t² dξ = 2/3, ∫ s⁴ t² dξ = 4/15 over the line, so
        // ∫ η dx = (h / α) (2ε − ε²/2 + ε³ (5/12 − 101/300)).
        let closed = h
            * wave.length_scale()
            * (2.0 * e - 0.5 * e * e + e * e * e * (5.0 / 12.0 - 101.0 / 300.0));
        let (a, b, n) = (2.0 - 40.0, 2.0 + 40.0, 400_000);
        let dx = (b - a) / n as f64;
        let sum: f64 = (0..n).map(|i| wave.eta(a + (i as f64 + 0.5) * dx)).sum();
        assert!(
            (sum * dx / closed - 1.0).abs() < 1e-9,
            "{} {closed}",
            sum * dx
        );
        // Serre's wave of the same height holds 2 H k: some 9 % more.
        let serre = SolitaryWave {
            profile: SolitaryProfile::Serre,
            ..WAVE
        };
        let ratio = closed / (2.0 * 0.2 * serre.length_scale());
        assert!((0.90..0.93).contains(&ratio), "{ratio}");
    }

    #[test]
    fn serres_wave_is_wider_by_sqrt_1_plus_h_over_h() {
        let serre = SolitaryWave {
            profile: SolitaryProfile::Serre,
            ..WAVE
        };
        let ratio = serre.length_scale() / WAVE.length_scale();
        assert!(
            (ratio - (1.0f64 + 0.2 / 0.5).sqrt()).abs() < 1e-12,
            "{ratio}"
        );
    }

    #[test]
    fn the_divergence_free_field_has_no_divergence_and_follows_the_surface() {
        let g = 9.81;
        for profile in PROFILES {
            let wave = SolitaryWave { profile, ..WAVE };
            let field = |x, y| wave.velocity(SolitaryVelocity::DivergenceFree, g, x, y);
            let d = 1e-6;
            for x in [1.1, 1.8, 2.0, 2.3, 3.0] {
                for y in [0.0, 0.1, 0.45] {
                    let div = (field(x + d, y).0 - field(x - d, y).0) / (2.0 * d)
                        + (field(x, y + d).1 - field(x, y - d).1) / (2.0 * d);
                    assert!(div.abs() < 1e-7, "{profile:?} ({x}, {y}): {div}");
                }
                assert_eq!(field(x, 0.0).1, 0.0);
                // At the surface the flow is tangent to it in the frame
                // moving at c: v = (u − c) dη/dx.
                let (u, v) = field(x, wave.depth + wave.eta(x));
                let kinematic = (u - wave.celerity(g)) * wave.slope(x);
                assert!(
                    (v - kinematic).abs() < 1e-12,
                    "{profile:?} {x}: {v} {kinematic}"
                );
            }
        }
    }
}
