//! Tests of the view factors (`mod.rs`).

use super::*;

fn unit(x0: f64, x1: f64, y0: f64, y1: f64) -> Rect2 {
    Rect2 {
        x0_m: x0,
        x1_m: x1,
        y0_m: y0,
        y1_m: y1,
    }
}

#[test]
fn general_parallel_matches_c11() {
    for (a, b, c) in [(1.0, 1.0, 1.0), (2.0, 0.5, 0.3), (0.25, 0.25, 0.6)] {
        let f = parallel_rectangles(&unit(0.0, a, 0.0, b), &unit(0.0, a, 0.0, b), c);
        assert!((f - parallel_opposed(a, b, c)).abs() < 1e-12, "{a} {b} {c}");
    }
}

#[test]
fn general_perpendicular_matches_c14() {
    for (l, w, h) in [(1.0, 1.0, 1.0), (0.25, 1.7, 0.4), (3.0, 0.5, 2.0)] {
        // Emitter in the plane x = 0 facing +x, z ∈ [0, w] below a
        // ceiling at z = w; receiver x ∈ [0, h] on that ceiling.
        let e = VerticalRect {
            x_m: 0.0,
            faces_plus_x: true,
            y0_m: 0.0,
            y1_m: l,
            z0_m: 0.0,
            z1_m: w,
        };
        let r = HorizontalRect {
            rect: unit(0.0, h, 0.0, l),
            z_m: w,
            faces_up: false,
        };
        let f = perpendicular_rectangles(&e, &r);
        let c14 = perpendicular_common_edge(l, w, h);
        assert!((f - c14).abs() < 1e-12, "{l} {w} {h}: {f} vs {c14}");
    }
}

#[test]
fn degenerate_inputs_are_zero_not_nan() {
    let body = Cuboid {
        x_m: 0.0,
        y_m: 0.0,
        width_x_m: 0.0,
        depth_y_m: 0.0,
        height_m: 0.0,
    };
    let p = CeilingRect {
        x0_m: 0.0,
        x1_m: 1.0,
        y0_m: 0.0,
        y1_m: 1.0,
    };
    assert_eq!(cuboid_view_fraction(&body, &p, 2.0), 0.0);
    assert_eq!(
        parallel_rectangles(&unit(0.0, 1.0, 0.0, 1.0), &unit(0.0, 1.0, 0.0, 1.0), 0.0),
        0.0
    );
    assert_eq!(parallel_opposed(0.0, 1.0, 1.0), 0.0);
}
