//! wasm SIMD128 micro-kernel: 4 rows × 8 columns (8 v128 accumulators).
//! SIMD128 has no fused multiply-add, so each step is a multiply and an add.

use super::Start;
use std::arch::wasm32::*;

/// See [`super::block`]; `MR` = 4, `NR` = 8.
pub(super) unsafe fn block(
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    start: Start,
    c: *mut f32,
    ldc: usize,
) {
    const MR: usize = 4;
    let mut lo = [f32x4_splat(0.0); MR];
    let mut hi = [f32x4_splat(0.0); MR];
    match start {
        Start::Bias(bias) => {
            let (z0, z1) = (
                v128_load(bias as *const v128),
                v128_load(bias.add(4) as *const v128),
            );
            for r in 0..MR {
                lo[r] = z0;
                hi[r] = z1;
            }
        }
        Start::Output => {
            for r in 0..rows.min(MR) {
                lo[r] = v128_load(c.add(r * ldc) as *const v128);
                hi[r] = v128_load(c.add(r * ldc + 4) as *const v128);
            }
        }
    }
    let (mut ap, mut bp) = (a, b);
    for _ in 0..k {
        let b0 = v128_load(bp as *const v128);
        let b1 = v128_load(bp.add(4) as *const v128);
        for r in 0..MR {
            let av = f32x4_splat(*ap.add(r));
            lo[r] = f32x4_add(lo[r], f32x4_mul(av, b0));
            hi[r] = f32x4_add(hi[r], f32x4_mul(av, b1));
        }
        ap = ap.add(MR);
        bp = bp.add(8);
    }
    for r in 0..rows.min(MR) {
        v128_store(c.add(r * ldc) as *mut v128, lo[r]);
        v128_store(c.add(r * ldc + 4) as *mut v128, hi[r]);
    }
}
