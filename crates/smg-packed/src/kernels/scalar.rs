//! Portable micro-kernel: 4 rows × 8 columns in plain Rust.

use super::Start;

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
    const NR: usize = 8;
    let mut acc = [[0.0f32; NR]; MR];
    match start {
        Start::Bias(bias) => {
            for row in &mut acc {
                row.copy_from_slice(std::slice::from_raw_parts(bias, NR));
            }
        }
        Start::Output => {
            for (r, row) in acc.iter_mut().enumerate().take(rows) {
                row.copy_from_slice(std::slice::from_raw_parts(c.add(r * ldc), NR));
            }
        }
    }
    let (av, bv) = (
        std::slice::from_raw_parts(a, k * MR),
        std::slice::from_raw_parts(b, k * NR),
    );
    for (ar, br) in av.chunks_exact(MR).zip(bv.chunks_exact(NR)) {
        for r in 0..MR {
            for j in 0..NR {
                acc[r][j] += ar[r] * br[j];
            }
        }
    }
    for (r, row) in acc.iter().enumerate().take(rows) {
        std::ptr::copy_nonoverlapping(row.as_ptr(), c.add(r * ldc), NR);
    }
}
