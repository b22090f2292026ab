//! Acceptance tests of the analytic view factors (Howell C-11/C-14 and their
//! corner-summation generalisation after Gross et al. 1981) and of the
//! passenger-cuboid view fractions of eq. (18): catalogue values,
//! reciprocity, summation over enclosures and tilings, the limit of an
//! infinite ceiling, and Monte-Carlo ray counts (cosine-weighted rays from
//! random points of the emitting faces, seeded ChaCha RNG).

use hvac_setpoint::comfort::view_factor::{
    AlignedRect, CeilingRect, Cuboid, Facing, HorizontalRect, Rect2, VerticalRect, cuboid_face_view_factors,
    cuboid_view_fraction, cuboid_view_fraction_to_panels, parallel_opposed, parallel_rectangles,
    perpendicular_common_edge, perpendicular_rectangles, perpendicular_rectangles_to_vertical, view_factor,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn rect2(x0_m: f64, x1_m: f64, y0_m: f64, y1_m: f64) -> Rect2 {
    Rect2 { x0_m, x1_m, y0_m, y1_m }
}

fn panel(x0_m: f64, x1_m: f64, y0_m: f64, y1_m: f64) -> CeilingRect {
    CeilingRect { x0_m, x1_m, y0_m, y1_m }
}

/// The paper's passenger: 0.25 m × 0.25 m × 1.7 m.
fn passenger(x_m: f64, y_m: f64) -> Cuboid {
    Cuboid {
        x_m,
        y_m,
        width_x_m: 0.25,
        depth_y_m: 0.25,
        height_m: 1.7,
    }
}

const CEILING_Z_M: f64 = 2.3;

#[test]
fn catalogue_values_for_unit_squares() {
    // Howell C-11: parallel, directly opposed unit squares 1 apart.
    let f = parallel_rectangles(&rect2(0.0, 1.0, 0.0, 1.0), &rect2(0.0, 1.0, 0.0, 1.0), 1.0);
    assert!((f - 0.1998).abs() < 1e-4, "{f}");
    assert!((f - parallel_opposed(1.0, 1.0, 1.0)).abs() < 1e-12);
    // Howell C-14: perpendicular unit squares sharing an edge.
    let wall = VerticalRect {
        x_m: 0.0,
        faces_plus_x: true,
        y0_m: 0.0,
        y1_m: 1.0,
        z0_m: 0.0,
        z1_m: 1.0,
    };
    let ceiling = HorizontalRect {
        rect: rect2(0.0, 1.0, 0.0, 1.0),
        z_m: 1.0,
        faces_up: false,
    };
    let f = perpendicular_rectangles(&wall, &ceiling);
    assert!((f - 0.2000).abs() < 1e-4, "{f}");
    assert!((f - perpendicular_common_edge(1.0, 1.0, 1.0)).abs() < 1e-12);
    println!(
        "C-11 unit squares: {:.6}, C-14 unit squares: {f:.6}",
        parallel_opposed(1.0, 1.0, 1.0)
    );
}

/// The six inner faces of a box x ∈ [0, a], y ∈ [0, b], z ∈ [0, c], fronts
/// facing inwards.
fn box_faces(a: f64, b: f64, c: f64) -> [AlignedRect; 6] {
    [
        AlignedRect::new(Facing::PlusX, 0.0, (0.0, b), (0.0, c)),
        AlignedRect::new(Facing::MinusX, a, (0.0, b), (0.0, c)),
        AlignedRect::new(Facing::PlusY, 0.0, (0.0, a), (0.0, c)),
        AlignedRect::new(Facing::MinusY, b, (0.0, a), (0.0, c)),
        AlignedRect::new(Facing::PlusZ, 0.0, (0.0, a), (0.0, b)),
        AlignedRect::new(Facing::MinusZ, c, (0.0, a), (0.0, b)),
    ]
}

#[test]
fn summation_rule_in_closed_boxes() {
    // Every face of a closed box sees the other five with Σ F = 1 (and
    // itself with 0): each parallel and each perpendicular case once.
    for (a, b, c) in [(1.0, 1.0, 1.0), (18.7, 2.5, 2.3), (0.25, 0.25, 1.7), (3.0, 0.1, 7.0)] {
        let faces = box_faces(a, b, c);
        for (i, fi) in faces.iter().enumerate() {
            let sum: f64 = faces.iter().map(|fj| view_factor(fi, fj)).sum();
            assert!((sum - 1.0).abs() < 1e-9, "box {a}×{b}×{c} face {i}: Σ F = {sum}");
            assert_eq!(view_factor(fi, fi), 0.0);
        }
    }
}

#[test]
fn reciprocity() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut r = |lo: f64, hi: f64| rng.gen_range(lo..hi);
    for _ in 0..200 {
        // Parallel, arbitrary offsets.
        let a = rect2(r(-2.0, 0.0), r(0.1, 2.0), r(-2.0, 0.0), r(0.1, 2.0));
        let b = rect2(r(-3.0, 1.0), r(1.1, 3.0), r(-1.0, 0.5), r(0.6, 4.0));
        let c = r(0.05, 3.0);
        let ab = a.area_m2() * parallel_rectangles(&a, &b, c);
        let ba = b.area_m2() * parallel_rectangles(&b, &a, c);
        assert!((ab - ba).abs() <= 1e-12 * (1.0 + ab.abs()), "{ab} {ba}");
        // Perpendicular in general position, receiver possibly straddling
        // the emitter's plane and the emitter possibly above the receiver.
        let wall = VerticalRect {
            x_m: r(-1.0, 1.0),
            faces_plus_x: r(0.0, 1.0) < 0.5,
            y0_m: r(-2.0, 0.0),
            y1_m: r(0.1, 2.0),
            z0_m: r(0.0, 1.0),
            z1_m: r(1.1, 2.5),
        };
        let floor_or_ceiling = HorizontalRect {
            rect: rect2(r(-3.0, 0.0), r(0.1, 3.0), r(-3.0, 1.0), r(1.1, 3.0)),
            z_m: r(0.0, 2.5),
            faces_up: r(0.0, 1.0) < 0.5,
        };
        let a_wall = (wall.y1_m - wall.y0_m) * (wall.z1_m - wall.z0_m);
        let wh = a_wall * perpendicular_rectangles(&wall, &floor_or_ceiling);
        let hw = floor_or_ceiling.rect.area_m2() * perpendicular_rectangles_to_vertical(&floor_or_ceiling, &wall);
        assert!((wh - hw).abs() <= 1e-12 * (1.0 + wh.abs()), "{wh} {hw}");
    }
}

#[test]
fn splitting_a_rectangle_sums_exactly() {
    let face = passenger(0.3, -0.2).faces()[1]; // the +x face
    let whole = panel(-0.7, 2.1, -1.3, 0.9).at_height(CEILING_Z_M);
    let f_whole = view_factor(&face, &whole);
    // Receiver split at arbitrary x and y, including exactly at the face's
    // plane x = 0.425 and its edge y = −0.325.
    for (xs, ys) in [(0.1, 0.4), (0.425, -0.325), (1.9, -1.2)] {
        let parts = [
            panel(-0.7, xs, -1.3, ys),
            panel(xs, 2.1, -1.3, ys),
            panel(-0.7, xs, ys, 0.9),
            panel(xs, 2.1, ys, 0.9),
        ];
        let sum: f64 = parts
            .iter()
            .map(|p| view_factor(&face, &p.at_height(CEILING_Z_M)))
            .sum();
        assert!((sum - f_whole).abs() < 1e-12, "{sum} vs {f_whole}");
    }
    // Emitter split: A·F of the parts add up to A·F of the whole.
    let a = rect2(0.0, 2.0, 0.0, 1.0);
    let b = rect2(0.5, 3.0, -1.0, 0.7);
    let whole = a.area_m2() * parallel_rectangles(&a, &b, 0.8);
    let halves = [rect2(0.0, 0.7, 0.0, 1.0), rect2(0.7, 2.0, 0.0, 1.0)];
    let sum: f64 = halves
        .iter()
        .map(|h| h.area_m2() * parallel_rectangles(h, &b, 0.8))
        .sum();
    assert!((sum - whole).abs() < 1e-12, "{sum} vs {whole}");
}

#[test]
fn cuboid_faces_to_a_tiled_ceiling_sum_to_the_whole() {
    let body = passenger(0.0, 0.0);
    let (x0, x1, y0, y1) = (-4.0, 5.0, -1.25, 1.25);
    let whole = panel(x0, x1, y0, y1);
    let f_whole = cuboid_face_view_factors(&body, &whole, CEILING_Z_M);
    // A 9 × 5 tiling whose cuts include the body's face planes ±0.125.
    let xs = [-4.0, -2.0, -0.5, -0.125, 0.125, 0.3, 1.0, 2.5, 4.0, 5.0];
    let ys = [-1.25, -0.6, -0.125, 0.125, 0.9, 1.25];
    let mut tiles = Vec::new();
    for wx in xs.windows(2) {
        for wy in ys.windows(2) {
            tiles.push(panel(wx[0], wx[1], wy[0], wy[1]));
        }
    }
    let mut sums = [0.0; 5];
    for t in &tiles {
        for (s, f) in sums.iter_mut().zip(cuboid_face_view_factors(&body, t, CEILING_Z_M)) {
            *s += f;
        }
    }
    for (i, (s, w)) in sums.iter().zip(f_whole).enumerate() {
        assert!((s - w).abs() < 1e-12, "face {i}: tiles {s} vs whole {w}");
    }
    let frac_tiles = cuboid_view_fraction_to_panels(&body, &tiles, CEILING_Z_M);
    let frac_whole = cuboid_view_fraction(&body, &whole, CEILING_Z_M);
    assert!((frac_tiles - frac_whole).abs() < 1e-12);
}

#[test]
fn person_under_an_infinite_ceiling() {
    let body = passenger(0.7, -0.4);
    let huge = panel(-1e4, 1e4, -1e4, 1e4);
    let f = cuboid_face_view_factors(&body, &huge, CEILING_Z_M);
    assert!((f[0] - 1.0).abs() < 1e-3, "top {}", f[0]);
    for (i, fi) in f.iter().enumerate().skip(1) {
        assert!((fi - 0.5).abs() < 1e-3, "side {i}: {fi}");
    }
    let a_top = 0.25 * 0.25;
    let a_sides = 4.0 * 0.25 * 1.7;
    let expect = (a_top + 0.5 * a_sides) / (a_top + a_sides);
    let got = cuboid_view_fraction(&body, &huge, CEILING_Z_M);
    assert!((got - expect).abs() < 1e-3, "{got} vs {expect}");
    println!(
        "infinite ceiling: top {:.6}, sides {:.6}; fraction {got:.6} (limit {expect:.6})",
        f[0], f[1]
    );
}

#[test]
fn clipping_and_degenerate_geometry() {
    let body = passenger(0.0, 0.0);
    // A panel wholly behind the +x face: that face sees none of it, the −x
    // face does.
    let behind = panel(-2.0, -0.125, -0.5, 0.5);
    let f = cuboid_face_view_factors(&body, &behind, CEILING_Z_M);
    assert_eq!(f[1], 0.0);
    assert!(f[2] > 0.0 && f[0] > 0.0);
    // A receiver straddling the emitter's plane counts only its front part.
    let face = body.faces()[1];
    let straddling = view_factor(&face, &panel(-1.0, 1.0, -0.3, 0.7).at_height(CEILING_Z_M));
    let front = view_factor(&face, &panel(0.125, 1.0, -0.3, 0.7).at_height(CEILING_Z_M));
    assert_eq!(straddling, front);
    // Degenerate inputs: zero areas, a ceiling at head height (zero gap for
    // the top, common edges for the sides), a ceiling below the head, edges
    // exactly aligned with the face edges, zero offsets.
    let cases = [
        (body, panel(0.0, 0.0, -1.0, 1.0), CEILING_Z_M),
        (body, panel(-0.125, 0.125, -0.125, 0.125), 1.7),
        (body, panel(-1.0, 1.0, -1.0, 1.0), 1.0),
        (body, panel(-0.125, 0.125, -0.125, 0.125), CEILING_Z_M),
        (body, panel(0.125, 0.375, -0.125, 0.125), CEILING_Z_M),
        (body, panel(0.125, 0.375, 0.125, 0.375), 1.7),
        (
            Cuboid { width_x_m: 0.0, ..body },
            panel(-1.0, 1.0, -1.0, 1.0),
            CEILING_Z_M,
        ),
    ];
    for (b, p, z) in cases {
        for fi in cuboid_face_view_factors(&b, &p, z) {
            assert!(fi.is_finite() && (0.0..=1.0).contains(&fi), "{b:?} {p:?} {z}: {fi}");
        }
        let w = cuboid_view_fraction(&b, &p, z);
        assert!(w.is_finite() && (0.0..=1.0).contains(&w));
    }
    assert_eq!(
        cuboid_view_fraction(&body, &panel(0.0, 0.0, -1.0, 1.0), CEILING_Z_M),
        0.0
    );
    // Ceiling at head height: the top sees nothing (zero gap); the sides
    // see the panel across common edges, still finite.
    let f = cuboid_face_view_factors(&body, &panel(-1.0, 1.0, -1.0, 1.0), 1.7);
    assert_eq!(f[0], 0.0);
    assert!(f[1] > 0.0 && f[1] < 0.5);
    let zero_body = Cuboid {
        width_x_m: 0.0,
        depth_y_m: 0.0,
        height_m: 0.0,
        ..body
    };
    assert_eq!(
        cuboid_view_fraction(&zero_body, &panel(-1.0, 1.0, -1.0, 1.0), CEILING_Z_M),
        0.0
    );
}

/// Monte-Carlo estimate of Σ_from A·F(from → any of `targets`) / Σ A: rays
/// leave uniformly random points of the emitters (chosen by area) in
/// cosine-weighted directions and count as hits when they first reach the
/// front of a target (the targets are coplanar and do not overlap, so the
/// first plane crossing is the only one).
fn monte_carlo_fraction(emitters: &[AlignedRect], targets: &[AlignedRect], rays: usize, seed: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let areas: Vec<f64> = emitters.iter().map(AlignedRect::area_m2).collect();
    let total: f64 = areas.iter().sum();
    let axis = |f: Facing| match f {
        Facing::PlusX | Facing::MinusX => 0,
        Facing::PlusY | Facing::MinusY => 1,
        Facing::PlusZ | Facing::MinusZ => 2,
    };
    let sign = |f: Facing| match f {
        Facing::PlusX | Facing::PlusY | Facing::PlusZ => 1.0,
        _ => -1.0,
    };
    let tangents = |n: usize| match n {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let mut hits = 0usize;
    for _ in 0..rays {
        let mut pick = rng.gen_range(0.0..total);
        let mut k = 0;
        while k + 1 < emitters.len() && pick >= areas[k] {
            pick -= areas[k];
            k += 1;
        }
        let e = &emitters[k];
        let n = axis(e.facing);
        let (ta, tb) = tangents(n);
        let mut p = [0.0; 3];
        p[n] = e.plane_m;
        p[ta] = e.u0_m + (e.u1_m - e.u0_m) * rng.gen_range(0.0..1.0);
        p[tb] = e.v0_m + (e.v1_m - e.v0_m) * rng.gen_range(0.0..1.0);
        // Cosine-weighted direction about the emitter's normal.
        let r2: f64 = rng.gen_range(0.0..1.0);
        let phi = rng.gen_range(0.0..std::f64::consts::TAU);
        let r = r2.sqrt();
        let mut d = [0.0; 3];
        d[n] = sign(e.facing) * (1.0 - r2).sqrt();
        d[ta] = r * phi.cos();
        d[tb] = r * phi.sin();
        for t in targets {
            let m = axis(t.facing);
            // Must arrive at the target's front: moving against its normal.
            if sign(t.facing) * d[m] >= 0.0 {
                continue;
            }
            let s = (t.plane_m - p[m]) / d[m];
            if s <= 0.0 {
                continue;
            }
            let (ua, ub) = tangents(m);
            let hu = p[ua] + s * d[ua];
            let hv = p[ub] + s * d[ub];
            let inside = |x: f64, a: f64, b: f64| x >= a.min(b) && x <= a.max(b);
            if inside(hu, t.u0_m, t.u1_m) && inside(hv, t.v0_m, t.v1_m) {
                hits += 1;
                break;
            }
        }
    }
    hits as f64 / rays as f64
}

/// 200 000 rays: the binomial standard deviation is ≤ 0.5/√200 000 ≈
/// 0.0011, so ±0.005 is > 4σ.
const RAYS: usize = 200_000;

/// Standard deviation of a hit fraction `p` estimated from [`RAYS`] rays;
/// the estimates must also lie within 4σ of the analytic value.
fn binomial_sigma(p: f64) -> f64 {
    (p * (1.0 - p) / RAYS as f64).sqrt()
}

#[test]
fn monte_carlo_agrees_with_cuboid_view_fraction() {
    let layouts: Vec<(&str, Cuboid, Vec<CeilingRect>, f64)> = vec![
        (
            "centred above",
            passenger(0.0, 0.0),
            vec![panel(-0.5, 0.5, -0.5, 0.5)],
            CEILING_Z_M,
        ),
        (
            "offset above",
            passenger(0.0, 0.0),
            vec![panel(0.3, 1.5, -0.2, 0.9)],
            CEILING_Z_M,
        ),
        (
            "beside, not above",
            passenger(0.0, 0.0),
            vec![panel(0.6, 1.6, -0.5, 0.5)],
            CEILING_Z_M,
        ),
        (
            "behind the +x and +y faces",
            passenger(0.0, 0.0),
            vec![panel(-1.5, -0.2, -1.0, -0.3)],
            CEILING_Z_M,
        ),
        (
            "edges on the face planes",
            passenger(0.0, 0.0),
            vec![panel(0.125, 1.0, -0.125, 0.125)],
            CEILING_Z_M,
        ),
        (
            "bus strips, passenger off-centre",
            passenger(1.0, -0.3),
            vec![panel(-4.0, 4.0, -1.1, -0.6), panel(-4.0, 4.0, 0.6, 1.1)],
            2.35,
        ),
        (
            "large panel, low ceiling",
            passenger(-0.2, 0.3),
            vec![panel(-1.5, 1.5, -1.0, 1.0)],
            2.0,
        ),
        (
            "low ceiling just above the head",
            passenger(0.2, 0.1),
            vec![panel(-0.3, 0.4, -0.2, 0.6), panel(0.5, 0.9, -1.0, 1.0)],
            1.8,
        ),
    ];
    for (i, (name, body, panels, ceiling_z_m)) in layouts.iter().enumerate() {
        let analytic = cuboid_view_fraction_to_panels(body, panels, *ceiling_z_m);
        let targets: Vec<AlignedRect> = panels.iter().map(|p| p.at_height(*ceiling_z_m)).collect();
        let mc = monte_carlo_fraction(&body.faces(), &targets, RAYS, 1000 + i as u64);
        println!(
            "{name}: analytic {analytic:.5}, Monte Carlo {mc:.5}, Δ {:+.5}",
            mc - analytic
        );
        assert!((mc - analytic).abs() < 0.005, "{name}: {mc} vs {analytic}");
        assert!(
            (mc - analytic).abs() < 4.0 * binomial_sigma(analytic),
            "{name}: {mc} vs {analytic}"
        );
    }
}

#[test]
fn monte_carlo_agrees_for_single_pairs_in_general_position() {
    let pairs = [
        // Parallel with offsets.
        (
            AlignedRect::new(Facing::PlusZ, 0.0, (0.0, 1.0), (0.0, 2.0)),
            AlignedRect::new(Facing::MinusZ, 0.7, (0.5, 2.5), (-1.0, 0.5)),
        ),
        // Perpendicular, receiver straddling the emitter's plane and offset
        // along the common axis; emitter partly above the receiver's plane.
        (
            AlignedRect::new(Facing::MinusY, 1.0, (0.0, 2.0), (0.0, 3.0)),
            AlignedRect::new(Facing::MinusZ, 2.0, (1.0, 3.5), (-2.0, 1.5)),
        ),
        // Perpendicular, floor seen from a wall, no common edge.
        (
            AlignedRect::new(Facing::PlusX, -0.5, (0.5, 1.5), (0.3, 1.0)),
            AlignedRect::new(Facing::PlusZ, 0.0, (0.0, 2.0), (-1.0, 1.0)),
        ),
        // Perpendicular walls (x- and y-facing).
        (
            AlignedRect::new(Facing::PlusX, 0.0, (0.0, 1.0), (0.0, 1.0)),
            AlignedRect::new(Facing::MinusY, 1.5, (-0.5, 1.0), (0.5, 2.0)),
        ),
    ];
    for (i, (a, b)) in pairs.iter().enumerate() {
        let analytic = view_factor(a, b);
        let mc = monte_carlo_fraction(&[*a], &[*b], RAYS, 77 + i as u64);
        println!("pair {i}: analytic {analytic:.5}, Monte Carlo {mc:.5}");
        assert!((mc - analytic).abs() < 0.005, "pair {i}: {mc} vs {analytic}");
        assert!(
            (mc - analytic).abs() < 4.0 * binomial_sigma(analytic),
            "pair {i}: {mc} vs {analytic}"
        );
    }
}

fn any_facing() -> impl Strategy<Value = Facing> {
    prop_oneof![
        Just(Facing::PlusX),
        Just(Facing::MinusX),
        Just(Facing::PlusY),
        Just(Facing::MinusY),
        Just(Facing::PlusZ),
        Just(Facing::MinusZ),
    ]
}

fn any_rect() -> impl Strategy<Value = AlignedRect> {
    // Coordinates on a 0.25 m grid, so that aligned and touching edges,
    // zero widths and common edges come up often.
    let c = || (-8i32..=8).prop_map(|k| k as f64 * 0.25);
    (any_facing(), c(), c(), c(), c(), c())
        .prop_map(|(facing, plane_m, u0, u1, v0, v1)| AlignedRect::new(facing, plane_m, (u0, u1), (v0, v1)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Any aligned pair, including the degenerate ones: a finite F in
    /// [0, 1] and reciprocity.
    #[test]
    fn any_pair_is_finite_bounded_and_reciprocal(a in any_rect(), b in any_rect()) {
        let fab = view_factor(&a, &b);
        let fba = view_factor(&b, &a);
        prop_assert!(fab.is_finite() && (0.0..=1.0).contains(&fab), "{fab}");
        let (aa, ab) = (a.area_m2() * fab, b.area_m2() * fba);
        prop_assert!((aa - ab).abs() <= 1e-9 * (1.0 + aa), "{aa} vs {ab}");
    }
}
