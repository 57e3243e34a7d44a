//! Matrix products against a right-hand side packed once into panels.
//!
//! A weight matrix `W[k × n]` is rearranged at load into `⌈n / NR⌉` panels
//! of `k × NR` values (zero-padded on the right), the layout the
//! micro-kernels stream through; the bias is padded the same way. A product
//! walks the panels (split over two threads when it is large enough) and,
//! inside a panel, blocks of `MR` rows of A.

use crate::kernels::{block, Kernel};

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
    pub fn from_rows(kernel: Kernel, weight: &[f32], k: usize, n: usize, bias: Option<&[f32]>) -> PackedMatrix {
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
        PackedMatrix { kernel, k: 0, n: 0, panels: Vec::new(), bias: Vec::new() }
    }

    /// Packs `k × n` values given by `value(row, col)`, reusing the buffers;
    /// the bias is zero.
    pub fn pack_with(&mut self, k: usize, n: usize, value: impl Fn(usize, usize) -> f32) {
        let nr = self.kernel.nr();
        let panels = n.div_ceil(nr);
        self.k = k;
        self.n = n;
        self.panels.clear();
        self.panels.resize(panels * k * nr, 0.0);
        for p in 0..panels {
            let base = p * k * nr;
            let cols = (n - p * nr).min(nr);
            for row in 0..k {
                let dst = &mut self.panels[base + row * nr..base + row * nr + cols];
                for (j, d) in dst.iter_mut().enumerate() {
                    *d = value(row, p * nr + j);
                }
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

    fn panel_count(&self) -> usize {
        self.n.div_ceil(self.kernel.nr())
    }

    /// Multiply-adds of a product with `m` rows.
    pub fn macs(&self, m: usize) -> usize {
        m * self.k * self.n
    }
}

/// A raw pointer that may cross to the other worker: the two halves of a
/// product write disjoint columns of C.
#[derive(Clone, Copy)]
struct SharedOut(*mut f32);
unsafe impl Send for SharedOut {}
unsafe impl Sync for SharedOut {}

/// Products smaller than this many multiply-adds stay on one thread.
pub const PARALLEL_MACS: usize = 1 << 20;

/// `C[m × n] = bias + A[m × k] · B`, with A row-major at stride `lda` and C
/// at stride `ldc`. A is first copied into blocks of `MR` interleaved rows
/// (so the kernel reads it at constant offsets); large products are then
/// split over two threads (feature `parallel`) by columns, so the result
/// does not depend on the split.
///
/// Panics if the slices are too short for the shapes.
pub fn matmul(a: &[f32], lda: usize, m: usize, b: &PackedMatrix, c: &mut [f32], ldc: usize) {
    if m == 0 || b.n == 0 {
        return;
    }
    assert!(lda >= b.k && ldc >= b.n, "strides shorter than the rows");
    assert!(a.len() >= (m - 1) * lda + b.k, "A is too short for {m} rows");
    assert!(c.len() >= (m - 1) * ldc + b.n, "C is too short for {m} rows");
    assert!(b.kernel.is_available(), "kernel {} is not available here", b.kernel.name());
    let packed_a = pack_rows(a, lda, m, b.k, b.kernel.mr());
    let panels = b.panel_count();
    let out = SharedOut(c.as_mut_ptr());
    #[cfg(feature = "parallel")]
    if b.macs(m) >= PARALLEL_MACS && panels >= 2 && rayon::current_num_threads() > 1 {
        let half = panels / 2;
        rayon::join(
            || unsafe { matmul_panels(&packed_a, m, b, out, ldc, 0..half) },
            || unsafe { matmul_panels(&packed_a, m, b, out, ldc, half..panels) },
        );
        return;
    }
    // SAFETY: the shapes were checked above; one thread writes all of C.
    unsafe { matmul_panels(&packed_a, m, b, out, ldc, 0..panels) }
}

/// A's rows in blocks of `mr`, each block k-major (`block[kk · mr + r]`),
/// the last block zero-padded.
fn pack_rows(a: &[f32], lda: usize, m: usize, k: usize, mr: usize) -> Vec<f32> {
    let blocks = m.div_ceil(mr);
    let mut out = vec![0.0f32; blocks * k * mr];
    for (bi, block) in out.chunks_exact_mut(k * mr).enumerate() {
        for r in 0..mr.min(m - bi * mr) {
            let row = &a[(bi * mr + r) * lda..(bi * mr + r) * lda + k];
            for (kk, v) in row.iter().enumerate() {
                block[kk * mr + r] = *v;
            }
        }
    }
    out
}

/// The product restricted to a range of panels (columns).
///
/// # Safety
/// Shapes as checked by [`matmul`]; no other thread may write these columns.
unsafe fn matmul_panels(packed_a: &[f32], m: usize, b: &PackedMatrix, c: SharedOut, ldc: usize, panels: std::ops::Range<usize>) {
    let (nr, mr, k) = (b.kernel.nr(), b.kernel.mr(), b.k);
    let mut edge = [0.0f32; 12 * 32];
    for p in panels {
        let panel = b.panels.as_ptr().add(p * k * nr);
        let bias = b.bias.as_ptr().add(p * nr);
        let col = p * nr;
        let cols = (b.n - col).min(nr);
        for (bi, row) in (0..m).step_by(mr).enumerate() {
            let rows = (m - row).min(mr);
            let a_block = packed_a.as_ptr().add(bi * k * mr);
            if cols == nr {
                block(b.kernel, rows, k, a_block, panel, bias, c.0.add(row * ldc + col), ldc);
            } else {
                block(b.kernel, rows, k, a_block, panel, bias, edge.as_mut_ptr(), nr);
                for r in 0..rows {
                    std::ptr::copy_nonoverlapping(edge.as_ptr().add(r * nr), c.0.add((row + r) * ldc + col), cols);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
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

    fn data(len: usize, seed: u32) -> Vec<f32> {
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
            for &(m, k, n) in &[(1, 1, 1), (13, 7, 33), (102, 256, 768), (25, 64, 102), (5, 168, 40), (57, 8, 256)] {
                let a = data(m * k, 1);
                let w = data(k * n, 2);
                let bias = data(n, 3);
                let b = PackedMatrix::from_rows(kernel, &w, k, n, Some(&bias));
                let mut c = vec![f32::NAN; m * n];
                matmul(&a, k, m, &b, &mut c, n);
                let want = reference(&a, m, k, &w, n, &bias);
                let err = c.iter().zip(&want).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
                assert!(err < 1e-4 * (k as f32).sqrt(), "{kernel:?} {m}×{k}×{n}: max error {err}");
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
        let a: Vec<f32> = (0..m).flat_map(|i| a_full[3 + i * 40..3 + i * 40 + k].to_vec()).collect();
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
}
