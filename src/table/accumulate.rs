//! The inner loop of the fast query: Σ weight × record over a cell's
//! corners, in `f32`, the corners in order — a portable version, and on
//! x86-64 CPUs with AVX2 (detected once, at load) a hand-written one.
//!
//! Why by hand: the portable loop vectorises for the x86-64 baseline (SSE2)
//! in lanes of 4 consecutive fields, five multiplications and five
//! additions per corner of an 18-value record, and about a third of a
//! query's instructions went there. With 8 lanes a record takes three
//! (the last overlapping the second: lanes 10 to 15 are worked out twice,
//! identically, and stored twice). Each lane still computes `acc + w × r`
//! with a separate multiplication and addition, never a fused one, over
//! the corners in the same order, so the sums are bit for bit those of the
//! portable loop (`query/tests.rs` checks the query on either against the
//! generic interpolation).

/// The portable loop (not inlined: alone, it vectorises in lanes of
/// consecutive fields).
#[inline(never)]
pub(super) fn accumulate<const R: usize>(data: &[f32], corners: &[(usize, f32)]) -> [f32; R] {
    let mut acc = [0.0f32; R];
    for &(offset, w) in corners {
        let rec: &[f32; R] = data[offset..offset + R].try_into().expect("a record");
        for (a, r) in acc.iter_mut().zip(rec) {
            *a += w * r;
        }
    }
    acc
}

/// Whether [`accumulate_avx2`] may run on this CPU.
pub(super) fn avx2_detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`accumulate`] in 8-lane AVX2 registers, for records of 8 to 24
/// values. An offset past the last record is clamped to it (the query
/// never makes one: the clamp keeps the loads in bounds without a branch).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn accumulate_avx2<const R: usize>(data: &[f32], corners: &[(usize, f32)]) -> [f32; R] {
    use std::arch::x86_64::{__m256, _mm256_add_ps, _mm256_loadu_ps, _mm256_mul_ps, _mm256_set1_ps};
    use std::arch::x86_64::{_mm256_setzero_ps, _mm256_storeu_ps};
    const { assert!(R >= 8 && R <= 24, "a record of 8 to 24 values") };
    let chunks = R.div_ceil(8);
    // Chunk c's first value: the last chunk ends with the record.
    let start = |c: usize| (c * 8).min(R - 8);
    let last = data.len().checked_sub(R).expect("a record");
    let mut acc: [__m256; 3] = [_mm256_setzero_ps(); 3];
    for &(offset, w) in corners {
        let rec = &data[offset.min(last)..];
        let w = _mm256_set1_ps(w);
        for (c, a) in acc.iter_mut().enumerate().take(chunks) {
            // SAFETY: start(c) + 8 <= R <= rec.len().
            let r = unsafe { _mm256_loadu_ps(rec.as_ptr().add(start(c))) };
            *a = _mm256_add_ps(*a, _mm256_mul_ps(w, r));
        }
    }
    let mut out = [0.0f32; R];
    for (c, a) in acc.iter().enumerate().take(chunks) {
        // SAFETY: start(c) + 8 <= R = out.len().
        unsafe { _mm256_storeu_ps(out.as_mut_ptr().add(start(c)), *a) };
    }
    out
}
