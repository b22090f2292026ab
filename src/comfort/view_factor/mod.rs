//! Analytic diffuse view factors between axis-aligned rectangles, and the
//! view fraction from a passenger (an upright cuboid, Sec. 2.2 of the paper)
//! to the radiant-heater panels in the ceiling, the weight of T_rh⁴ in
//! eq. (18).
//!
//! Sources: J. R. Howell, *A Catalog of Radiation Heat Transfer
//! Configuration Factors*, configurations C-11 (directly opposed parallel
//! rectangles) and C-14 (perpendicular rectangles with a common edge), both
//! given here in closed form; and their generalisation to any aligned pair
//! (parallel with offsets, perpendicular in general position) by corner
//! summation of one primitive function after U. Gross, K. Spindler and
//! E. Hahne (1981), "Shape factor-equations for radiation heat transfer
//! between plane rectangular surfaces of arbitrary position and size with
//! parallel boundaries", Lett. Heat Mass Transfer 8, 219–227 (the
//! F(x, y, η, ξ) double-sum form also given by Incropera et al. and in
//! Howell's catalogue):
//!
//! A₁F₁₂ = Σᵢ Σⱼ Σₖ Σₗ (−1)^(i+j+k+l) G(xᵢ, yⱼ, ηₖ, ξₗ),
//!
//! with the rectangles' corner coordinates and
//!
//! * parallel planes a distance c apart (u = x − ξ, v = y − η):
//!   2π·G = v·√(u²+c²)·atan(v/√(u²+c²)) + u·√(v²+c²)·atan(u/√(v²+c²))
//!   − (c²/2)·ln(u²+v²+c²);
//! * perpendicular planes meeting in a line (x, ξ the distances of the two
//!   rectangles from that line, s = y − η along it, ρ² = x² + ξ²):
//!   2π·G = s·ρ·atan(s/ρ) − ¼(ρ² − s²)·ln(ρ² + s²).
//!
//! (Both satisfy ∂⁴G/∂x∂y∂η∂ξ = cos θ₁ cos θ₂ / (π r²), which is checked
//! against the closed forms and a Monte-Carlo ray count in the tests.) The
//! parts of a rectangle that lie behind the other one's plane neither see
//! nor are seen; they are clipped before summation, so every aligned pair is
//! handled. Zero-area rectangles give 0; coplanar rectangles give 0; only
//! non-finite coordinates give NaN.

use std::f64::consts::PI;

/// A rectangle in a plane z = const, given by its x and y extents (m).
/// The bounds may be given in either order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect2 {
    pub x0_m: f64,
    pub x1_m: f64,
    pub y0_m: f64,
    pub y1_m: f64,
}

impl Rect2 {
    /// Area (m²).
    pub fn area_m2(&self) -> f64 {
        (self.x1_m - self.x0_m).abs() * (self.y1_m - self.y0_m).abs()
    }
}

/// Which way the (one-sided, diffuse) front of an aligned rectangle faces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Facing {
    PlusX,
    MinusX,
    PlusY,
    MinusY,
    PlusZ,
    MinusZ,
}

impl Facing {
    /// Index of the normal axis (0 = x, 1 = y, 2 = z).
    fn axis(self) -> usize {
        match self {
            Facing::PlusX | Facing::MinusX => 0,
            Facing::PlusY | Facing::MinusY => 1,
            Facing::PlusZ | Facing::MinusZ => 2,
        }
    }

    /// +1 for the positive directions, −1 for the negative ones.
    fn sign(self) -> f64 {
        match self {
            Facing::PlusX | Facing::PlusY | Facing::PlusZ => 1.0,
            Facing::MinusX | Facing::MinusY | Facing::MinusZ => -1.0,
        }
    }
}

/// An axis-aligned rectangle in 3-D: it lies in the plane
/// {coordinate of `facing`'s axis} = `plane_m`, its front faces `facing`,
/// and it spans `u0_m..u1_m` × `v0_m..v1_m` along the other two axes taken
/// in the order x, y, z (so (y, z) for ±x, (x, z) for ±y and (x, y) for
/// ±z). Bounds may be given in either order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignedRect {
    pub facing: Facing,
    pub plane_m: f64,
    pub u0_m: f64,
    pub u1_m: f64,
    pub v0_m: f64,
    pub v1_m: f64,
}

impl AlignedRect {
    /// The rectangle facing `facing` in the plane at `plane_m`, spanning
    /// `u` and `v` (each (start, end) in m) along its two in-plane axes.
    pub fn new(facing: Facing, plane_m: f64, u: (f64, f64), v: (f64, f64)) -> Self {
        AlignedRect {
            facing,
            plane_m,
            u0_m: u.0,
            u1_m: u.1,
            v0_m: v.0,
            v1_m: v.1,
        }
    }

    /// Area (m²).
    pub fn area_m2(&self) -> f64 {
        (self.u1_m - self.u0_m).abs() * (self.v1_m - self.v0_m).abs()
    }

    /// True when the plane position and all bounds are finite.
    pub fn is_finite(&self) -> bool {
        [self.plane_m, self.u0_m, self.u1_m, self.v0_m, self.v1_m]
            .iter()
            .all(|c| c.is_finite())
    }

    /// Sorted extent (lo, hi) along global axis `axis` (≠ the normal axis).
    fn extent(&self, axis: usize) -> (f64, f64) {
        let n = self.facing.axis();
        debug_assert_ne!(axis, n);
        let (a, b) = if axis == tangent_axes(n).0 {
            (self.u0_m, self.u1_m)
        } else {
            (self.v0_m, self.v1_m)
        };
        (a.min(b), a.max(b))
    }
}

/// The two in-plane axes of a plane with normal axis `n`, in x, y, z order.
fn tangent_axes(n: usize) -> (usize, usize) {
    match n {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// A rectangle in a vertical plane x = `x_m` whose front faces +x
/// (`faces_plus_x`) or −x, spanning `y0_m..y1_m` and `z0_m..z1_m`. For a wall
/// facing ±y, swap the roles of x and y in both rectangles (a rotation about
/// z leaves view factors unchanged), or use [`view_factor`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerticalRect {
    pub x_m: f64,
    pub faces_plus_x: bool,
    pub y0_m: f64,
    pub y1_m: f64,
    pub z0_m: f64,
    pub z1_m: f64,
}

/// A rectangle in the horizontal plane z = `z_m`, front facing up (+z, a
/// floor) or down (−z, a ceiling).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizontalRect {
    pub rect: Rect2,
    pub z_m: f64,
    pub faces_up: bool,
}

impl From<&VerticalRect> for AlignedRect {
    fn from(r: &VerticalRect) -> Self {
        let facing = if r.faces_plus_x { Facing::PlusX } else { Facing::MinusX };
        AlignedRect::new(facing, r.x_m, (r.y0_m, r.y1_m), (r.z0_m, r.z1_m))
    }
}

impl From<&HorizontalRect> for AlignedRect {
    fn from(r: &HorizontalRect) -> Self {
        let facing = if r.faces_up { Facing::PlusZ } else { Facing::MinusZ };
        AlignedRect::new(facing, r.z_m, (r.rect.x0_m, r.rect.x1_m), (r.rect.y0_m, r.rect.y1_m))
    }
}

/// Howell C-11: view factor between two directly opposed, parallel, equal
/// rectangles `a_m` × `b_m` a distance `c_m` apart.
///
/// Two unit squares one unit apart see each other with F = 0.19982 (the
/// catalogue's tabulated value); a small gap gives nearly 1:
///
/// ```
/// use hvac_setpoint::comfort::view_factor::parallel_opposed;
///
/// assert!((parallel_opposed(1.0, 1.0, 1.0) - 0.199_825).abs() < 1e-6);
/// assert!(parallel_opposed(10.0, 10.0, 0.01) > 0.99);
/// assert_eq!(parallel_opposed(1.0, 1.0, 0.0), 0.0);
/// ```
pub fn parallel_opposed(a_m: f64, b_m: f64, c_m: f64) -> f64 {
    if !(a_m > 0.0 && b_m > 0.0 && c_m > 0.0) {
        return 0.0;
    }
    let x = a_m / c_m;
    let y = b_m / c_m;
    let (x2, y2) = (x * x, y * y);
    let s1 = (1.0 + x2).sqrt();
    let s2 = (1.0 + y2).sqrt();
    2.0 / (PI * x * y)
        * (0.5 * ((1.0 + x2) * (1.0 + y2) / (1.0 + x2 + y2)).ln() + x * s2 * (x / s2).atan() + y * s1 * (y / s1).atan()
            - x * x.atan()
            - y * y.atan())
}

/// Howell C-14: view factor from a rectangle `emitter_width_m` ×
/// `common_edge_m` to a perpendicular rectangle `receiver_height_m` ×
/// `common_edge_m` sharing the edge of length `common_edge_m`.
///
/// Two unit squares at a right angle along a common edge: F = 0.20004. By
/// reciprocity A₁F₁₂ = A₂F₂₁, a receiver twice as tall takes more:
///
/// ```
/// use hvac_setpoint::comfort::view_factor::perpendicular_common_edge;
///
/// assert!((perpendicular_common_edge(1.0, 1.0, 1.0) - 0.200_044).abs() < 1e-6);
/// let (f12, f21) = (perpendicular_common_edge(1.0, 1.0, 2.0), perpendicular_common_edge(1.0, 2.0, 1.0));
/// assert!((1.0 * f12 - 2.0 * f21).abs() < 1e-12);
/// ```
pub fn perpendicular_common_edge(common_edge_m: f64, emitter_width_m: f64, receiver_height_m: f64) -> f64 {
    if !(common_edge_m > 0.0 && emitter_width_m > 0.0 && receiver_height_m > 0.0) {
        return 0.0;
    }
    let h = receiver_height_m / common_edge_m;
    let w = emitter_width_m / common_edge_m;
    let (h2, w2) = (h * h, w * w);
    let hw = (h2 + w2).sqrt();
    // ln of the three-factor product, taken term by term to avoid overflow.
    let ln_term = ((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
        + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
        + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln();
    (w * (1.0 / w).atan() + h * (1.0 / h).atan() - hw * (1.0 / hw).atan() + 0.25 * ln_term) / (PI * w)
}

/// Corner function of the parallel configuration (times 2π), see the module
/// doc; `c > 0`.
fn g_parallel(u: f64, v: f64, c: f64) -> f64 {
    let c2 = c * c;
    let p = (u * u + c2).sqrt();
    let q = (v * v + c2).sqrt();
    v * p * (v / p).atan() + u * q * (u / q).atan() - 0.5 * c2 * (u * u + v * v + c2).ln()
}

/// Corner function of the perpendicular configuration (times 2π), see the
/// module doc; continuous extension (0) where ρ = 0 or ρ² + s² = 0.
fn g_perpendicular(x: f64, s: f64, xi: f64) -> f64 {
    let rho2 = x * x + xi * xi;
    let rho = rho2.sqrt();
    let t1 = if rho > 0.0 { s * rho * (s / rho).atan() } else { 0.0 };
    let q = rho2 + s * s;
    let t2 = if q > 0.0 { 0.25 * (rho2 - s * s) * q.ln() } else { 0.0 };
    t1 - t2
}

/// A₁F₁₂ for parallel rectangles: `a` (x × y extents) in one plane, `b` in
/// a plane a distance `c_m` > 0 away, the fronts facing each other.
fn area_f_parallel(a: [(f64, f64); 2], b: [(f64, f64); 2], c_m: f64) -> f64 {
    let xs = [a[0].0, a[0].1];
    let ys = [a[1].0, a[1].1];
    let xis = [b[0].0, b[0].1];
    let etas = [b[1].0, b[1].1];
    let mut sum = 0.0;
    for (i, x) in xs.iter().enumerate() {
        for (j, y) in ys.iter().enumerate() {
            for (k, eta) in etas.iter().enumerate() {
                for (l, xi) in xis.iter().enumerate() {
                    let sign = if (i + j + k + l) % 2 == 0 { 1.0 } else { -1.0 };
                    sum += sign * g_parallel(x - xi, y - eta, c_m);
                }
            }
        }
    }
    sum / (2.0 * PI)
}

/// A₁F₁₂ for perpendicular rectangles: rectangle 1 at distances `d1`
/// (lo, hi ≥ 0) from the common line and extent `s1` along it, rectangle 2
/// likewise.
fn area_f_perpendicular(d1: (f64, f64), s1: (f64, f64), d2: (f64, f64), s2: (f64, f64)) -> f64 {
    let xs = [d1.0, d1.1];
    let ys = [s1.0, s1.1];
    let etas = [s2.0, s2.1];
    let xis = [d2.0, d2.1];
    let mut sum = 0.0;
    for (i, x) in xs.iter().enumerate() {
        for (j, y) in ys.iter().enumerate() {
            for (k, eta) in etas.iter().enumerate() {
                for (l, xi) in xis.iter().enumerate() {
                    let sign = if (i + j + k + l) % 2 == 0 { 1.0 } else { -1.0 };
                    sum += sign * g_perpendicular(*x, y - eta, *xi);
                }
            }
        }
    }
    sum / (2.0 * PI)
}

/// The interval `(lo, hi)` mapped to signed distances `sign·(t − origin)`,
/// clipped to ≥ 0; `None` when nothing is left.
fn clipped_distances(lo: f64, hi: f64, origin: f64, sign: f64) -> Option<(f64, f64)> {
    let a = sign * (lo - origin);
    let b = sign * (hi - origin);
    let (a, b) = (a.min(b).max(0.0), a.max(b));
    (b > a).then_some((a, b))
}

/// Diffuse view factor F from `from` to `to` (fraction of the radiation
/// leaving the front of `from` that reaches the front of `to`), for any pair
/// of axis-aligned rectangles, without obstructions. Parallel pairs whose
/// fronts do not face each other, coplanar pairs and zero-area emitters give
/// 0; parts of either rectangle behind the other's plane are clipped. A
/// non-finite coordinate gives NaN (garbage in is not hidden).
pub fn view_factor(from: &AlignedRect, to: &AlignedRect) -> f64 {
    if !(from.is_finite() && to.is_finite()) {
        return f64::NAN;
    }
    let area_from = from.area_m2();
    if area_from <= 0.0 || to.area_m2() <= 0.0 {
        return 0.0;
    }
    let n1 = from.facing.axis();
    let n2 = to.facing.axis();
    let f = if n1 == n2 {
        // Parallel: fronts must face each other across a positive gap.
        let gap = from.facing.sign() * (to.plane_m - from.plane_m);
        if gap <= 0.0 || from.facing.sign() == to.facing.sign() {
            return 0.0;
        }
        let (ta, tb) = tangent_axes(n1);
        area_f_parallel([from.extent(ta), from.extent(tb)], [to.extent(ta), to.extent(tb)], gap) / area_from
    } else {
        // Perpendicular: the planes meet in a line along the third axis.
        let common = 3 - n1 - n2;
        // The part of `from` in front of `to` (along n2), as distances from
        // the line, and the part of `to` in front of `from` (along n1).
        let (lo1, hi1) = from.extent(n2);
        let (lo2, hi2) = to.extent(n1);
        let Some(d1) = clipped_distances(lo1, hi1, to.plane_m, to.facing.sign()) else {
            return 0.0;
        };
        let Some(d2) = clipped_distances(lo2, hi2, from.plane_m, from.facing.sign()) else {
            return 0.0;
        };
        area_f_perpendicular(d1, from.extent(common), d2, to.extent(common)) / area_from
    };
    // Round-off in the corner sums may leave a tiny negative or > 1 value.
    f.clamp(0.0, 1.0)
}

/// View factor from rectangle `a` in the plane z = 0 (front facing +z) to
/// rectangle `b` in the plane z = `separation_m` (front facing −z, towards
/// `a`); x/y offsets arbitrary. Gross et al. (1981) corner summation; reduces
/// to C-11 for directly opposed rectangles. 0 for `separation_m` ≤ 0 or a
/// zero-area rectangle.
///
/// ```
/// use hvac_setpoint::comfort::view_factor::{Rect2, parallel_opposed, parallel_rectangles};
///
/// let square = |x0: f64, y0: f64| Rect2 { x0_m: x0, x1_m: x0 + 1.0, y0_m: y0, y1_m: y0 + 1.0 };
/// // Directly opposed: Howell C-11.
/// let opposed = parallel_rectangles(&square(0.0, 0.0), &square(0.0, 0.0), 1.0);
/// assert!((opposed - parallel_opposed(1.0, 1.0, 1.0)).abs() < 1e-12);
/// // Shifted by one side: less, and the same either way (equal areas).
/// let (ab, ba) = (
///     parallel_rectangles(&square(0.0, 0.0), &square(1.0, 0.0), 1.0),
///     parallel_rectangles(&square(1.0, 0.0), &square(0.0, 0.0), 1.0),
/// );
/// assert!(ab < opposed && (ab - ba).abs() < 1e-12);
/// ```
pub fn parallel_rectangles(a: &Rect2, b: &Rect2, separation_m: f64) -> f64 {
    view_factor(
        &AlignedRect {
            facing: Facing::PlusZ,
            plane_m: 0.0,
            u0_m: a.x0_m,
            u1_m: a.x1_m,
            v0_m: a.y0_m,
            v1_m: a.y1_m,
        },
        &AlignedRect {
            facing: Facing::MinusZ,
            plane_m: separation_m,
            u0_m: b.x0_m,
            u1_m: b.x1_m,
            v0_m: b.y0_m,
            v1_m: b.y1_m,
        },
    )
}

/// View factor from a rectangle in a vertical plane (`emitter`, facing ±x)
/// to one in a horizontal plane (`receiver`, facing up or down), in general
/// position (Gross et al. 1981 corner summation; reduces to C-14 for a common
/// edge). Only the part of the receiver in front of the emitter (x > x_m
/// for an emitter facing +x) is seen, and only the part of the emitter in
/// front of the receiver (below a ceiling, above a floor) sees it; the rest
/// is clipped, while F stays normalised by the emitter's whole area.
pub fn perpendicular_rectangles(emitter: &VerticalRect, receiver: &HorizontalRect) -> f64 {
    view_factor(&emitter.into(), &receiver.into())
}

/// Reciprocal of [`perpendicular_rectangles`]: view factor from the
/// horizontal rectangle to the vertical one.
pub fn perpendicular_rectangles_to_vertical(emitter: &HorizontalRect, receiver: &VerticalRect) -> f64 {
    view_factor(&emitter.into(), &receiver.into())
}

/// A passenger as an upright cuboid standing on the floor z = 0, centred at
/// (`x_m`, `y_m`) in plan (paper, Sec. 2.2: 0.25 m × 0.25 m × 1.7 m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub x_m: f64,
    pub y_m: f64,
    pub width_x_m: f64,
    pub depth_y_m: f64,
    pub height_m: f64,
}

/// A ceiling rectangle (e.g. a radiant-heater panel) in plan, at the
/// ceiling height given alongside; its front faces down into the cabin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CeilingRect {
    pub x0_m: f64,
    pub x1_m: f64,
    pub y0_m: f64,
    pub y1_m: f64,
}

impl CeilingRect {
    /// Area (m²).
    pub fn area_m2(&self) -> f64 {
        (self.x1_m - self.x0_m).abs() * (self.y1_m - self.y0_m).abs()
    }

    /// The rectangle as an [`AlignedRect`] at height `ceiling_z_m`, facing
    /// down.
    pub fn at_height(&self, ceiling_z_m: f64) -> AlignedRect {
        AlignedRect {
            facing: Facing::MinusZ,
            plane_m: ceiling_z_m,
            u0_m: self.x0_m,
            u1_m: self.x1_m,
            v0_m: self.y0_m,
            v1_m: self.y1_m,
        }
    }
}

impl Cuboid {
    /// The five radiating faces (top, +x, −x, +y, −y; the bottom stands on
    /// the floor), fronts facing outwards. Negative dimensions count as 0.
    pub fn faces(&self) -> [AlignedRect; 5] {
        let hx = 0.5 * self.width_x_m.max(0.0);
        let hy = 0.5 * self.depth_y_m.max(0.0);
        let h = self.height_m.max(0.0);
        let (x0, x1) = (self.x_m - hx, self.x_m + hx);
        let (y0, y1) = (self.y_m - hy, self.y_m + hy);
        let face = AlignedRect::new;
        [
            face(Facing::PlusZ, h, (x0, x1), (y0, y1)),
            face(Facing::PlusX, x1, (y0, y1), (0.0, h)),
            face(Facing::MinusX, x0, (y0, y1), (0.0, h)),
            face(Facing::PlusY, y1, (x0, x1), (0.0, h)),
            face(Facing::MinusY, y0, (x0, x1), (0.0, h)),
        ]
    }

    /// Total area of the five radiating faces (m²).
    pub fn radiating_area_m2(&self) -> f64 {
        self.faces().iter().map(AlignedRect::area_m2).sum()
    }
}

/// View factors F_{i→rect} from each of the cuboid's five faces, in the
/// order of [`Cuboid::faces`], to a ceiling rectangle at `ceiling_z_m`.
pub fn cuboid_face_view_factors(body: &Cuboid, rect: &CeilingRect, ceiling_z_m: f64) -> [f64; 5] {
    let target = rect.at_height(ceiling_z_m);
    body.faces().map(|face| view_factor(&face, &target))
}

/// Area-weighted view fraction Σᵢ Aᵢ·F_{i→rect} / Σᵢ Aᵢ from the cuboid's
/// five faces to a ceiling rectangle at `ceiling_z_m`: the weight of that
/// rectangle's T⁴ in eq. (18) of the paper. 0 for a zero-area body or
/// rectangle.
///
/// Under a ceiling that extends far beyond the passenger, the top face
/// sees only ceiling (F = 1) and each side face half of it (F = ½), so the
/// fraction tends to (A_top + ½ A_sides) / (A_top + A_sides). (The sides
/// miss the ceiling's last fraction of a degree above the horizon: the
/// fraction is 1.6·10⁻³ short of the limit under a ceiling 1 km wide, less
/// than 10⁻⁴ under one 40 km wide.)
///
/// ```
/// use hvac_setpoint::comfort::view_factor::{CeilingRect, Cuboid, cuboid_view_fraction};
///
/// let passenger = Cuboid { x_m: 0.0, y_m: 0.0, width_x_m: 0.25, depth_y_m: 0.25, height_m: 1.7 };
/// let (top, sides) = (0.25 * 0.25, 4.0 * 0.25 * 1.7);
/// let limit = (top + 0.5 * sides) / (top + sides);
/// let huge = CeilingRect { x0_m: -20e3, x1_m: 20e3, y0_m: -20e3, y1_m: 20e3 };
/// let w = cuboid_view_fraction(&passenger, &huge, 2.3);
/// assert!((w - limit).abs() < 1e-4, "{w} vs {limit}");
/// ```
pub fn cuboid_view_fraction(body: &Cuboid, rect: &CeilingRect, ceiling_z_m: f64) -> f64 {
    let faces = body.faces();
    let total_m2: f64 = faces.iter().map(AlignedRect::area_m2).sum();
    if total_m2 <= 0.0 {
        return 0.0;
    }
    let target = rect.at_height(ceiling_z_m);
    let weighted: f64 = faces
        .iter()
        .map(|face| face.area_m2() * view_factor(face, &target))
        .sum();
    (weighted / total_m2).clamp(0.0, 1.0)
}

/// [`cuboid_view_fraction`] summed over coplanar, non-overlapping ceiling
/// panels: the weight w of T_rh⁴ in eq. (18); 1 − w goes to the inner shell.
pub fn cuboid_view_fraction_to_panels(body: &Cuboid, panels: &[CeilingRect], ceiling_z_m: f64) -> f64 {
    panels
        .iter()
        .map(|p| cuboid_view_fraction(body, p, ceiling_z_m))
        .sum::<f64>()
        .clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests;
