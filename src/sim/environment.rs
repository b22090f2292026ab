//! The per-second weather of a service-day block, which the frames of
//! `service_day.rs` carry: the ambient temperature and the solar intensity
//! under street-canyon shading, drawn from the block's seeded stream in
//! that order. The cabin temperature is the dynamic bus's (`cabin.rs`).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::block::BlockSpec;
use super::stops::{normal, uniform};

/// The ambient temperature of each second: the block's linear trend plus
/// an AR(1) wander.
pub(super) fn ambient_series(block: &BlockSpec, seconds: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut ambient = Vec::with_capacity(seconds);
    let mut wander = 0.0;
    for k in 0..seconds {
        wander = 0.98 * wander + 0.03 * normal(rng);
        let f = k as f64 / seconds as f64;
        ambient.push(block.ambient_c[0] + (block.ambient_c[1] - block.ambient_c[0]) * f + wander);
    }
    ambient
}

/// The solar intensity of each second: the block's trend, shaded by
/// street-canyon segments of 8–60 s (full sun, partial or deep shade,
/// 2 s ramps between them), with sensor noise.
pub(super) fn solar_series(block: &BlockSpec, seconds: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut solar = Vec::with_capacity(seconds);
    let mut shade_from = 1.0;
    let mut shade_to = 1.0;
    let mut segment_start = 0usize;
    let mut segment_end = 0usize;
    for k in 0..seconds {
        if k >= segment_end {
            shade_from = shade_to;
            let u = rng.r#gen::<f64>();
            shade_to = if u < 0.6 {
                1.0
            } else if u < 0.85 {
                uniform(rng, 0.5, 0.8)
            } else {
                uniform(rng, 0.15, 0.3)
            };
            segment_start = k;
            segment_end = k + uniform(rng, 8.0, 60.0) as usize;
        }
        let ramp = ((k - segment_start) as f64 / 2.0).min(1.0);
        let shade = shade_from + (shade_to - shade_from) * ramp;
        let f = k as f64 / seconds as f64;
        let trend = block.solar_intensity_pct[0] + (block.solar_intensity_pct[1] - block.solar_intensity_pct[0]) * f;
        solar.push((trend * shade + 0.4 * normal(rng)).clamp(0.0, 100.0));
    }
    solar
}
