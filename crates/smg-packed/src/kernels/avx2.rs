//! AVX2 + FMA micro-kernel: 6 rows × 16 columns (12 ymm accumulators).

use super::Start;
use std::arch::x86_64::*;

/// See [`super::block`]; `MR` = 6, `NR` = 16.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn block(
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    start: Start,
    c: *mut f32,
    ldc: usize,
) {
    const MR: usize = 6;
    let mut lo = [_mm256_setzero_ps(); MR];
    let mut hi = [_mm256_setzero_ps(); MR];
    match start {
        Start::Bias(bias) => {
            let (z0, z1) = (_mm256_loadu_ps(bias), _mm256_loadu_ps(bias.add(8)));
            for r in 0..MR {
                lo[r] = z0;
                hi[r] = z1;
            }
        }
        Start::Output => {
            for r in 0..rows.min(MR) {
                lo[r] = _mm256_loadu_ps(c.add(r * ldc));
                hi[r] = _mm256_loadu_ps(c.add(r * ldc + 8));
            }
        }
    }
    let (mut ap, mut bp) = (a, b);
    for _ in 0..k {
        let b0 = _mm256_loadu_ps(bp);
        let b1 = _mm256_loadu_ps(bp.add(8));
        for r in 0..MR {
            let av = _mm256_set1_ps(*ap.add(r));
            lo[r] = _mm256_fmadd_ps(av, b0, lo[r]);
            hi[r] = _mm256_fmadd_ps(av, b1, hi[r]);
        }
        ap = ap.add(MR);
        bp = bp.add(16);
    }
    for r in 0..rows.min(MR) {
        _mm256_storeu_ps(c.add(r * ldc), lo[r]);
        _mm256_storeu_ps(c.add(r * ldc + 8), hi[r]);
    }
}
