//! AVX-512F micro-kernel: 12 rows × 32 columns (24 zmm accumulators), and a
//! 6-row variant for the last rows of a product.

use super::Start;
use std::arch::x86_64::*;

/// See [`super::block`]; `MR` = 12 (6 when `rows` ≤ 6, matching
/// [`super::Kernel::block_rows`]), `NR` = 32.
pub(super) unsafe fn block(
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    start: Start,
    c: *mut f32,
    ldc: usize,
) {
    if rows > 6 {
        rows_of::<12>(rows, k, a, b, start, c, ldc)
    } else {
        rows_of::<6>(rows, k, a, b, start, c, ldc)
    }
}

#[target_feature(enable = "avx512f")]
unsafe fn rows_of<const MR: usize>(
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    start: Start,
    c: *mut f32,
    ldc: usize,
) {
    let mut lo = [_mm512_setzero_ps(); MR];
    let mut hi = [_mm512_setzero_ps(); MR];
    match start {
        Start::Bias(bias) => {
            let (z0, z1) = (_mm512_loadu_ps(bias), _mm512_loadu_ps(bias.add(16)));
            for r in 0..MR {
                lo[r] = z0;
                hi[r] = z1;
            }
        }
        Start::Output => {
            for r in 0..rows.min(MR) {
                lo[r] = _mm512_loadu_ps(c.add(r * ldc));
                hi[r] = _mm512_loadu_ps(c.add(r * ldc + 16));
            }
        }
    }
    let (mut ap, mut bp) = (a, b);
    for _ in 0..k {
        let b0 = _mm512_loadu_ps(bp);
        let b1 = _mm512_loadu_ps(bp.add(16));
        for r in 0..MR {
            let av = _mm512_set1_ps(*ap.add(r));
            lo[r] = _mm512_fmadd_ps(av, b0, lo[r]);
            hi[r] = _mm512_fmadd_ps(av, b1, hi[r]);
        }
        ap = ap.add(MR);
        bp = bp.add(32);
    }
    for r in 0..rows.min(MR) {
        _mm512_storeu_ps(c.add(r * ldc), lo[r]);
        _mm512_storeu_ps(c.add(r * ldc + 16), hi[r]);
    }
}
