//! Kernels, neighbour search and operators on fields with exact derivatives.

use mps_core::{GradientForm, Kernel, LatticeConstants, NeighbourList, Operators, Radii, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const KERNELS: [Kernel; 2] = [Kernel::QuarticSpline, Kernel::Koshizuka1996];
const RADII: [Radii; 3] = [
    Radii {
        number_density: 2.1,
        laplacian: 4.0,
    },
    Radii {
        number_density: 2.1,
        laplacian: 3.1,
    },
    Radii {
        number_density: 3.1,
        laplacian: 3.1,
    },
];

/// A (2k+1)² square lattice of spacing l0 centred on the origin; index of the centre.
fn lattice(k: i64, l0: f64) -> (Vec<Vec2>, usize) {
    let mut pos = Vec::new();
    let mut centre = 0;
    for iy in -k..=k {
        for ix in -k..=k {
            if ix == 0 && iy == 0 {
                centre = pos.len();
            }
            pos.push(Vec2::new(ix as f64 * l0, iy as f64 * l0));
        }
    }
    (pos, centre)
}

#[test]
fn kernel_contract() {
    for kernel in KERNELS {
        for re in [0.021, 0.031, 0.04] {
            assert_eq!(kernel.weight(re, re), 0.0, "{kernel:?}: w(r_e) = 0");
            assert_eq!(
                kernel.weight(1.5 * re, re),
                0.0,
                "{kernel:?}: w beyond r_e = 0"
            );
            for f in [1e-3, 0.1, 0.3, 0.5, 0.7, 0.9, 0.999] {
                let w = kernel.weight(f * re, re);
                assert!(
                    w > 0.0 && w.is_finite(),
                    "{kernel:?}: w({f} r_e) = {w} must be > 0"
                );
            }
            // Monotone decreasing inside the support.
            let ws: Vec<f64> = (1..100)
                .map(|k| kernel.weight(k as f64 * re / 100.0, re))
                .collect();
            assert!(
                ws.windows(2).all(|w| w[0] > w[1]),
                "{kernel:?} not decreasing"
            );
        }
        assert_eq!(Kernel::QuarticSpline.weight(0.0, 1.0), 1.0);
    }
}

/// `weight_sq` skips the square root beyond r_e: it must give the bits of
/// `weight(√r²)` everywhere, the last ulps around r_e included.
#[test]
fn the_squared_distance_weight_has_the_bits_of_the_weight() {
    for kernel in KERNELS {
        for re in [0.021, 0.031, 0.04] {
            let mut r2s: Vec<f64> = (0..=2000).map(|k| (k as f64 * 1e-3 * re).powi(2)).collect();
            // The floats next to r_e², where the two cut-offs could disagree.
            let mut x = re * re;
            for _ in 0..64 {
                x = x.next_down();
            }
            for _ in 0..128 {
                r2s.push(x);
                x = x.next_up();
            }
            for r2 in r2s {
                assert_eq!(
                    kernel.weight_sq(r2, re).to_bits(),
                    kernel.weight(r2.sqrt(), re).to_bits(),
                    "{kernel:?}, r_e = {re}, r² = {r2:e}"
                );
            }
        }
    }
}

#[test]
fn lattice_constants_equal_direct_sums() {
    let l0 = 0.01;
    let (pos, c) = lattice(6, l0);
    for kernel in KERNELS {
        for radii in RADII {
            let lat = LatticeConstants::new(kernel, l0, radii);
            let (mut n, mut n_lap, mut r2w) = (0.0, 0.0, 0.0);
            for (j, p) in pos.iter().enumerate() {
                if j == c {
                    continue;
                }
                let r = p.norm();
                n += kernel.weight(r, lat.re_n);
                let w = kernel.weight(r, lat.re_lap);
                n_lap += w;
                r2w += r * r * w;
            }
            assert!((lat.n0 - n).abs() < 1e-12 * n, "{kernel:?} {radii:?}: n0");
            assert!((lat.n0_lap - n_lap).abs() < 1e-12 * n_lap);
            assert!((lat.lambda - r2w / n_lap).abs() < 1e-12 * lat.lambda);
            assert!(lat.lambda > 0.0 && lat.lambda < lat.re_lap * lat.re_lap);
        }
    }
}

/// Brute-force neighbour sets.
fn naive(pos: &[Vec2], radius: f64) -> Vec<Vec<u32>> {
    (0..pos.len())
        .map(|i| {
            (0..pos.len())
                .filter(|&j| j != i && (pos[j] - pos[i]).norm() < radius)
                .map(|j| j as u32)
                .collect()
        })
        .collect()
}

fn check_against_oracle(pos: &[Vec2], radius: f64) {
    let mut nb = NeighbourList::new(radius, 0.0);
    nb.build(pos);
    let oracle = naive(pos, radius);
    for (i, want) in oracle.iter().enumerate() {
        assert_eq!(nb.of(i), &want[..], "particle {i}");
    }
    // With a skin, every true neighbour is still listed.
    let mut skinned = NeighbourList::new(radius, 0.3 * radius);
    skinned.build(pos);
    for (i, want) in oracle.iter().enumerate() {
        assert!(want.iter().all(|j| skinned.of(i).contains(j)));
    }
}

#[test]
fn neighbours_equal_naive_oracle_on_lattice_and_random_cloud() {
    let (pos, _) = lattice(12, 0.02);
    check_against_oracle(&pos, 0.031 * 2.0);
    check_against_oracle(&pos, 0.042);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cloud: Vec<Vec2> = (0..1500)
        .map(|_| Vec2::new(rng.random_range(-1.0..2.0), rng.random_range(0.0..0.5)))
        .collect();
    check_against_oracle(&cloud, 0.07);
    // Degenerate: all particles on one line, and a single particle.
    let line: Vec<Vec2> = (0..50).map(|i| Vec2::new(i as f64 * 0.01, 0.0)).collect();
    check_against_oracle(&line, 0.025);
    check_against_oracle(&[Vec2::new(0.3, 0.1)], 0.025);
}

#[test]
fn neighbour_list_is_identical_at_any_thread_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cloud: Vec<Vec2> = (0..5000)
        .map(|_| Vec2::new(rng.random_range(0.0..3.0), rng.random_range(0.0..1.0)))
        .collect();
    let build = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut nb = NeighbourList::new(0.05, 0.01);
            nb.build(&cloud);
            (nb.offsets.clone(), nb.indices.clone())
        })
    };
    assert_eq!(build(1), build(2));
}

#[test]
fn staleness_follows_the_skin() {
    let (mut pos, _) = lattice(5, 0.01);
    let mut nb = NeighbourList::new(0.021, 0.004);
    nb.build(&pos);
    pos[3].x += 0.0019;
    assert!(!nb.is_stale(&pos));
    pos[3].x += 0.0002;
    assert!(nb.is_stale(&pos));
    assert!(nb.update(&pos));
    assert!(!nb.is_stale(&pos));
}

fn ops_for(kernel: Kernel, l0: f64, radii: Radii) -> Operators {
    Operators::new(kernel, LatticeConstants::new(kernel, l0, radii))
}

#[test]
fn operators_are_exact_on_a_full_lattice() {
    let l0 = 0.02;
    let (pos, _) = lattice(12, l0);
    for kernel in KERNELS {
        for radii in RADII {
            let ops = ops_for(kernel, l0, radii);
            let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
            nb.build(&pos);
            let (a, b, c) = (1.5, -2.0, 0.75);
            let linear: Vec<f64> = pos.iter().map(|p| a + b * p.x + c * p.y).collect();
            let r2: Vec<f64> = pos.iter().map(|p| p.norm_squared()).collect();
            let xy: Vec<f64> = pos.iter().map(|p| p.x * p.y).collect();
            let interior =
                |p: &Vec2| p.x.abs().max(p.y.abs()) < 12.0 * l0 - ops.lattice.re_max() - 1e-9;
            let mut checked = 0;
            for i in (0..pos.len()).filter(|&i| interior(&pos[i])) {
                checked += 1;
                let n = ops.number_density(i, &pos, nb.of(i));
                assert!((n - ops.lattice.n0).abs() < 1e-12 * n);
                let g = ops.gradient(i, &pos, nb.of(i), GradientForm::Plain, false, |j| {
                    Some(linear[j])
                });
                assert!(
                    (g.x - b).abs() < 1e-9 && (g.y - c).abs() < 1e-9,
                    "{kernel:?} {radii:?}: ∇ = {g:?}"
                );
                let l = ops.laplacian(i, &r2, &pos, nb.of(i), |_| true);
                assert!(
                    (l - 4.0).abs() < 1e-9,
                    "{kernel:?} {radii:?}: ∇²(x²+y²) = {l}"
                );
                let l = ops.laplacian(i, &xy, &pos, nb.of(i), |_| true);
                assert!(l.abs() < 1e-9, "∇²(xy) = {l}");
            }
            assert!(checked > 50);
        }
    }
}

// Measured maxima (seed 42, ±0.1 l0, r_e = 3.1 l0): quartic ∇ 0.087, ∇² 0.57;
// classic ∇ 0.098, ∇² 0.55. The Laplacian is not consistent on a disordered
// cloud (its error does not vanish with l0), which is why it is the large one.
// Bounds are those figures plus about 15 %, so a change of the operators shows.
const BOUND_Q: (f64, f64) = (0.10, 0.66);
const BOUND_K: (f64, f64) = (0.115, 0.64);

#[test]
fn operators_on_a_perturbed_lattice_have_a_measured_bounded_error() {
    // Seeded ±10 % l0 perturbation; the errors are inconsistency of the
    // MPS operators off the lattice (they are not consistent there).
    let l0 = 0.02;
    let (mut pos, _) = lattice(14, l0);
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for p in pos.iter_mut() {
        *p += Vec2::new(rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)) * l0;
    }
    for kernel in KERNELS {
        let ops = ops_for(
            kernel,
            l0,
            Radii {
                number_density: 3.1,
                laplacian: 3.1,
            },
        );
        let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
        nb.build(&pos);
        let linear: Vec<f64> = pos.iter().map(|p| 2.0 * p.x - p.y).collect();
        let r2: Vec<f64> = pos.iter().map(|p| p.norm_squared()).collect();
        let (mut eg, mut el, mut k) = (0.0f64, 0.0f64, 0);
        for i in 0..pos.len() {
            if pos[i].x.abs().max(pos[i].y.abs()) > 9.0 * l0 {
                continue;
            }
            k += 1;
            let g = ops.gradient(i, &pos, nb.of(i), GradientForm::Plain, false, |j| {
                Some(linear[j])
            });
            eg = eg.max((g - Vec2::new(2.0, -1.0)).norm() / 5f64.sqrt());
            el = el.max((ops.laplacian(i, &r2, &pos, nb.of(i), |_| true) - 4.0).abs() / 4.0);
        }
        println!("{kernel:?}: perturbed lattice (±0.1 l0), {k} particles: max relative error ∇ {eg:.3}, ∇² {el:.3}");
        let (bg, bl) = match kernel {
            Kernel::QuarticSpline => (BOUND_Q.0, BOUND_Q.1),
            Kernel::Koshizuka1996 => (BOUND_K.0, BOUND_K.1),
        };
        assert!(eg < bg && el < bl, "{kernel:?}: ∇ {eg}, ∇² {el}");
        assert!(eg > 1e-4, "the perturbation must show an error");
    }
}

#[test]
fn minimum_value_gradient_is_repulsive_only() {
    let l0 = 0.02;
    let (pos, c) = lattice(6, l0);
    let ops = ops_for(Kernel::QuarticSpline, l0, Radii::default());
    let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
    nb.build(&pos);
    // A uniform field has zero gradient in both forms; a field lower at one
    // neighbour gives a gradient whose every term points away from it.
    let mut f = vec![10.0; pos.len()];
    let g = ops.gradient(c, &pos, nb.of(c), GradientForm::MinimumValue, false, |j| {
        Some(f[j])
    });
    assert!(g.norm() < 1e-12);
    let right = pos
        .iter()
        .position(|p| (p - Vec2::new(l0, 0.0)).norm() < 1e-12)
        .unwrap();
    f[right] = 5.0;
    let g = ops.gradient(c, &pos, nb.of(c), GradientForm::MinimumValue, false, |j| {
        Some(f[j])
    });
    // φ̂ = 5: all other neighbours push with (10 − 5) > 0, symmetric except the
    // missing right term, so the gradient points left (−x).
    assert!(g.x < 0.0 && g.y.abs() < 1e-9, "{g:?}");
}

#[test]
fn corrected_gradient_is_exact_at_a_free_surface() {
    // Keep only the lower half-plane (y ≤ 0): a truncated neighbourhood as at
    // a free surface. The plain sum is then off by about half in y; the
    // corrected one is exact for a linear field.
    let l0 = 0.02;
    let (full, _) = lattice(8, l0);
    let pos: Vec<Vec2> = full.into_iter().filter(|p| p.y <= 1e-12).collect();
    let c = pos.iter().position(|p| p.norm() < 1e-12).unwrap();
    let ops = ops_for(Kernel::QuarticSpline, l0, Radii::default());
    let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
    nb.build(&pos);
    let f: Vec<f64> = pos.iter().map(|p| 3.0 * p.x - 9810.0 * p.y).collect();
    let exact = Vec2::new(3.0, -9810.0);
    let plain = ops.gradient(c, &pos, nb.of(c), GradientForm::Plain, false, |j| {
        Some(f[j])
    });
    let corrected = ops.gradient(c, &pos, nb.of(c), GradientForm::Plain, true, |j| Some(f[j]));
    println!("half-plane ∇: plain {plain:?}, corrected {corrected:?}, exact {exact:?}");
    assert!(
        (plain.y / exact.y - 0.5).abs() < 0.05,
        "plain y ratio {}",
        plain.y / exact.y
    );
    assert!((corrected - exact).norm() < 1e-9 * exact.norm());
}

/// The shifting's Taylor step takes both velocity components' corrected
/// gradients in one pass: the bits of two scalar calls, on a perturbed
/// lattice with edges (one-sided neighbourhoods) and a nonlinear field, and
/// exact for a linear field at a free surface.
#[test]
fn the_vector_gradient_has_the_bits_of_two_scalar_ones() {
    let l0 = 0.02;
    let (mut pos, _) = lattice(8, l0);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for p in pos.iter_mut() {
        *p += Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)) * l0;
    }
    let u: Vec<Vec2> = pos
        .iter()
        .map(|p| Vec2::new((40.0 * p.x).sin() + p.y, p.x * p.y - 3.0 * p.x))
        .collect();
    for kernel in KERNELS {
        let ops = ops_for(kernel, l0, Radii::default());
        let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.1 * l0);
        nb.build(&pos);
        // Every third particle does not take part, as dummies do not.
        let value = |j: usize| (j % 3 != 1).then(|| u[j]);
        for i in (0..pos.len()).filter(|i| i % 3 != 1) {
            let (gx, gy) = ops.corrected_gradient_vec(i, &pos, nb.of(i), value);
            for (c, g) in [(0, gx), (1, gy)] {
                let one = ops.gradient(i, &pos, nb.of(i), GradientForm::Plain, true, |j| {
                    value(j).map(|v| v[c])
                });
                assert_eq!(
                    [g.x.to_bits(), g.y.to_bits()],
                    [one.x.to_bits(), one.y.to_bits()],
                    "{kernel:?}, particle {i}, component {c}"
                );
            }
        }
    }
    let (full, _) = lattice(8, l0);
    let half: Vec<Vec2> = full.into_iter().filter(|p| p.y <= 1e-12).collect();
    let c = half.iter().position(|p| p.norm() < 1e-12).unwrap();
    let ops = ops_for(Kernel::QuarticSpline, l0, Radii::default());
    let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
    nb.build(&half);
    let lin = |p: &Vec2| Vec2::new(3.0 * p.x - 2.0 * p.y, 0.5 * p.x + 7.0 * p.y);
    let (gx, gy) = ops.corrected_gradient_vec(c, &half, nb.of(c), |j| Some(lin(&half[j])));
    assert!((gx - Vec2::new(3.0, -2.0)).norm() < 1e-9, "{gx:?}");
    assert!((gy - Vec2::new(0.5, 7.0)).norm() < 1e-9, "{gy:?}");
}

/// The exact projection rests on G = −Dᵀ: Σ_i p_i (D u)_i = −Σ_i u_i·(G p)_i
/// for any p and u, with D the divergence of `docs/method.md` §2.4 and G the symmetric
/// gradient, on any cloud (here a perturbed lattice with its edges, where
/// the neighbourhoods are one-sided). Equal up to round-off.
#[test]
fn symmetric_gradient_is_the_negative_adjoint_of_the_divergence() {
    let l0 = 0.02;
    let (mut pos, _) = lattice(8, l0);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for r in pos.iter_mut() {
        *r += Vec2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)) * l0;
    }
    let p: Vec<f64> = pos.iter().map(|_| rng.random_range(-1.0..1.0)).collect();
    let u: Vec<Vec2> = pos
        .iter()
        .map(|_| Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
        .collect();
    for kernel in KERNELS {
        let ops = ops_for(kernel, l0, Radii::default());
        let mut nb = NeighbourList::new(ops.lattice.re_max(), 0.0);
        nb.build(&pos);
        let (mut pd, mut ug, mut scale) = (0.0, 0.0, 0.0);
        for i in 0..pos.len() {
            let d = mps_core::ppe::divergence(i, &u, &pos, nb.of(i), &ops);
            let g = ops.gradient(i, &pos, nb.of(i), GradientForm::Symmetric, false, |j| {
                Some(p[j])
            });
            pd += p[i] * d;
            ug += u[i].dot(&g);
            scale += (p[i] * d).abs() + u[i].dot(&g).abs();
        }
        println!("{kernel:?}: Σ p D u = {pd:.6e}, −Σ u·G p = {:.6e}", -ug);
        assert!(
            (pd + ug).abs() < 1e-12 * scale,
            "{kernel:?}: Σ p D u = {pd:e} but −Σ u·G p = {:e}",
            -ug
        );
    }
}
