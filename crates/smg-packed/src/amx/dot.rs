//! The same bf16 products on AVX512-BF16 (`vdpbf16ps`, AMD Zen 4 and later,
//! Intel Cooper Lake and later), for CPUs without AMX tiles: each
//! instruction multiplies 16 pairs of bf16 values and adds both products of
//! a pair to an f32 sum, twice the multiply-adds of an f32 FMA.
//!
//! It reads the operands the tiles read: A rounded to bf16, row-major with
//! rows of `k_pad` values, and B in [`super::PackedBf16`]'s panels, where one
//! pair of rows of B over a panel's 16 columns is 64 bytes, one zmm register.
//! A block of 8 rows × 32 columns of C (16 accumulators) takes one register of
//! each of two panels and a broadcast pair of A per row for every pair of k.
//! k is cut into slices of [`PAIRS_PER_SLICE`] pairs, so that the two panels'
//! slice (16 kB) stays in L1 while the row blocks of a slice of rows stream
//! past it; a later slice of k continues from the sums in C, so the sums are
//! made in the same order whatever the slicing and the thread split.

use super::PackedBf16;
use std::arch::x86_64::*;

/// Rows of C per block.
const MR: usize = 8;
/// Columns of C per block: two 16-column panels.
const NR: usize = 32;
/// Pairs of k per slice: a panel's slice is 128 × 64 bytes = 8 kB.
const PAIRS_PER_SLICE: usize = 128;
/// Rows of A per slice: 192 rows × 256 values of bf16 = 96 kB, in L2.
const ROWS_PER_SLICE: usize = 192;

/// Whether this CPU runs AVX512-BF16.
pub fn available() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bf16")
}

/// How the bf16 copy of A is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ALayout {
    /// Row-major `m_pad × k_pad` (the tiles' layout): a row's pairs of k
    /// are adjacent.
    Rows,
    /// Pair-major `k_pad / 2 × m_pad` pairs: the pairs of k of consecutive
    /// rows are adjacent, so a block's eight broadcasts share one cache line.
    /// `Aᵀ` (a weight gradient's `Xᵀ`) is made in this layout from pairs of
    /// rows of X without a transpose ([`pair_rows`]).
    Pairs,
}

/// `c_pad[m_pad × n_pad] = a16 · b` with A in `layout` (the contract of the
/// tile kernel: `m_pad` a multiple of 32, `k_pad` and `n_pad` of 32).
///
/// # Safety
/// [`available`] must be true, and the buffers must hold the padded sizes.
pub unsafe fn blocks(
    a16: &[u16],
    layout: ALayout,
    m_pad: usize,
    b: &PackedBf16,
    c_pad: &mut [f32],
) {
    assert!(
        a16.len() >= m_pad * b.k_pad && c_pad.len() >= m_pad * b.n_pad,
        "padded buffers too short"
    );
    assert!(m_pad.is_multiple_of(MR) && b.n_pad.is_multiple_of(NR));
    let pairs = b.k_pad / 2;
    // Strides of A in pairs (u32): from one row to the next, one pair to the next.
    let (row_stride, pair_stride) = match layout {
        ALayout::Rows => (pairs, 1),
        ALayout::Pairs => (1, m_pad),
    };
    let a32 = a16.as_ptr().cast::<i32>();
    let panel_len = pairs * 32;
    for r0 in (0..m_pad).step_by(ROWS_PER_SLICE) {
        let r1 = (r0 + ROWS_PER_SLICE).min(m_pad);
        for p0 in (0..pairs).step_by(PAIRS_PER_SLICE) {
            let slice = PAIRS_PER_SLICE.min(pairs - p0);
            for cb in 0..b.n_pad / NR {
                // SAFETY: the panels 2·cb and 2·cb + 1 exist (n_pad is a
                // multiple of 32) and hold `pairs` pairs of 32 values each.
                let b0 = unsafe { b.data.as_ptr().add(2 * cb * panel_len + p0 * 32) };
                let b1 = unsafe { b0.add(panel_len) };
                for rb in (r0..r1).step_by(MR) {
                    // SAFETY: rows rb..rb + 8 < m_pad of A and C, pairs
                    // p0..p0 + slice inside k_pad, columns inside n_pad.
                    unsafe {
                        block(
                            a32.add(rb * row_stride + p0 * pair_stride),
                            row_stride,
                            pair_stride,
                            slice,
                            b0,
                            b1,
                            c_pad.as_mut_ptr().add(rb * b.n_pad + cb * NR),
                            b.n_pad,
                            p0 == 0,
                        )
                    };
                }
            }
        }
    }
}

/// One block: `C[8 × 32] (= 0 when first, else +=) A[8 × 2·pairs] · B`,
/// A's pair `(r, p)` at `a[r · row_stride + p · pair_stride]`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bf16")]
unsafe fn block(
    a: *const i32,
    row_stride: usize,
    pair_stride: usize,
    pairs: usize,
    b0: *const u16,
    b1: *const u16,
    c: *mut f32,
    ldc: usize,
    first: bool,
) {
    let mut lo = [_mm512_setzero_ps(); MR];
    let mut hi = [_mm512_setzero_ps(); MR];
    // SAFETY (whole body): the caller's bounds; every load is unaligned.
    unsafe {
        if !first {
            for r in 0..MR {
                lo[r] = _mm512_loadu_ps(c.add(r * ldc));
                hi[r] = _mm512_loadu_ps(c.add(r * ldc + 16));
            }
        }
        for p in 0..pairs {
            let x0: __m512bh = std::mem::transmute(_mm512_loadu_si512(b0.add(p * 32).cast()));
            let x1: __m512bh = std::mem::transmute(_mm512_loadu_si512(b1.add(p * 32).cast()));
            let ap = a.add(p * pair_stride);
            for r in 0..MR {
                let pair = ap.add(r * row_stride).read_unaligned();
                let av: __m512bh = std::mem::transmute(_mm512_set1_epi32(pair));
                lo[r] = _mm512_dpbf16_ps(lo[r], av, x0);
                hi[r] = _mm512_dpbf16_ps(hi[r], av, x1);
            }
        }
        for r in 0..MR {
            _mm512_storeu_ps(c.add(r * ldc), lo[r]);
            _mm512_storeu_ps(c.add(r * ldc + 16), hi[r]);
        }
    }
}

/// `Aᵀ` of rows `first..first + m` of the columns of `at` (`k × m_total`,
/// row-major) in [`ALayout::Pairs`]: pair p holds rows `2p` and `2p + 1` of
/// `at`, interleaved, for `m_pad` columns (zero past `m`, and past `k`).
///
/// # Safety
/// [`available`] must be true; `dst` must hold `k_pad · m_pad` values.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx512bf16")]
pub unsafe fn pair_rows(
    dst: &mut [u16],
    at: &[f32],
    k: usize,
    k_pad: usize,
    m_total: usize,
    first: usize,
    m: usize,
    m_pad: usize,
) {
    let zeros = super::zero_row_for_odd(k, m);
    for p in 0..k_pad / 2 {
        let out = &mut dst[p * 2 * m_pad..(p + 1) * 2 * m_pad];
        if 2 * p >= k {
            out.fill(0);
            continue;
        }
        let (r0, r1) = super::row_pair(at, k, m_total, first, m, p, &zeros);
        // Consecutive 16-column "panels" of 32 values: one contiguous row.
        // SAFETY: the caller's `available`.
        unsafe { interleave_pair(out, 0, 32, r0, r1) };
        out[2 * m..].fill(0);
    }
}

/// [`super::round_row`] by `vcvtneps2bf16` (16 values an instruction; the
/// same rounding, nearest even, except that f32 subnormals become zero).
///
/// # Safety
/// [`available`] must be true.
#[target_feature(enable = "avx512f,avx512bf16")]
pub unsafe fn round_row(dst: &mut [u16], src: &[f32]) {
    let n = dst.len().min(src.len());
    let whole = n - n % 16;
    // SAFETY: every load and store is inside the first `whole` values.
    unsafe {
        for i in (0..whole).step_by(16) {
            let h: __m256i =
                std::mem::transmute(_mm512_cvtneps_pbh(_mm512_loadu_ps(src.as_ptr().add(i))));
            _mm256_storeu_si256(dst.as_mut_ptr().add(i).cast(), h);
        }
    }
    for (d, v) in dst[whole..n].iter_mut().zip(&src[whole..n]) {
        *d = super::to_bf16(*v);
    }
}

/// [`super::interleave_pair`] by `vcvtneps2bf16`: rows `2i` and `2i+1` of
/// B (`r0`, `r1`) into every 16-column panel at `offset`.
///
/// # Safety
/// [`available`] must be true.
#[target_feature(enable = "avx512f,avx512bf16")]
pub unsafe fn interleave_pair(
    data: &mut [u16],
    offset: usize,
    panel_len: usize,
    r0: &[f32],
    r1: &[f32],
) {
    let n = r0.len().min(r1.len());
    let whole = n / 16;
    for p in 0..whole {
        let dst = &mut data[p * panel_len + offset..p * panel_len + offset + 32];
        // SAFETY: 16 values of each row from 16·p, 32 values of dst.
        unsafe {
            let lo: __m256i =
                std::mem::transmute(_mm512_cvtneps_pbh(_mm512_loadu_ps(r0.as_ptr().add(16 * p))));
            let hi: __m256i =
                std::mem::transmute(_mm512_cvtneps_pbh(_mm512_loadu_ps(r1.as_ptr().add(16 * p))));
            let pairs = _mm512_or_si512(
                _mm512_cvtepu16_epi32(lo),
                _mm512_slli_epi32::<16>(_mm512_cvtepu16_epi32(hi)),
            );
            _mm512_storeu_si512(dst.as_mut_ptr().cast(), pairs);
        }
    }
    if whole * 16 < n {
        super::interleave_pair(
            &mut data[whole * panel_len..],
            offset,
            panel_len,
            &r0[whole * 16..n],
            &r1[whole * 16..n],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_instructions_round_like_to_bf16() {
        if !available() {
            return;
        }
        // Ties both ways, signs, infinities, NaN, and a ragged tail.
        let mut src: Vec<f32> = (0..37).map(|i| (i as f32 - 18.0) * 0.123_456_7).collect();
        src.extend([
            1.0 + 1.0 / 256.0,
            1.0 + 3.0 / 256.0,
            -2.5,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1e30,
        ]);
        let mut fast = vec![0u16; src.len()];
        // SAFETY: available() is true.
        unsafe { round_row(&mut fast, &src) };
        let slow: Vec<u16> = src.iter().map(|&v| super::super::to_bf16(v)).collect();
        assert_eq!(fast, slow);
        // Two panels and a ragged third.
        let (r0, r1) = (&src[..40], &src[4..44]);
        let panel_len = 64;
        let mut fast = vec![0u16; 3 * panel_len];
        let mut slow = fast.clone();
        // SAFETY: available() is true.
        unsafe { interleave_pair(&mut fast, 32, panel_len, r0, r1) };
        super::super::interleave_pair(&mut slow, 32, panel_len, r0, r1);
        assert_eq!(fast, slow);
    }
}
