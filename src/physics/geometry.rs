//! Cabin geometry for the mean radiant temperature: the ceiling panels of
//! the radiant heaters, the pseudo-random passenger placement of the paper's
//! Sec. 4.2, and each passenger's view fraction to the panels (the weight of
//! T_rh⁴ in eq. 18).
//!
//! Coordinates: x along the cabin (0 … length, front to rear), y across it
//! (0 … width, from the left wall), z up from the floor. The layout and the
//! placement rule are documented in `config/bus.toml`.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use thiserror::Error;

use crate::comfort::view_factor::{CeilingRect, Cuboid, cuboid_view_fraction_to_panels};
use crate::physics::config::{BusConfig, Cabin, RadiantHeaters};

#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    #[error(
        "could place only {placed} of {capacity} passengers with passengers.placement_min_spacing_m = {spacing_m} m \
         in the {length_m} m x {width_m} m cabin; lower the spacing or the capacity"
    )]
    Placement {
        placed: usize,
        capacity: usize,
        spacing_m: f64,
        length_m: f64,
        width_m: f64,
    },
}

/// One passenger position with its view of the radiant panels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassengerSpot {
    pub x_m: f64,
    pub y_m: f64,
    /// Σ_i A_i F_{i→rh} / Σ_i A_i over the cuboid's five faces (eq. 18).
    pub rh_view_fraction: f64,
}

/// The ceiling panels of the radiant heaters, `scale` times the configured
/// edge lengths (1.0 for the configured layout; the year-round study sweeps
/// it), each panel kept centred where the layout puts it.
pub fn panel_layout(rh: &RadiantHeaters, cabin: &Cabin, scale: f64) -> Vec<CeilingRect> {
    let n = rh.panels_per_row as usize;
    let len = (rh.panel_length_x_m * scale).min(cabin.length_m / n.max(1) as f64);
    let wid = rh.panel_width_y_m * scale;
    let mut panels = Vec::with_capacity(n * rh.rows_y_center_m.len());
    for &yc in &rh.rows_y_center_m {
        let y0 = (yc - wid / 2.0).max(0.0);
        let y1 = (yc + wid / 2.0).min(cabin.width_m);
        for i in 0..n {
            let xc = cabin.length_m * (i as f64 + 0.5) / n as f64;
            panels.push(CeilingRect {
                x0_m: xc - len / 2.0,
                x1_m: xc + len / 2.0,
                y0_m: y0,
                y1_m: y1,
            });
        }
    }
    panels
}

/// Total panel area (m²), A_rh of eqs. (2) and (14).
pub fn panel_area_m2(panels: &[CeilingRect]) -> f64 {
    panels.iter().map(|p| (p.x1_m - p.x0_m) * (p.y1_m - p.y0_m)).sum()
}

/// `capacity` passenger positions over the floor with the margin and
/// minimum spacing of the config, each with its view fraction to `panels`.
/// Deterministic for a seed (ChaCha8), and bounded:
///
/// 1. random sequential placement, as the paper's "pseudo-random
///    placement strategy": uniform draws, each kept if it is at least the
///    spacing from all kept ones, at most [`DRAWS_PER_SPOT`] × capacity
///    draws (the bundled seed places its 160 in 72,805);
/// 2. if that jams first (random placement fills at most about 55 % of
///    the plane before no gap is left, so near the capacity some seeds
///    cannot finish), the spots are drawn instead from a hexagonal lattice
///    of the spacing laid over the floor, in a random order of the seed:
///    every count up to the lattice's size is placed.
///
/// The error says what the cabin can hold when even the lattice is too
/// small for the capacity.
pub fn place_passengers(cfg: &BusConfig, panels: &[CeilingRect]) -> Result<Vec<PassengerSpot>, GeometryError> {
    let p = &cfg.passengers;
    let cab = &cfg.cabin;
    let capacity = p.capacity as usize;
    let margin = p.placement_margin_m.max(p.cuboid_width_m.max(p.cuboid_depth_m) / 2.0);
    let (x_lo, x_hi) = (margin, cab.length_m - margin);
    let (y_lo, y_hi) = (margin, cab.width_m - margin);
    let fail = |placed| GeometryError::Placement {
        placed,
        capacity,
        spacing_m: p.placement_min_spacing_m,
        length_m: cab.length_m,
        width_m: cab.width_m,
    };
    if x_hi <= x_lo || y_hi <= y_lo {
        return Err(fail(0));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.placement_seed);
    let spacing = p.placement_min_spacing_m;
    let xy = random_sequential(&mut rng, capacity, (x_lo, x_hi), (y_lo, y_hi), spacing).map_or_else(
        || {
            let mut sites = hex_lattice((x_lo, x_hi), (y_lo, y_hi), spacing);
            if sites.len() < capacity {
                return Err(fail(sites.len()));
            }
            sites.shuffle(&mut rng);
            sites.truncate(capacity);
            Ok(sites)
        },
        Ok,
    )?;
    Ok(xy
        .into_iter()
        .map(|(x, y)| {
            let body = Cuboid {
                x_m: x,
                y_m: y,
                width_x_m: p.cuboid_width_m,
                depth_y_m: p.cuboid_depth_m,
                height_m: p.cuboid_height_m,
            };
            PassengerSpot {
                x_m: x,
                y_m: y,
                rh_view_fraction: cuboid_view_fraction_to_panels(&body, panels, cab.height_m),
            }
        })
        .collect())
}

/// Draws per passenger that random sequential placement may take.
pub const DRAWS_PER_SPOT: usize = 2_000;

/// Random sequential placement; None if it jams within its draws.
fn random_sequential(
    rng: &mut ChaCha8Rng,
    n: usize,
    (x_lo, x_hi): (f64, f64),
    (y_lo, y_hi): (f64, f64),
    spacing_m: f64,
) -> Option<Vec<(f64, f64)>> {
    let min_d2 = spacing_m * spacing_m;
    let mut xy: Vec<(f64, f64)> = Vec::with_capacity(n);
    for _ in 0..DRAWS_PER_SPOT * n {
        if xy.len() == n {
            break;
        }
        let x = rng.gen_range(x_lo..x_hi);
        let y = rng.gen_range(y_lo..y_hi);
        if xy.iter().all(|&(a, b)| (a - x).powi(2) + (b - y).powi(2) >= min_d2) {
            xy.push((x, y));
        }
    }
    (xy.len() == n).then_some(xy)
}

/// The sites of a hexagonal lattice with nearest neighbours `spacing_m`
/// apart inside the rectangle, rows along x, centred across the width.
fn hex_lattice((x_lo, x_hi): (f64, f64), (y_lo, y_hi): (f64, f64), spacing_m: f64) -> Vec<(f64, f64)> {
    let row_pitch = spacing_m * 3f64.sqrt() / 2.0;
    let rows = ((y_hi - y_lo) / row_pitch).floor() as usize + 1;
    let y0 = y_lo + ((y_hi - y_lo) - (rows - 1) as f64 * row_pitch) / 2.0;
    let mut sites = Vec::new();
    for r in 0..rows {
        let y = y0 + r as f64 * row_pitch;
        let mut x = x_lo + if r % 2 == 1 { spacing_m / 2.0 } else { 0.0 };
        while x <= x_hi {
            sites.push((x, y));
            x += spacing_m;
        }
    }
    sites
}

/// The comfort weights of the passengers on board: N passengers are the
/// first N spots with weight 1 each, a fractional last one weighted by its
/// fraction, and at least one person (the first spot) even in an empty bus.
/// Returns (spot index, weight) pairs; weights sum to max(N, 1).
pub fn comfort_weights(passengers: f64, capacity: usize) -> impl Iterator<Item = (usize, f64)> {
    let n = passengers.clamp(1.0, capacity as f64);
    let full = n.floor() as usize;
    let frac = n - full as f64;
    (0..full)
        .map(|i| (i, 1.0))
        .chain((frac > 0.0 && full < capacity).then_some((full, frac)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_layout_has_four_square_metres() {
        let c = BusConfig::bundled();
        let panels = panel_layout(&c.radiant_heaters, &c.cabin, 1.0);
        assert_eq!(panels.len(), 16);
        assert!((panel_area_m2(&panels) - 4.0).abs() < 1e-12);
        let doubled = panel_layout(&c.radiant_heaters, &c.cabin, 2.0f64.sqrt());
        assert!((panel_area_m2(&doubled) - 8.0).abs() < 1e-9);
    }

    #[test]
    fn placement_is_reproducible_and_inside() {
        let c = BusConfig::bundled();
        let panels = panel_layout(&c.radiant_heaters, &c.cabin, 1.0);
        let a = place_passengers(&c, &panels).unwrap();
        let b = place_passengers(&c, &panels).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), c.passengers.capacity as usize);
        for s in &a {
            assert!(s.x_m > 0.0 && s.x_m < c.cabin.length_m && s.y_m > 0.0 && s.y_m < c.cabin.width_m);
            assert!(s.rh_view_fraction > 0.0 && s.rh_view_fraction < 0.5, "{s:?}");
        }
    }

    #[test]
    fn placement_succeeds_for_every_seed_at_full_capacity() {
        // Seed 7731 jammed at 155 of 160 before the lattice fallback; 7730
        // (the bundled one) must keep its random placement exactly.
        let base = BusConfig::bundled();
        let panels = panel_layout(&base.radiant_heaters, &base.cabin, 1.0);
        let bundled = place_passengers(&base, &panels).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7730);
        let m = base
            .passengers
            .placement_margin_m
            .max(base.passengers.cuboid_width_m / 2.0);
        let rsa = random_sequential(
            &mut rng,
            160,
            (m, base.cabin.length_m - m),
            (m, base.cabin.width_m - m),
            base.passengers.placement_min_spacing_m,
        )
        .expect("seed 7730 places all 160 at random");
        assert_eq!(bundled.iter().map(|s| (s.x_m, s.y_m)).collect::<Vec<_>>(), rsa);
        let spacing2 = base.passengers.placement_min_spacing_m.powi(2) - 1e-12;
        for seed in (7700..7740).chain([0, 1, u64::MAX]) {
            let mut c = base.clone();
            c.passengers.placement_seed = seed;
            let spots = place_passengers(&c, &[]).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert_eq!(spots.len(), 160, "seed {seed}");
            for (i, a) in spots.iter().enumerate() {
                assert!(a.x_m >= m && a.x_m <= c.cabin.length_m - m && a.y_m >= m && a.y_m <= c.cabin.width_m - m);
                for b in &spots[..i] {
                    assert!(
                        (a.x_m - b.x_m).powi(2) + (a.y_m - b.y_m).powi(2) >= spacing2,
                        "seed {seed}"
                    );
                }
            }
        }
        // Far more than random placement can take, but what the lattice
        // holds: placed; more than the lattice holds: a clear error.
        let mut c = base.clone();
        c.passengers.capacity = 200;
        assert_eq!(place_passengers(&c, &[]).unwrap().len(), 200);
        c.passengers.capacity = 1000;
        let e = place_passengers(&c, &[]).unwrap_err().to_string();
        assert!(e.contains("could place only") && e.contains("of 1000"), "{e}");
    }

    #[test]
    fn too_dense_placement_is_an_error() {
        let mut c = BusConfig::bundled();
        c.passengers.placement_min_spacing_m = 2.0;
        let e = place_passengers(&c, &[]).unwrap_err().to_string();
        assert!(e.contains("placement_min_spacing_m"), "{e}");
    }

    #[test]
    fn weights() {
        let w: Vec<_> = comfort_weights(0.0, 160).collect();
        assert_eq!(w, vec![(0, 1.0)]);
        let w: Vec<_> = comfort_weights(2.5, 160).collect();
        assert_eq!(w, vec![(0, 1.0), (1, 1.0), (2, 0.5)]);
        assert_eq!(comfort_weights(500.0, 160).count(), 160);
    }
}
