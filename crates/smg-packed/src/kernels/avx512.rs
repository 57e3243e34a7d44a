//! AVX-512F micro-kernel: 12 rows × 32 columns (24 zmm accumulators), and a
//! 6-row variant for the last rows of a product.

use std::arch::x86_64::*;

/// See [`super::block`]; `MR` = 12 (6 when `rows` ≤ 6, matching
/// [`super::Kernel::block_rows`]), `NR` = 32.
pub(super) unsafe fn block(
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    bias: *const f32,
    c: *mut f32,
    ldc: usize,
) {
    if rows > 6 {
        rows_of::<12>(rows, k, a, b, bias, c, ldc)
    } else {
        rows_of::<6>(rows, k, a, b, bias, c, ldc)
    }
}

#[target_feature(enable = "avx512f")]
unsafe fn rows_of<const MR: usize>(
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    bias: *const f32,
    c: *mut f32,
    ldc: usize,
) {
    let z0 = _mm512_loadu_ps(bias);
    let z1 = _mm512_loadu_ps(bias.add(16));
    let mut lo = [z0; MR];
    let mut hi = [z1; MR];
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
