//! Probes: pure functions from the particle state to observables.
//!
//! Elevations are measured above a still-water level passed in (the
//! lattice level of the scene, [`crate::Scene::still_level`]); positions are
//! in m, pressures in Pa, energies in J per metre of depth (the 2D model is
//! a slice of unit depth).
//!
//! The free surface is taken as the top of the **main body**: the largest
//! group of fluid particles connected by pairs closer than
//! [`MAIN_BODY_LINK`] l0 ([`main_body`]). Droplets and particles thrown into
//! the air are not part of it, so they neither raise a crest nor a run-up.

use std::collections::HashMap;

use mps_core::{Kernel, Kind, Particles, StepRecord, Vec2};
use serde::Serialize;

use crate::scene::PressureEstimator;

/// Link distance of the main body, in units of l0: two fluid particles
/// closer than this are connected. 1.5 l0 joins lattice neighbours along the
/// axes (l0) and diagonals (1.41 l0) with a margin for the particle
/// disorder of a running flow, and leaves a gap of one missing particle open.
pub const MAIN_BODY_LINK: f64 = 1.5;

/// Indices of all fluid particles, in order.
pub fn fluid(p: &Particles) -> Vec<usize> {
    p.fluid_indices().collect()
}

/// Connected groups of fluid particles: i and j are linked when
/// |r_i − r_j| < `link` (m). Groups are sorted largest first (ties: the one
/// holding the lowest index first); indices in a group are ascending.
pub fn fluid_groups(p: &Particles, link: f64) -> Vec<Vec<usize>> {
    let idx = fluid(p);
    if idx.is_empty() || link <= 0.0 {
        return idx.into_iter().map(|i| vec![i]).collect();
    }
    let cell = |v: &Vec2| ((v.x / link).floor() as i64, (v.y / link).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, &i) in idx.iter().enumerate() {
        grid.entry(cell(&p.pos[i])).or_default().push(k);
    }
    let mut parent: Vec<usize> = (0..idx.len()).collect();
    fn find(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    let link2 = link * link;
    for (k, &i) in idx.iter().enumerate() {
        let (cx, cy) = cell(&p.pos[i]);
        for dx in -1..=1 {
            for dy in -1..=1 {
                let Some(members) = grid.get(&(cx + dx, cy + dy)) else {
                    continue;
                };
                for &m in members {
                    if m <= k {
                        continue;
                    }
                    if (p.pos[idx[m]] - p.pos[i]).norm_squared() < link2 {
                        let (a, b) = (find(&mut parent, k), find(&mut parent, m));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for (k, &i) in idx.iter().enumerate() {
        let r = find(&mut parent, k);
        groups.entry(r).or_default().push(i);
    }
    let mut out: Vec<Vec<usize>> = groups.into_values().collect();
    out.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    out
}

/// The main body: the largest group of [`fluid_groups`] with link
/// [`MAIN_BODY_LINK`] `l0` (empty when there is no fluid).
pub fn main_body(p: &Particles, l0: f64) -> Vec<usize> {
    fluid_groups(p, MAIN_BODY_LINK * l0)
        .into_iter()
        .next()
        .unwrap_or_default()
}

/// One column of the free-surface profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SurfacePoint {
    /// Column centre x = i l0, m.
    pub x: f64,
    /// Elevation η of the column's top particle above the still-water
    /// level, m.
    pub eta: f64,
}

/// Free-surface profile η(x): the particles `selection` (typically
/// [`main_body`]) are binned into columns of width l0 centred on x = i l0
/// (the initial lattice columns), and each column's η is the largest y in
/// it minus `still_level`. Columns are returned by increasing x; empty
/// columns are absent.
pub fn surface_profile(
    p: &Particles,
    selection: &[usize],
    l0: f64,
    still_level: f64,
) -> Vec<SurfacePoint> {
    let mut top: HashMap<i64, f64> = HashMap::new();
    for &i in selection {
        let c = (p.pos[i].x / l0).round() as i64;
        let y = p.pos[i].y;
        top.entry(c).and_modify(|t| *t = t.max(y)).or_insert(y);
    }
    let mut cols: Vec<(i64, f64)> = top.into_iter().collect();
    cols.sort_by_key(|c| c.0);
    cols.into_iter()
        .map(|(c, y)| SurfacePoint {
            x: c as f64 * l0,
            eta: y - still_level,
        })
        .collect()
}

/// The crest of a wave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crest {
    /// Crest position x, m.
    pub x: f64,
    /// Crest height above still water, m.
    pub height: f64,
}

/// The crest of a profile ([`surface_profile`]): the highest column, refined
/// by the parabola through it and its two neighbour columns (both present
/// and l0 away): with η₋, η₀, η₊ at x₀ − l0, x₀, x₀ + l0 and
/// d = η₋ − 2η₀ + η₊ < 0, the vertex is at
/// x = x₀ + l0 (η₋ − η₊) / (2d), height η₀ − (η₋ − η₊)² / (8d).
/// When several adjacent columns share the top value (a flat crest of the
/// lattice: rows are l0 apart), the crest is the middle of that plateau at
/// its height. Without both neighbours, or when the three points are not
/// concave, the top column itself is returned. None for an empty profile.
pub fn crest(profile: &[SurfacePoint], l0: f64) -> Option<Crest> {
    let (k, top) = profile
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.eta.total_cmp(&b.1.eta).then(b.0.cmp(&a.0)))?;
    let plain = Crest {
        x: top.x,
        height: top.eta,
    };
    let adjacent = |a: f64, b: f64| ((b - a) - l0).abs() < 1e-6 * l0;
    // A plateau of equal tops starting at k (the first maximum).
    let level = top.eta - 1e-9 * l0.max(top.eta.abs());
    let mut end = k;
    while end + 1 < profile.len()
        && profile[end + 1].eta >= level
        && adjacent(profile[end].x, profile[end + 1].x)
    {
        end += 1;
    }
    if end > k {
        return Some(Crest {
            x: 0.5 * (profile[k].x + profile[end].x),
            height: top.eta,
        });
    }
    if k == 0 || k + 1 >= profile.len() {
        return Some(plain);
    }
    let (left, right) = (profile[k - 1], profile[k + 1]);
    if !adjacent(left.x, top.x) || !adjacent(top.x, right.x) {
        return Some(plain);
    }
    let d = left.eta - 2.0 * top.eta + right.eta;
    if d >= 0.0 {
        return Some(plain);
    }
    let s = left.eta - right.eta;
    Some(Crest {
        x: top.x + l0 * s / (2.0 * d),
        height: top.eta - s * s / (8.0 * d),
    })
}

/// The crest of a ragged profile: the 3-point rule of [`crest`] made robust
/// to the column-to-column noise of a particle surface.
///
/// 1. η is smoothed by a running median over `half_width` columns on each
///    side (a median ignores isolated spikes and dips), and the column k*
///    of the largest median is taken (ties: the largest running mean, then
///    the middle of a run of equal columns, as on a flat lattice crest);
/// 2. the parabola η ≈ a + b (x − x_k*) + c (x − x_k*)² is fitted by least
///    squares to the (unsmoothed) columns within `half_width` l0 of x_k*;
///    with c < 0 the crest is its vertex, x = x_k* − b / (2c) (kept inside
///    the window) and height a − b² / (4c).
///
/// Exact for a parabolic crest; `half_width = 0` (or fewer than three
/// columns, or a window that is not concave) falls back to [`crest`] on the
/// window. None for an empty profile.
pub fn crest_fit(profile: &[SurfacePoint], l0: f64, half_width: usize) -> Option<Crest> {
    if half_width == 0 || profile.len() < 3 {
        return crest(profile, l0);
    }
    let n = profile.len();
    // (running median, running mean) of each column: the median decides,
    // the mean breaks its ties.
    let smooth: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let (lo, hi) = (k.saturating_sub(half_width), (k + half_width).min(n - 1));
            let mut v: Vec<f64> = profile[lo..=hi].iter().map(|p| p.eta).collect();
            v.sort_by(f64::total_cmp);
            let m = v.len() / 2;
            let median = if v.len() % 2 == 1 {
                v[m]
            } else {
                0.5 * (v[m - 1] + v[m])
            };
            (median, v.iter().sum::<f64>() / v.len() as f64)
        })
        .collect();
    let best = (0..n).max_by(|&a, &b| {
        (smooth[a].0.total_cmp(&smooth[b].0))
            .then(smooth[a].1.total_cmp(&smooth[b].1))
            .then(b.cmp(&a))
    })?;
    // A run of equal values (a flat lattice crest): its middle column.
    let tied = |j: usize| {
        (smooth[j].0 - smooth[best].0).abs() <= 1e-12 * l0
            && (smooth[j].1 - smooth[best].1).abs() <= 1e-12 * l0
    };
    let mut last = best;
    while last + 1 < n && tied(last + 1) {
        last += 1;
    }
    let k = (best + last) / 2;
    let xc = profile[k].x;
    let reach = half_width as f64 * l0 * (1.0 + 1e-9);
    let window: Vec<SurfacePoint> = profile
        .iter()
        .copied()
        .filter(|p| (p.x - xc).abs() <= reach)
        .collect();
    // Normal equations of the least-squares parabola in s = (x − xc) / l0.
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for p in &window {
        let s = (p.x - xc) / l0;
        let basis = [1.0, s, s * s];
        for a in 0..3 {
            r[a] += basis[a] * p.eta;
            for b in 0..3 {
                m[a][b] += basis[a] * basis[b];
            }
        }
    }
    let det = det3(&m);
    if window.len() < 3 || det.abs() < 1e-12 {
        return crest(&window, l0);
    }
    let solve = |col: usize| {
        let mut mc = m;
        for (row, v) in mc.iter_mut().zip(r) {
            row[col] = v;
        }
        det3(&mc) / det
    };
    let (a, b, c) = (solve(0), solve(1), solve(2));
    // Not concave (or flat to round-off): no vertex to take.
    if c >= -1e-9 * (a.abs() + l0) {
        return crest(&window, l0);
    }
    let s = (-b / (2.0 * c)).clamp(-(half_width as f64), half_width as f64);
    Some(Crest {
        x: xc + s * l0,
        height: a + b * s + c * s * s,
    })
}

/// Wall run-up: the highest y of the particles `selection` (typically
/// [`main_body`]) whose distance from the wall column x = `wall_x` is at
/// most `band` (m; ~1.5 l0 takes the wall-adjacent fluid column), minus
/// `still_level`, m. None when no particle is in the band.
pub fn runup(
    p: &Particles,
    selection: &[usize],
    wall_x: f64,
    band: f64,
    still_level: f64,
) -> Option<f64> {
    selection
        .iter()
        .filter(|&&i| (p.pos[i].x - wall_x).abs() <= band)
        .map(|&i| p.pos[i].y)
        .max_by(f64::total_cmp)
        .map(|y| y - still_level)
}

/// Pressure at `point` (Pa) from the fluid and wall particles within
/// `radius` (m), weighted by the quartic spline w(r) = 1 − 6q² + 8q³ − 3q⁴,
/// q = r / radius; dummies are left out.
///
/// - [`PressureEstimator::KernelAverage`]: Σ w_j p_j / Σ w_j.
/// - [`PressureEstimator::LinearFit`]: the weighted least-squares plane
///   p ≈ a + b (x − x_p) + c (y − y_p); returns a. Falls back to the kernel
///   average when the neighbourhood cannot fix a plane (fewer than three
///   non-collinear particles).
///
/// None when no particle is within `radius`.
pub fn pressure_at(
    p: &Particles,
    point: Vec2,
    radius: f64,
    estimator: PressureEstimator,
) -> Option<f64> {
    // Moments of w, w·dx, w·dy (dx, dy scaled by the radius).
    let mut m = [[0.0f64; 3]; 3];
    let mut rhs = [0.0f64; 3];
    let r2max = radius * radius;
    for i in 0..p.len() {
        if !p.kind[i].has_pressure() {
            continue;
        }
        let d = p.pos[i] - point;
        let r2 = d.norm_squared();
        if r2 >= r2max {
            continue;
        }
        let w = Kernel::QuarticSpline.weight(r2.sqrt(), radius);
        let basis = [1.0, d.x / radius, d.y / radius];
        for a in 0..3 {
            rhs[a] += w * basis[a] * p.pressure[i];
            for b in 0..3 {
                m[a][b] += w * basis[a] * basis[b];
            }
        }
    }
    let sum_w = m[0][0];
    if sum_w <= 0.0 {
        return None;
    }
    let average = rhs[0] / sum_w;
    match estimator {
        PressureEstimator::KernelAverage => Some(average),
        PressureEstimator::LinearFit => {
            let det = det3(&m);
            if det.abs() <= 1e-9 * sum_w * sum_w * sum_w {
                return Some(average);
            }
            // Cramer's rule for the constant term.
            let mut m0 = m;
            for (row, r) in m0.iter_mut().zip(rhs) {
                row[0] = r;
            }
            Some(det3(&m0) / det)
        }
    }
}

fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Surge front: the largest x of the particles `selection` (typically
/// [`main_body`], so a detached jet does not count), m. None when empty.
pub fn surge_front(p: &Particles, selection: &[usize]) -> Option<f64> {
    selection.iter().map(|&i| p.pos[i].x).max_by(f64::total_cmp)
}

/// Kinetic and potential energy of the fluid, J per metre of depth:
/// (Σ ½ m |u|², Σ m g y) with m = ρ l0² the mass of a particle per metre
/// (y measured from the bed's wall row).
pub fn energy(p: &Particles, mass: f64, gravity: f64) -> (f64, f64) {
    p.fluid_indices().fold((0.0, 0.0), |(k, u), i| {
        (
            k + 0.5 * mass * p.vel[i].norm_squared(),
            u + mass * gravity * p.pos[i].y,
        )
    })
}

/// Particles of each kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct Counts {
    /// Fluid particles.
    pub fluid: usize,
    /// Wall particles.
    pub wall: usize,
    /// Dummy particles.
    pub dummy: usize,
}

/// Counts by kind.
pub fn counts(p: &Particles) -> Counts {
    let mut c = Counts::default();
    for k in &p.kind {
        match k {
            Kind::Fluid => c.fluid += 1,
            Kind::Wall => c.wall += 1,
            Kind::Dummy => c.dummy += 1,
        }
    }
    c
}

/// The global figures of one moment of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GlobalSample {
    /// Time, s.
    pub time: f64,
    /// Particles by kind.
    pub counts: Counts,
    /// Fluid particles on the free surface (as flagged by the last step).
    pub surface: usize,
    /// Kinetic energy of the fluid, J/m.
    pub kinetic_energy: f64,
    /// Potential energy of the fluid, J/m (from y = 0).
    pub potential_energy: f64,
    /// Largest fluid speed, m/s.
    pub max_speed: f64,
    /// Δt of the last step, s (0 before the first).
    pub dt: f64,
    /// Courant number Δt V_max / l0 of the last step (0 before the first).
    pub courant: f64,
    /// PPE iterations of the last step (0 before the first, and for a
    /// direct solve).
    pub ppe_iterations: usize,
}

/// Global figures from the particles and, after a step, its record.
pub fn global(
    p: &Particles,
    time: f64,
    mass: f64,
    gravity: f64,
    record: Option<&StepRecord>,
) -> GlobalSample {
    let (kinetic_energy, potential_energy) = energy(p, mass, gravity);
    let surface = p
        .kind
        .iter()
        .zip(&p.surface)
        .filter(|(&k, &s)| k == Kind::Fluid && s)
        .count();
    let max_speed = p
        .fluid_indices()
        .map(|i| p.vel[i].norm())
        .fold(0.0, f64::max);
    GlobalSample {
        time,
        counts: counts(p),
        surface,
        kinetic_energy,
        potential_energy,
        max_speed,
        dt: record.map_or(0.0, |r| r.dt),
        courant: record.map_or(0.0, |r| r.courant),
        ppe_iterations: record.map_or(0, |r| r.ppe_iterations),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const L0: f64 = 0.1;

    fn push(p: &mut Particles, x: f64, y: f64, kind: Kind) -> usize {
        p.push(Vec2::new(x, y), Vec2::zeros(), kind);
        p.len() - 1
    }

    /// Columns i = 1..=n filled on the lattice up to `top(x)`.
    fn filled(n: i64, top: impl Fn(f64) -> f64) -> Particles {
        let mut p = Particles::new();
        for i in 1..=n {
            let x = i as f64 * L0;
            let mut k = 1;
            while k as f64 * L0 <= top(x) + 1e-9 {
                push(&mut p, x, k as f64 * L0, Kind::Fluid);
                k += 1;
            }
        }
        p
    }

    #[test]
    fn main_body_is_the_largest_connected_group() {
        let mut p = filled(10, |_| 0.5);
        let body_len = p.len();
        // A droplet of two particles 3 l0 above the surface, and a wall
        // particle (never part of a body).
        let d1 = push(&mut p, 0.5, 0.8, Kind::Fluid);
        let d2 = push(&mut p, 0.6, 0.8, Kind::Fluid);
        push(&mut p, 0.0, 0.0, Kind::Wall);
        let groups = fluid_groups(&p, MAIN_BODY_LINK * L0);
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[0].len(), body_len);
        assert_eq!(groups[1], vec![d1, d2]);
        let body = main_body(&p, L0);
        assert_eq!(body, (0..body_len).collect::<Vec<_>>());
        // A gap of two missing columns splits the body.
        let mut q = filled(3, |_| 0.3);
        for k in 1..=3 {
            push(&mut q, 0.6, k as f64 * L0, Kind::Fluid);
        }
        assert_eq!(fluid_groups(&q, MAIN_BODY_LINK * L0).len(), 2);
        assert!(main_body(&Particles::new(), L0).is_empty());
    }

    #[test]
    fn profile_is_the_top_of_each_column_above_still_water() {
        let p = filled(5, |x| 0.3 + if x > 0.25 { 0.2 } else { 0.0 });
        let prof = surface_profile(&p, &fluid(&p), L0, 0.3);
        assert_eq!(prof.len(), 5);
        for (k, s) in prof.iter().enumerate() {
            assert!((s.x - (k + 1) as f64 * L0).abs() < 1e-12);
            let want = if s.x > 0.25 { 0.2 } else { 0.0 };
            assert!((s.eta - want).abs() < 1e-9, "{s:?}");
        }
    }

    #[test]
    fn crest_recovers_the_vertex_of_a_parabola_between_columns() {
        // Tops on the parabola η = 0.3 − 2 (x − 0.537)², sampled at x = i l0.
        let (x0, a, b) = (0.537, 0.3, 2.0);
        let prof: Vec<SurfacePoint> = (1..10)
            .map(|i| {
                let x = i as f64 * L0;
                SurfacePoint {
                    x,
                    eta: a - b * (x - x0) * (x - x0),
                }
            })
            .collect();
        let c = crest(&prof, L0).unwrap();
        assert!((c.x - x0).abs() < 1e-12, "{c:?}");
        assert!((c.height - a).abs() < 1e-12, "{c:?}");
        // At the edge of the profile, or with a missing neighbour column,
        // the top column is returned.
        let edge = crest(&prof[..2], L0).unwrap();
        assert_eq!(edge.x, prof[1].x);
        let gappy = vec![prof[3], prof[4], prof[6]];
        assert_eq!(crest(&gappy, L0).unwrap().x, prof[4].x);
        assert!(crest(&[], L0).is_none());
    }

    #[test]
    fn crest_of_a_particle_wave() {
        // A solitary-like bump on the lattice: the tops are quantised to
        // rows, so the crest is a plateau; its middle is within half a
        // spacing of the true crest and its height within one spacing.
        let p = filled(40, |x| 1.0 + 0.5 / ((x - 2.03) / 0.6).cosh().powi(2));
        let prof = surface_profile(&p, &main_body(&p, L0), L0, 1.0);
        let c = crest(&prof, L0).unwrap();
        assert!((c.x - 2.03).abs() < 0.5 * L0, "{c:?}");
        assert!((c.height - 0.5).abs() <= L0 + 1e-9, "{c:?}");
        // A plateau of three columns: its middle.
        let flat: Vec<SurfacePoint> = [0.1, 0.3, 0.3, 0.3, 0.2]
            .iter()
            .enumerate()
            .map(|(i, &eta)| SurfacePoint {
                x: i as f64 * L0,
                eta,
            })
            .collect();
        let c = crest(&flat, L0).unwrap();
        assert!((c.x - 2.0 * L0).abs() < 1e-12 && c.height == 0.3, "{c:?}");
    }

    #[test]
    fn crest_fit_is_exact_for_a_parabola_and_robust_to_noise() {
        let (x0, a, b) = (2.537, 0.3, 0.5);
        let clean: Vec<SurfacePoint> = (1..50)
            .map(|i| {
                let x = i as f64 * L0;
                SurfacePoint {
                    x,
                    eta: (a - b * (x - x0) * (x - x0)).max(0.0),
                }
            })
            .collect();
        for w in [1, 3] {
            let c = crest_fit(&clean, L0, w).unwrap();
            assert!(
                (c.x - x0).abs() < 1e-9 && (c.height - a).abs() < 1e-9,
                "{w}: {c:?}"
            );
        }
        // Ragged: ±5 mm pseudo-random noise, and a spike 1 m from the
        // crest higher than the crest (a particle thrown up but linked).
        let mut noisy = clean.clone();
        let mut seed: u64 = 12345;
        for p in noisy.iter_mut() {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            p.eta += 0.01 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
        }
        noisy[34].eta += 0.32;
        let plain = crest(&noisy, L0).unwrap();
        assert!(
            (plain.x - x0).abs() > 0.2,
            "the 3-point rule follows the spike: {plain:?}"
        );
        let c = crest_fit(&noisy, L0, 3).unwrap();
        assert!((c.x - x0).abs() < 0.5 * L0, "{c:?}");
        assert!((c.height - a).abs() < 0.01, "{c:?}");
        assert_eq!(crest_fit(&noisy, L0, 0), Some(plain));
        // A flat crest of 13 equal columns (a quantised lattice top): its middle.
        let flat: Vec<SurfacePoint> = (0..40)
            .map(|i| SurfacePoint {
                x: i as f64 * L0,
                eta: if (10..23).contains(&i) { 0.2 } else { 0.1 },
            })
            .collect();
        let c = crest_fit(&flat, L0, 3).unwrap();
        assert!(
            (c.x - 1.6).abs() < 1e-9 && (c.height - 0.2).abs() < 1e-9,
            "{c:?}"
        );
        assert!(crest_fit(&[], L0, 3).is_none());
    }

    #[test]
    fn runup_is_the_highest_particle_next_to_the_wall() {
        // Water 0.5 deep, tank wall at x = 1.0 (columns 1..=9 are fluid),
        // the column next to the wall raised to 0.8.
        let mut p = filled(9, |x| if x > 0.85 { 0.8 } else { 0.5 });
        // A droplet high above the wall: not in the main body.
        push(&mut p, 0.9, 1.5, Kind::Fluid);
        let body = main_body(&p, L0);
        let r = runup(&p, &body, 1.0, 1.5 * L0, 0.5).unwrap();
        assert!((r - 0.3).abs() < 1e-9, "{r}");
        let all = runup(&p, &fluid(&p), 1.0, 1.5 * L0, 0.5).unwrap();
        assert!((all - 1.0).abs() < 1e-9, "{all}");
        let left = runup(&p, &body, 0.0, 1.5 * L0, 0.5).unwrap();
        assert!(left.abs() < 1e-9, "{left}");
        assert!(runup(&p, &body, 5.0, 1.5 * L0, 0.5).is_none());
    }

    /// Fluid above a bed wall row, with the hydrostatic p = ρ g (h − y).
    fn hydrostatic(h: f64) -> Particles {
        let mut p = Particles::new();
        for i in 0..=20 {
            let x = i as f64 * L0;
            push(&mut p, x, 0.0, Kind::Wall);
            push(&mut p, x, -L0, Kind::Dummy);
            let mut k = 1;
            while k as f64 * L0 <= h + 1e-9 {
                push(&mut p, x, k as f64 * L0, Kind::Fluid);
                k += 1;
            }
        }
        for i in 0..p.len() {
            p.pressure[i] = 1000.0 * 9.81 * (h - p.pos[i].y);
        }
        p
    }

    #[test]
    fn pressure_probe_on_a_hydrostatic_field() {
        let h = 1.0;
        let p = hydrostatic(h);
        let exact = |y: f64| 1000.0 * 9.81 * (h - y);
        let r = 2.5 * L0;
        // Inside the water the neighbourhood is symmetric: both estimators
        // are exact for the linear field.
        for est in [
            PressureEstimator::KernelAverage,
            PressureEstimator::LinearFit,
        ] {
            let v = pressure_at(&p, Vec2::new(1.0, 0.5), r, est).unwrap();
            assert!((v - exact(0.5)).abs() < 1e-6, "{est:?}: {v}");
        }
        // On the bed only the water above is seen (dummies are skipped):
        // the average reads low, the linear fit is exact.
        let avg =
            pressure_at(&p, Vec2::new(1.0, 0.0), r, PressureEstimator::KernelAverage).unwrap();
        let fit = pressure_at(&p, Vec2::new(1.0, 0.0), r, PressureEstimator::LinearFit).unwrap();
        assert!((fit - exact(0.0)).abs() < 1e-6, "{fit}");
        assert!(
            avg < exact(0.0) - 100.0 && avg > exact(0.0) - 1000.0 * 9.81 * r,
            "{avg}"
        );
        assert!(pressure_at(&p, Vec2::new(10.0, 10.0), r, PressureEstimator::LinearFit).is_none());
        // One particle only: the fit falls back to the average.
        let mut one = Particles::new();
        push(&mut one, 0.0, 0.0, Kind::Fluid);
        one.pressure[0] = 7.0;
        let v = pressure_at(&one, Vec2::new(0.01, 0.0), r, PressureEstimator::LinearFit);
        assert_eq!(v, Some(7.0));
    }

    #[test]
    fn surge_front_ignores_detached_particles() {
        let mut p = filled(10, |x| if x < 0.45 { 0.6 } else { 0.1 });
        push(&mut p, 2.0, 0.1, Kind::Fluid);
        let body = main_body(&p, L0);
        assert!((surge_front(&p, &body).unwrap() - 1.0).abs() < 1e-12);
        assert!((surge_front(&p, &fluid(&p)).unwrap() - 2.0).abs() < 1e-12);
        assert!(surge_front(&p, &[]).is_none());
    }

    #[test]
    fn energy_counts_and_global() {
        let mut p = Particles::new();
        push(&mut p, 0.0, 2.0, Kind::Fluid);
        push(&mut p, 1.0, 0.0, Kind::Fluid);
        push(&mut p, 1.0, -1.0, Kind::Wall);
        push(&mut p, 1.0, -2.0, Kind::Dummy);
        p.vel[1] = Vec2::new(3.0, 4.0);
        p.surface[0] = true;
        let (k, u) = energy(&p, 2.0, 10.0);
        assert!((k - 25.0).abs() < 1e-12 && (u - 40.0).abs() < 1e-12);
        let c = counts(&p);
        assert_eq!((c.fluid, c.wall, c.dummy), (2, 1, 1));
        let rec = StepRecord {
            dt: 1e-3,
            courant: 0.05,
            ppe_iterations: 12,
            ..Default::default()
        };
        let g = global(&p, 0.5, 2.0, 10.0, Some(&rec));
        assert_eq!(g.surface, 1);
        assert_eq!(g.ppe_iterations, 12);
        assert!((g.max_speed - 5.0).abs() < 1e-12);
        let g0 = global(&p, 0.0, 2.0, 10.0, None);
        assert_eq!((g0.dt, g0.ppe_iterations), (0.0, 0));
    }
}
