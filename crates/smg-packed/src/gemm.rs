//! Matrix products against a right-hand side packed once into panels.
//!
//! A weight matrix `W[k × n]` is rearranged at load into `⌈n / NR⌉` panels
//! of `k × NR` values (zero-padded on the right), the layout the
//! micro-kernels stream through; the bias is padded the same way. A product
//! walks the panels (split over two threads when it is large enough) and,
//! inside a panel, blocks of `MR` rows of A.

use crate::kernels::{block, Kernel, Start};
use std::cell::RefCell;

thread_local! {
    /// The packed rows of A of this thread's last product, kept so the next
    /// product of the same size reuses the memory instead of zeroing fresh.
    static PACKED_A: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with this thread's A-packing buffer (a fresh one if it is in use).
fn with_packed_a<R>(f: impl FnOnce(&mut Vec<f32>) -> R) -> R {
    PACKED_A.with(|cell| match cell.try_borrow_mut() {
        Ok(mut buffer) => f(&mut buffer),
        Err(_) => f(&mut Vec::new()),
    })
}

/// Makes `v` at least `len` long, keeping what it holds (zeros where it
/// grows) and never shrinking it: a buffer whose first `len` values are then
/// written in full. Buffers shared by products of different sizes would
/// otherwise be zero-filled again each time they grow back.
fn ensure_len(v: &mut Vec<f32>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// Copies `lines` runs of `N` values, the runs `src_stride` apart in `src`
/// and `dst_stride` apart in `dst`: each run one fixed-length copy, which the
/// compiler makes into vector moves (a `memcpy` call per run of 6 or 16
/// values cost more than the copy).
#[inline(always)]
fn copy_fixed_runs<const N: usize>(
    dst: &mut [f32],
    dst_stride: usize,
    src: &[f32],
    src_stride: usize,
    lines: usize,
) {
    for line in 0..lines {
        let to: &mut [f32; N] = (&mut dst[line * dst_stride..line * dst_stride + N])
            .try_into()
            .expect("a run of N values");
        let from: &[f32; N] = (&src[line * src_stride..line * src_stride + N])
            .try_into()
            .expect("a run of N values");
        *to = *from;
    }
}

/// [`copy_fixed_runs`] for runs of `cols` values, with a fixed-length loop
/// for the widths of panels and blocks.
#[inline(always)]
fn copy_runs(
    dst: &mut [f32],
    dst_stride: usize,
    src: &[f32],
    src_stride: usize,
    lines: usize,
    cols: usize,
) {
    match cols {
        16 => copy_fixed_runs::<16>(dst, dst_stride, src, src_stride, lines),
        32 => copy_fixed_runs::<32>(dst, dst_stride, src, src_stride, lines),
        8 => copy_fixed_runs::<8>(dst, dst_stride, src, src_stride, lines),
        6 => copy_fixed_runs::<6>(dst, dst_stride, src, src_stride, lines),
        12 => copy_fixed_runs::<12>(dst, dst_stride, src, src_stride, lines),
        4 => copy_fixed_runs::<4>(dst, dst_stride, src, src_stride, lines),
        _ => {
            for line in 0..lines {
                dst[line * dst_stride..line * dst_stride + cols]
                    .copy_from_slice(&src[line * src_stride..line * src_stride + cols]);
            }
        }
    }
}

/// One full block of `W` rows of A (at stride `lda`) into `block`
/// k-major: line `kk` holds the rows' `kk`-th values, written in order.
#[inline(always)]
fn pack_full_block<const W: usize>(block: &mut [f32], a: &[f32], lda: usize, k: usize) {
    let rows: [&[f32]; W] = std::array::from_fn(|r| &a[r * lda..r * lda + k]);
    for (kk, line) in block.chunks_exact_mut(W).enumerate().take(k) {
        for (slot, row) in line.iter_mut().zip(rows) {
            *slot = row[kk];
        }
    }
}

/// The right-hand side of a product, packed for one kernel.
#[derive(Clone, Debug)]
pub struct PackedMatrix {
    kernel: Kernel,
    k: usize,
    n: usize,
    panels: Vec<f32>,
    bias: Vec<f32>,
}

impl PackedMatrix {
    /// Packs a row-major `weight[k × n]` (burn's `Linear` layout) and an
    /// optional bias of `n` values.
    pub fn from_rows(
        kernel: Kernel,
        weight: &[f32],
        k: usize,
        n: usize,
        bias: Option<&[f32]>,
    ) -> PackedMatrix {
        assert_eq!(weight.len(), k * n, "weight is not k × n");
        let mut m = PackedMatrix::empty(kernel);
        m.pack_with(k, n, |row, col| weight[row * n + col]);
        if let Some(bias) = bias {
            assert_eq!(bias.len(), n, "bias is not n long");
            m.bias[..n].copy_from_slice(bias);
        }
        m
    }

    /// An empty matrix to be filled by [`PackedMatrix::pack_with`] (reused
    /// buffers for the per-call attention operands).
    pub fn empty(kernel: Kernel) -> PackedMatrix {
        PackedMatrix {
            kernel,
            k: 0,
            n: 0,
            panels: Vec::new(),
            bias: Vec::new(),
        }
    }

    /// Packs `k × n` values given by `value(row, col)`, reusing the buffers;
    /// the bias is zero.
    pub fn pack_with(&mut self, k: usize, n: usize, value: impl Fn(usize, usize) -> f32) {
        self.reset(k, n);
        let nr = self.kernel.nr();
        for (p, panel) in self.packed_mut().chunks_exact_mut(k * nr).enumerate() {
            let (col, cols) = (p * nr, (n - p * nr).min(nr));
            for (row, dst) in panel.chunks_exact_mut(nr).enumerate() {
                for (j, d) in dst[..cols].iter_mut().enumerate() {
                    *d = value(row, col + j);
                }
            }
        }
    }

    /// Packs `k × n` values stored row-major at `src[row · ld + col]`
    /// (a strided block of a larger matrix), reusing the buffers; bias zero.
    pub fn pack_rows_of(&mut self, src: &[f32], ld: usize, k: usize, n: usize) {
        self.reset(k, n);
        let nr = self.kernel.nr();
        for (p, panel) in self.packed_mut().chunks_exact_mut(k * nr).enumerate() {
            let (col, cols) = (p * nr, (n - p * nr).min(nr));
            copy_runs(panel, nr, &src[col..], ld, k, cols);
        }
    }

    /// Packs the transpose of a block: value (row, col) = `src[col · ld + row]`
    /// for a `k × n` result (the keys of attention, `Kᵀ`).
    pub fn pack_transposed_of(&mut self, src: &[f32], ld: usize, k: usize, n: usize) {
        self.reset(k, n);
        let nr = self.kernel.nr();
        for (p, panel) in self.packed_mut().chunks_exact_mut(k * nr).enumerate() {
            let (col, cols) = (p * nr, (n - p * nr).min(nr));
            for j in 0..cols {
                let from = &src[(col + j) * ld..(col + j) * ld + k];
                for (row, v) in from.iter().enumerate() {
                    panel[row * nr + j] = *v;
                }
            }
        }
    }

    /// Buffers for a `k × n` matrix whose columns past `n` (the last
    /// panel's padding) are zero and the rest is left for the packing to
    /// write (every `pack_*` writes every column below `n` of every row).
    fn reset(&mut self, k: usize, n: usize) {
        let nr = self.kernel.nr();
        let panels = n.div_ceil(nr);
        self.k = k;
        self.n = n;
        ensure_len(&mut self.panels, panels * k * nr);
        let cols = n - (panels.max(1) - 1) * nr;
        if panels > 0 && cols < nr {
            let last = &mut self.packed_mut()[(panels - 1) * k * nr..];
            for row in last.chunks_exact_mut(nr) {
                row[cols..].fill(0.0);
            }
        }
        self.bias.clear();
        self.bias.resize(panels * nr, 0.0);
    }

    /// Rows of the matrix (the inner dimension of a product).
    pub fn k(&self) -> usize {
        self.k
    }

    /// Columns of the matrix (of the product).
    pub fn n(&self) -> usize {
        self.n
    }

    /// The kernel it is packed for.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The packed panels of this matrix (the buffer may be longer, left from
    /// a larger matrix packed into it before).
    #[cfg(test)]
    fn packed(&self) -> &[f32] {
        &self.panels[..self.packed_len()]
    }

    /// The packed panels of this matrix, to write (the buffer may be longer).
    fn packed_mut(&mut self) -> &mut [f32] {
        let len = self.packed_len();
        &mut self.panels[..len]
    }

    /// Values in the panels of this matrix.
    fn packed_len(&self) -> usize {
        self.panel_count() * self.k * self.kernel.nr()
    }

    fn panel_count(&self) -> usize {
        self.n.div_ceil(self.kernel.nr())
    }

    /// Multiply-adds of a product with `m` rows.
    pub fn macs(&self, m: usize) -> usize {
        m * self.k * self.n
    }
}

/// Products smaller than this many multiply-adds stay on one thread.
pub const PARALLEL_MACS: usize = 1 << 20;

/// `C[m × n] = bias + A[m × k] · B`, with A row-major at stride `lda` and C
/// at stride `ldc`. A is first copied into blocks of interleaved rows (so
/// the kernel reads it at constant offsets). Large products are split over
/// two threads (feature `parallel`) by rows, at a block boundary, each
/// thread packing its own rows; every element of C is computed the same way
/// whatever the split, so the result does not depend on it.
///
/// Panics if the slices are too short for the shapes.
pub fn matmul(a: &[f32], lda: usize, m: usize, b: &PackedMatrix, c: &mut [f32], ldc: usize) {
    if m == 0 || b.n == 0 {
        return;
    }
    assert!(lda >= b.k, "A's stride is shorter than its rows");
    assert!(
        a.len() >= (m - 1) * lda + b.k,
        "A is too short for {m} rows"
    );
    check_output(m, b, c, ldc);
    if b.macs(m) >= PARALLEL_MACS && crate::team::active() {
        return matmul_shared(a, lda, m, b, c, ldc);
    }
    #[cfg(feature = "parallel")]
    if b.macs(m) >= PARALLEL_MACS && rayon::current_num_threads() > 1 {
        if let Some(split) = row_split(m, b.kernel) {
            let (top, bottom) = c.split_at_mut(split * ldc);
            rayon::join(
                || matmul_rows(&a[..(split - 1) * lda + b.k], lda, split, b, top, ldc),
                || matmul_rows(&a[split * lda..], lda, m - split, b, bottom, ldc),
            );
            return;
        }
    }
    matmul_rows(a, lda, m, b, c, ldc);
}

/// Chunks of a product that the threads of a [`crate::team::Team`] claim.
const SHARED_CHUNKS: usize = 8;

/// [`matmul`] as chunks of whole row blocks shared with this thread's team
/// ([`crate::team::share`]); the shapes were checked by the caller.
fn matmul_shared(a: &[f32], lda: usize, m: usize, b: &PackedMatrix, c: &mut [f32], ldc: usize) {
    let unit = b.kernel.block_rows(0);
    let per = m.div_ceil(unit).div_ceil(SHARED_CHUNKS).max(1) * unit;
    let out = crate::team::RowsPtr(c.as_mut_ptr());
    crate::team::share(m.div_ceil(per), &|i| {
        let first = i * per;
        let rows = per.min(m - first);
        let a_rows = &a[first * lda..first * lda + (rows - 1) * lda + b.k];
        // SAFETY: chunk i alone writes rows first..first + rows of C, which
        // `check_output` found inside `c`.
        let c_rows =
            unsafe { std::slice::from_raw_parts_mut(out.at(first * ldc), (rows - 1) * ldc + b.n) };
        matmul_rows(a_rows, lda, rows, b, c_rows, ldc);
    });
}

/// `C[m × n] = Aᵀ · B` where `at` holds A's transpose, `k × m` row-major at
/// stride `ldat` (a weight gradient `Xᵀ·dY` without materialising `Xᵀ`: A's
/// columns are read as it is packed). The same blocks and sums as
/// [`matmul`] of the transposed matrix, so the result is bit-for-bit the same;
/// split over two threads the same way.
///
/// Panics if the slices are too short for the shapes.
pub fn matmul_transposed(
    at: &[f32],
    ldat: usize,
    m: usize,
    b: &PackedMatrix,
    c: &mut [f32],
    ldc: usize,
) {
    if m == 0 || b.n == 0 {
        return;
    }
    assert!(ldat >= m, "Aᵀ's stride is shorter than its rows");
    assert!(
        b.k == 0 || at.len() >= (b.k - 1) * ldat + m,
        "Aᵀ is too short for {m} columns"
    );
    check_output(m, b, c, ldc);
    let rows = |first: usize, count: usize, c: &mut [f32]| {
        with_packed_a(|packed| {
            pack_columns_into(packed, at, ldat, first, count, b.k, b.kernel);
            // SAFETY: the shapes were checked above; `c` is this thread's own rows.
            unsafe { matmul_panels(packed, count, b, c.as_mut_ptr(), ldc) }
        })
    };
    #[cfg(feature = "parallel")]
    if b.macs(m) >= PARALLEL_MACS && rayon::current_num_threads() > 1 {
        if let Some(split) = row_split(m, b.kernel) {
            let (top, bottom) = c.split_at_mut(split * ldc);
            rayon::join(|| rows(0, split, top), || rows(split, m - split, bottom));
            return;
        }
    }
    rows(0, m, c);
}

crate::ops::multiversion! {
    /// Rows `first..first + m` of A packed as [`pack_rows_into`] packs them,
    /// read from A's transpose `at` (`k × ·` at stride `ldat`): each block's
    /// k-th line is a contiguous run of `at`'s row k. The rows of `at` are
    /// taken [`PACK_TILE_LINES`] at a time across every block, so the cache
    /// lines a tile reads serve each block that shares them while in L1.
    pub fn pack_columns_into(out: &mut Vec<f32>, at: &[f32], ldat: usize, first: usize, m: usize, k: usize, kernel: Kernel) {
    ensure_len(out, packed_len(m, k, kernel));
    for k0 in (0..k).step_by(PACK_TILE_LINES) {
        let lines = PACK_TILE_LINES.min(k - k0);
        let (mut row, mut start) = (0, 0);
        while row < m {
            let w = kernel.block_rows(m - row);
            let take = w.min(m - row);
            let tile = &mut out[start + k0 * w..start + (k0 + lines) * w];
            copy_runs(tile, w, &at[k0 * ldat + first + row..], ldat, lines, take);
            if take < w {
                for line in tile.chunks_exact_mut(w) {
                    line[take..].fill(0.0);
                }
            }
            row += w;
            start += w * k;
        }
    }
}
}

/// Rows of A's transpose per tile in [`pack_columns_into`] (64 rows of a
/// 1 024-wide matrix are 256 kB; the lines one block column reads, 4 kB).
const PACK_TILE_LINES: usize = 64;

/// Values of A packed in blocks for `m` rows of `k` ([`pack_rows_into`]).
fn packed_len(m: usize, k: usize, kernel: Kernel) -> usize {
    let (mut row, mut len) = (0, 0);
    while row < m {
        let w = kernel.block_rows(m - row);
        len += w * k;
        row += w;
    }
    len
}

/// Panics unless C holds `m` rows of `b.n` at stride `ldc` and `b`'s kernel runs here.
fn check_output(m: usize, b: &PackedMatrix, c: &[f32], ldc: usize) {
    assert!(ldc >= b.n, "C's stride is shorter than its rows");
    assert!(
        c.len() >= (m - 1) * ldc + b.n,
        "C is too short for {m} rows"
    );
    assert!(
        b.kernel.is_available(),
        "kernel {} is not available here",
        b.kernel.name()
    );
}

/// Where to split `m` rows between two threads: a multiple of the short
/// block (6 on AVX-512, else `mr`) near the middle, `None` if too few rows.
#[cfg(feature = "parallel")]
fn row_split(m: usize, kernel: Kernel) -> Option<usize> {
    let unit = kernel.block_rows(0);
    let split = ((m / 2 + unit / 2) / unit) * unit;
    (split > 0 && split < m).then_some(split)
}

/// The whole product for `m` rows on the current thread.
fn matmul_rows(a: &[f32], lda: usize, m: usize, b: &PackedMatrix, c: &mut [f32], ldc: usize) {
    with_packed_a(|packed_a| {
        pack_rows_into(packed_a, a, lda, m, b.k, b.kernel);
        // SAFETY: the shapes were checked by `matmul`; `c` is this thread's own rows.
        unsafe { matmul_panels(packed_a, m, b, c.as_mut_ptr(), ldc) }
    })
}

crate::ops::multiversion! {
    /// A's rows into `out` (its length set to fit) in blocks
    /// ([`Kernel::block_rows`] wide), each block k-major (`block[kk · w + r]`),
    /// the last block zero-padded.
    pub fn pack_rows_into(out: &mut Vec<f32>, a: &[f32], lda: usize, m: usize, k: usize, kernel: Kernel) {
    ensure_len(out, packed_len(m, k, kernel));
    let (mut row, mut start) = (0, 0);
    while row < m {
        let w = kernel.block_rows(m - row);
        let block = &mut out[start..start + w * k];
        let take = w.min(m - row);
        let first = &a[row * lda..];
        match (take, w) {
            (6, 6) => pack_full_block::<6>(block, first, lda, k),
            (12, 12) => pack_full_block::<12>(block, first, lda, k),
            (4, 4) => pack_full_block::<4>(block, first, lda, k),
            _ => pack_partial_block(block, first, lda, k, w, take),
        }
        row += w;
        start += w * k;
    }
}
}

/// A block of `take ≤ w` rows (the last one, or a width without a fixed
/// copy), zero-padded to `w`.
fn pack_partial_block(block: &mut [f32], a: &[f32], lda: usize, k: usize, w: usize, take: usize) {
    for (kk, line) in block.chunks_exact_mut(w).enumerate().take(k) {
        for (r, slot) in line.iter_mut().enumerate() {
            *slot = if r < take { a[r * lda + kk] } else { 0.0 };
        }
    }
}

/// Values of k per slice of a product: one panel's slice of B
/// (`KC_VALUES × NR`, 16 kB on AVX2) stays in the L1 cache while the row
/// blocks of a slice of A stream past it.
const KC_VALUES: usize = 256;

/// Values of packed A per slice of rows (192 kB): the rows of A that every
/// panel of B meets in turn stay in the L2 cache.
const MC_VALUES: usize = 48 * 1024;

/// Rows in a slice of A for slices of `kc` values of k: a multiple of every
/// block height (4, 6 and 12), so a slice ends on a block boundary.
fn slice_rows(kc: usize) -> usize {
    (MC_VALUES / kc.max(1) / 12).max(1) * 12
}

/// The product over every panel for `m` rows of packed A, cache-blocked:
/// k in slices of [`KC_VALUES`] (the first slice starts from the bias, the
/// others from the sums so far, so the additions run in the same order as
/// unblocked), and within a slice of k, rows in slices of [`slice_rows`].
///
/// # Safety
/// Shapes as checked by [`matmul`]; `c` must hold `m` rows at stride `ldc`.
unsafe fn matmul_panels(packed_a: &[f32], m: usize, b: &PackedMatrix, c: *mut f32, ldc: usize) {
    let k = b.k;
    let mut k0 = 0;
    loop {
        let kc = KC_VALUES.min(k - k0);
        let rows_per_slice = slice_rows(kc);
        let (mut row, mut offset) = (0, 0);
        while row < m {
            let (mut end, mut end_offset) = (row, offset);
            while end < m && end - row < rows_per_slice {
                let w = b.kernel.block_rows(m - end);
                end += w;
                end_offset += w * k;
            }
            slice_panels(packed_a, m, (row, end.min(m), offset), (k0, kc), b, c, ldc);
            (row, offset) = (end, end_offset);
        }
        k0 += kc;
        if k0 >= k {
            break;
        }
    }
}

/// Every panel of B against rows `first..end` of the `m` rows of packed A
/// (whose first block starts at `offset`), for k in `k0..k0 + kc`.
///
/// # Safety
/// As [`matmul_panels`].
unsafe fn slice_panels(
    packed_a: &[f32],
    m: usize,
    (first, end, offset): (usize, usize, usize),
    (k0, kc): (usize, usize),
    b: &PackedMatrix,
    c: *mut f32,
    ldc: usize,
) {
    let (nr, k) = (b.kernel.nr(), b.k);
    let mut edge = [0.0f32; 12 * 32];
    for p in 0..b.panel_count() {
        let panel = b.panels.as_ptr().add(p * k * nr + k0 * nr);
        let start = if k0 == 0 {
            Start::Bias(b.bias.as_ptr().add(p * nr))
        } else {
            Start::Output
        };
        let col = p * nr;
        let cols = (b.n - col).min(nr);
        let (mut row, mut offset) = (first, offset);
        while row < end {
            let w = b.kernel.block_rows(m - row);
            let rows = (end - row).min(w);
            let a_block = packed_a.as_ptr().add(offset + k0 * w);
            let out = c.add(row * ldc + col);
            if cols == nr {
                block(b.kernel, rows, kc, a_block, panel, start, out, ldc);
            } else {
                if k0 > 0 {
                    for r in 0..rows {
                        std::ptr::copy_nonoverlapping(
                            out.add(r * ldc),
                            edge.as_mut_ptr().add(r * nr),
                            cols,
                        );
                    }
                }
                block(
                    b.kernel,
                    rows,
                    kc,
                    a_block,
                    panel,
                    start,
                    edge.as_mut_ptr(),
                    nr,
                );
                for r in 0..rows {
                    std::ptr::copy_nonoverlapping(
                        edge.as_ptr().add(r * nr),
                        out.add(r * ldc),
                        cols,
                    );
                }
            }
            row += w;
            offset += w * k;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn reference(a: &[f32], m: usize, k: usize, w: &[f32], n: usize, bias: &[f32]) -> Vec<f32> {
        let mut c = vec![0.0f64; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut s = bias[j] as f64;
                for kk in 0..k {
                    s += a[i * k + kk] as f64 * w[kk * n + j] as f64;
                }
                c[i * n + j] = s;
            }
        }
        c.into_iter().map(|v| v as f32).collect()
    }

    /// Seeded values in [−1, 1) for the engine's tests.
    pub(crate) fn data(len: usize, seed: u32) -> Vec<f32> {
        let mut s = seed.wrapping_mul(2654435761).wrapping_add(1);
        (0..len)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 17;
                s ^= s << 5;
                (s as f32 / u32::MAX as f32) * 2.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn every_kernel_matches_the_reference_on_ragged_shapes() {
        for kernel in Kernel::available() {
            for &(m, k, n) in &[
                (1, 1, 1),
                (13, 7, 33),
                (102, 256, 768),
                (25, 64, 102),
                (5, 168, 40),
                (57, 8, 256),
            ] {
                let a = data(m * k, 1);
                let w = data(k * n, 2);
                let bias = data(n, 3);
                let b = PackedMatrix::from_rows(kernel, &w, k, n, Some(&bias));
                let mut c = vec![f32::NAN; m * n];
                matmul(&a, k, m, &b, &mut c, n);
                let want = reference(&a, m, k, &w, n, &bias);
                let err = c
                    .iter()
                    .zip(&want)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0f32, f32::max);
                assert!(
                    err < 1e-4 * (k as f32).sqrt(),
                    "{kernel:?} {m}×{k}×{n}: max error {err}"
                );
            }
        }
    }

    #[test]
    fn a_product_cut_into_slices_of_k_and_rows_sums_in_the_unsliced_order() {
        // k over three slices, rows over two slices on either thread of a
        // split product, a ragged last block and a ragged last panel: every
        // sum must be bias then k ascending, one rounding per step (fused on
        // the FMA kernels), as if uncut.
        let (m, k, n) = (2 * slice_rows(KC_VALUES) + 29, 2 * KC_VALUES + 37, 45);
        let a = data(m * k, 11);
        let w = data(k * n, 12);
        let bias = data(n, 13);
        for kernel in Kernel::available() {
            let fused = matches!(kernel, Kernel::Avx2 | Kernel::Avx512);
            let b = PackedMatrix::from_rows(kernel, &w, k, n, Some(&bias));
            let mut c = vec![f32::NAN; m * n];
            matmul(&a, k, m, &b, &mut c, n);
            for i in 0..m {
                for j in 0..n {
                    let mut s = bias[j];
                    for l in 0..k {
                        s = if fused {
                            a[i * k + l].mul_add(w[l * n + j], s)
                        } else {
                            s + a[i * k + l] * w[l * n + j]
                        };
                    }
                    assert_eq!(
                        c[i * n + j].to_bits(),
                        s.to_bits(),
                        "{} ({i}, {j})",
                        kernel.name()
                    );
                }
            }
        }
    }

    #[test]
    fn strided_operands_leave_other_columns_alone() {
        let kernel = Kernel::detect();
        let (m, k, n) = (9, 16, 20);
        let a_full = data(m * 40, 4);
        let w = data(k * n, 5);
        let b = PackedMatrix::from_rows(kernel, &w, k, n, None);
        let mut c = vec![7.0f32; m * 50];
        matmul(&a_full[3..], 40, m, &b, &mut c[10..], 50);
        let a: Vec<f32> = (0..m)
            .flat_map(|i| a_full[3 + i * 40..3 + i * 40 + k].to_vec())
            .collect();
        let want = reference(&a, m, k, &w, n, &vec![0.0; n]);
        for i in 0..m {
            for j in 0..50 {
                let got = c[i * 50 + j];
                if (10..30).contains(&j) {
                    assert!((got - want[i * n + j - 10]).abs() < 1e-4);
                } else {
                    assert_eq!(got, 7.0, "column {j} of row {i} was touched");
                }
            }
        }
    }

    #[test]
    fn strided_and_transposed_packing_agree_with_the_generic_one() {
        let kernel = Kernel::detect();
        let src = data(20 * 50, 9);
        let (k, n) = (13, 37);
        let mut generic = PackedMatrix::empty(kernel);
        generic.pack_with(k, n, |r, c| src[r * 50 + 3 + c]);
        let mut direct = PackedMatrix::empty(kernel);
        direct.pack_rows_of(&src[3..], 50, k, n);
        assert_eq!(generic.packed(), direct.packed());
        let (k, n) = (11, 19);
        generic.pack_with(k, n, |r, c| src[c * 50 + 5 + r]);
        direct.pack_transposed_of(&src[5..], 50, k, n);
        assert_eq!(generic.packed(), direct.packed());
    }

    #[test]
    fn a_buffer_packed_after_a_larger_matrix_gives_the_fresh_product() {
        for kernel in Kernel::available() {
            let (m, k, n) = (14, 9, 21);
            let a = data(m * k, 14);
            let w = data(k * n, 15);
            let fresh = PackedMatrix::from_rows(kernel, &w, k, n, None);
            let mut reused = PackedMatrix::empty(kernel);
            reused.pack_with(40, 70, |r, c| (r * 70 + c) as f32);
            reused.pack_rows_of(&w, n, k, n);
            let (mut want, mut got) = (vec![0.0; m * n], vec![0.0; m * n]);
            matmul(&a, k, m, &fresh, &mut want, n);
            matmul(&a, k, m, &reused, &mut got, n);
            assert_eq!(got, want, "{}", kernel.name());
        }
    }

    #[test]
    fn products_are_bit_for_bit_repeatable() {
        let kernel = Kernel::detect();
        let (m, k, n) = (102, 256, 1024);
        let a = data(m * k, 6);
        let b = PackedMatrix::from_rows(kernel, &data(k * n, 7), k, n, Some(&data(n, 8)));
        let run = || {
            let mut c = vec![0.0; m * n];
            matmul(&a, k, m, &b, &mut c, n);
            c
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn the_transposed_product_is_bit_for_bit_the_product_of_the_transpose() {
        for kernel in Kernel::available() {
            // Rows that split over two threads and a ragged last block.
            for (m, k, n) in [(3264, 256, 40), (37, 45, 29)] {
                let a = data(m * k, 9);
                let mut at = vec![0.0; k * m];
                for i in 0..m {
                    for l in 0..k {
                        at[l * m + i] = a[i * k + l];
                    }
                }
                let b = PackedMatrix::from_rows(kernel, &data(k * n, 10), k, n, None);
                let (mut want, mut got) = (vec![0.0; m * n], vec![0.0; m * n]);
                matmul(&a, k, m, &b, &mut want, n);
                matmul_transposed(&at, m, m, &b, &mut got, n);
                assert_eq!(got, want, "{} {m} × {k} × {n}", kernel.name());
            }
        }
    }
}
