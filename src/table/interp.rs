//! Multilinear interpolation on an N-dimensional rectilinear grid with
//! uneven breakpoints, many fields at once, clamped at the edges with a
//! per-axis "outside the grid" flag, and no allocation per query.
//!
//! Written here rather than with the `interpn` crate: interpn interpolates
//! one value array per call, so a query of the ~15 fields a setpoint needs
//! would repeat the cell search and the 2^N corner weights 15 times; here
//! they are computed once and every field of a grid point is read from one
//! contiguous run of memory.

/// The most axes a table may have (2^6 = 64 corners per query).
pub const MAX_AXES: usize = 6;
/// The most values one call interpolates.
pub const MAX_FIELDS: usize = 32;

/// Where a query point falls: the lower cell index and the fraction along
/// each axis, and whether it was clamped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    pub dims: usize,
    pub index: [usize; MAX_AXES],
    pub frac: [f64; MAX_AXES],
    pub outside: [bool; MAX_AXES],
}

/// The grid: breakpoints per axis and point strides (row-major, last axis
/// fastest).
#[derive(Debug, Clone, PartialEq)]
pub struct RectGrid {
    breakpoints: Vec<Vec<f64>>,
    strides: [usize; MAX_AXES],
    points: usize,
}

impl RectGrid {
    /// `breakpoints` must be non-empty and strictly increasing per axis,
    /// with at most [`MAX_AXES`] axes (checked by the grid config loader).
    pub fn new(breakpoints: Vec<Vec<f64>>) -> Self {
        assert!(!breakpoints.is_empty() && breakpoints.len() <= MAX_AXES);
        let mut strides = [0; MAX_AXES];
        let mut points = 1;
        for (d, bp) in breakpoints.iter().enumerate().rev() {
            strides[d] = points;
            points *= bp.len();
        }
        RectGrid {
            breakpoints,
            strides,
            points,
        }
    }

    pub fn dims(&self) -> usize {
        self.breakpoints.len()
    }

    pub fn points(&self) -> usize {
        self.points
    }

    pub fn breakpoints(&self, axis: usize) -> &[f64] {
        &self.breakpoints[axis]
    }

    /// The coordinates of grid point `i` (row-major index).
    pub fn point(&self, i: usize, out: &mut [f64]) {
        for (d, bp) in self.breakpoints.iter().enumerate() {
            out[d] = bp[(i / self.strides[d]) % bp.len()];
        }
    }

    /// Locate `x` (one value per axis), clamping to the grid.
    ///
    /// With [`Self::interpolate`], the generic form of the table query's
    /// fast path (`query/mod.rs`), which reproduces the two bit for bit and is
    /// tested against them.
    pub fn locate(&self, x: &[f64]) -> Located {
        let dims = self.dims();
        let mut loc = Located {
            dims,
            index: [0; MAX_AXES],
            frac: [0.0; MAX_AXES],
            outside: [false; MAX_AXES],
        };
        for (d, (bp, &v)) in self.breakpoints.iter().zip(x).enumerate() {
            let n = bp.len();
            if n == 1 || v.is_nan() {
                loc.outside[d] = n > 1 || v != bp[0];
                continue;
            }
            if v <= bp[0] {
                loc.outside[d] = v < bp[0];
                continue;
            }
            if v >= bp[n - 1] {
                loc.outside[d] = v > bp[n - 1];
                loc.index[d] = n - 2;
                loc.frac[d] = 1.0;
                continue;
            }
            let i = lower_cell(bp, v);
            loc.index[d] = i;
            loc.frac[d] = (v - bp[i]) / (bp[i + 1] - bp[i]);
        }
        loc
    }

    /// Interpolate the fields `ranges` (start, len) of each grid point's
    /// record of `record_len` values in `data` at `loc`, writing them one
    /// after the other into `out` (at most [`MAX_FIELDS`] values).
    ///
    /// Multilinear interpolation reproduces a bilinear function exactly:
    /// f(x, y) = 1 + 2x − y + x·y on a 3 × 2 grid, one field per point.
    ///
    /// ```
    /// use hvac_setpoint::table::interp::RectGrid;
    ///
    /// let grid = RectGrid::new(vec![vec![0.0, 1.0, 3.0], vec![-1.0, 2.0]]);
    /// let f = |p: &[f64]| 1.0 + 2.0 * p[0] - p[1] + p[0] * p[1];
    /// let mut p = [0.0; 2];
    /// let data: Vec<f32> = (0..grid.points())
    ///     .map(|i| {
    ///         grid.point(i, &mut p);
    ///         f(&p) as f32
    ///     })
    ///     .collect();
    /// let mut out = [0.0];
    /// let loc = grid.locate(&[2.2, 0.5]);
    /// grid.interpolate(&data, 1, &loc, &[(0, 1)], &mut out);
    /// assert!((out[0] - f(&[2.2, 0.5])).abs() < 1e-5, "{out:?}");
    /// // Outside the grid the input is clamped to it, and flagged.
    /// let loc = grid.locate(&[5.0, 0.5]);
    /// assert!(loc.outside[0] && !loc.outside[1]);
    /// grid.interpolate(&data, 1, &loc, &[(0, 1)], &mut out);
    /// assert!((out[0] - f(&[3.0, 0.5])).abs() < 1e-5);
    /// ```
    pub fn interpolate(
        &self,
        data: &[f32],
        record_len: usize,
        loc: &Located,
        ranges: &[(usize, usize)],
        out: &mut [f64],
    ) {
        // The corners with non-zero weight, built axis by axis: an axis at
        // a breakpoint (or with one breakpoint) does not split the corners.
        let mut corners = [(0usize, 1.0f32); 1 << MAX_AXES];
        let mut n = 1;
        for d in 0..loc.dims {
            let (i, f, s) = (loc.index[d], loc.frac[d], self.strides[d]);
            if f == 0.0 || self.breakpoints[d].len() == 1 {
                corners[..n].iter_mut().for_each(|c| c.0 += i * s);
            } else if f == 1.0 {
                corners[..n].iter_mut().for_each(|c| c.0 += (i + 1) * s);
            } else {
                for k in 0..n {
                    let (o, w) = corners[k];
                    corners[k] = (o + i * s, w * (1.0 - f) as f32);
                    corners[n + k] = (o + (i + 1) * s, w * f as f32);
                }
                n *= 2;
            }
        }
        let mut acc = [0.0f32; MAX_FIELDS];
        for &(offset, w) in &corners[..n] {
            let rec = &data[offset * record_len..(offset + 1) * record_len];
            let mut k = 0;
            for &(start, len) in ranges {
                for (a, v) in acc[k..k + len].iter_mut().zip(&rec[start..start + len]) {
                    *a += w * v;
                }
                k += len;
            }
        }
        let total: usize = ranges.iter().map(|r| r.1).sum();
        for (o, a) in out[..total].iter_mut().zip(&acc) {
            *o = f64::from(*a);
        }
    }
}

/// Index i with bp[i] <= v < bp[i + 1], for bp[0] < v < bp[n - 1]: a
/// branchless binary search (the compiler emits conditional moves), which
/// beats `partition_point`'s mispredicted branches on short, varying axes.
#[inline]
fn lower_cell(bp: &[f64], v: f64) -> usize {
    let mut base = 0;
    let mut len = bp.len();
    while len > 1 {
        let half = len / 2;
        base = if bp[base + half] <= v { base + half } else { base };
        len -= half;
    }
    base
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_multilinear_function_exactly() {
        // f(x, y, z) = 1 + 2x − y + 0.5 z + x·y is multilinear: exact.
        let g = RectGrid::new(vec![vec![0.0, 1.0, 3.0], vec![-1.0, 2.0], vec![0.0, 0.5, 1.5, 4.0]]);
        let f = |p: &[f64]| 1.0 + 2.0 * p[0] - p[1] + 0.5 * p[2] + p[0] * p[1];
        let mut data = Vec::new();
        let mut p = [0.0; 3];
        for i in 0..g.points() {
            g.point(i, &mut p);
            data.push(f(&p) as f32);
            data.push(-(f(&p) as f32));
        }
        let mut out = [0.0; 2];
        for q in [[0.3, 0.7, 1.0], [2.9, -0.5, 3.9], [1.0, 2.0, 0.5]] {
            let loc = g.locate(&q);
            g.interpolate(&data, 2, &loc, &[(0, 2)], &mut out);
            assert!((out[0] - f(&q)).abs() < 1e-5, "{q:?}: {out:?}");
            assert!((out[1] + f(&q)).abs() < 1e-5);
            assert!(!loc.outside.iter().any(|&o| o));
        }
    }

    #[test]
    fn lower_cell_matches_partition_point() {
        let bp = [0.0, 0.03, 0.07, 0.12, 0.2, 0.3, 0.45, 0.65, 1.0];
        for i in 1..1000 {
            let v = i as f64 / 1000.0;
            assert_eq!(lower_cell(&bp, v), bp.partition_point(|&b| b <= v) - 1, "{v}");
        }
    }

    #[test]
    fn clamps_and_flags() {
        let g = RectGrid::new(vec![vec![0.0, 1.0], vec![5.0]]);
        let data = [10.0f32, 20.0];
        let mut out = [0.0];
        let loc = g.locate(&[2.0, 5.0]);
        assert_eq!(loc.outside[..2], [true, false]);
        g.interpolate(&data, 1, &loc, &[(0, 1)], &mut out);
        assert_eq!(out[0], 20.0);
        let loc = g.locate(&[-1.0, 6.0]);
        assert_eq!(loc.outside[..2], [true, true]);
        g.interpolate(&data, 1, &loc, &[(0, 1)], &mut out);
        assert_eq!(out[0], 10.0);
    }
}
