//! The three matrix products of a dense layer's forward and backward pass,
//! in f32 (the packed SIMD kernels) or in bf16 with f32 sums (AMX tiles or
//! AVX512-BF16, [`crate::amx`]):
//! `Y = X·W`, `dX = dY·Wᵀ` and `dW = Xᵀ·dY`.

use crate::amx::{self, PackedBf16};
use crate::gemm::{matmul, matmul_transposed, PackedMatrix};
use crate::kernels::Kernel;
use std::cell::RefCell;

thread_local! {
    /// This thread's packed right-hand side, reused by the next product.
    static PACKED_B: RefCell<Option<PackedMatrix>> = const { RefCell::new(None) };
}

/// Runs `f` with this thread's packing buffer for B (a fresh one while it
/// is in use, as when a thread waiting inside a product steals another).
fn with_packed_b<R>(f: impl FnOnce(&mut PackedMatrix) -> R) -> R {
    PACKED_B.with(|cell| match cell.try_borrow_mut() {
        Ok(mut slot) => f(slot.get_or_insert_with(|| PackedMatrix::empty(Kernel::detect()))),
        Err(_) => f(&mut PackedMatrix::empty(Kernel::detect())),
    })
}

thread_local! {
    /// This thread's bf16 packing of B, reused by the next bf16 product.
    static PACKED_BF16: RefCell<Option<PackedBf16>> = const { RefCell::new(None) };
}

/// Runs `f` with this thread's bf16 packing buffer (a fresh one while it is
/// in use).
fn with_packed_bf16<R>(f: impl FnOnce(&mut PackedBf16) -> R) -> R {
    PACKED_BF16.with(|cell| match cell.try_borrow_mut() {
        Ok(mut slot) => f(slot.get_or_insert_with(PackedBf16::empty)),
        Err(_) => f(&mut PackedBf16::empty()),
    })
}

/// The arithmetic of the products.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// f32 products on the best SIMD kernel of the CPU (the reference path).
    F32,
    /// bf16 products with f32 sums on AMX tiles or AVX512-BF16; f32
    /// everywhere else.
    Bf16,
}

impl Precision {
    /// The fastest precision this CPU trains in: bf16 where AMX or
    /// AVX512-BF16 runs, else f32.
    pub fn fastest() -> Precision {
        if amx::available() {
            Precision::Bf16
        } else {
            Precision::F32
        }
    }

    /// The precision's name, as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Bf16 => "bf16",
        }
    }
}

/// `c[m × n] = a[m × k] · b[k × n]` (all row-major, `c` overwritten).
pub fn nn(p: Precision, a: &[f32], m: usize, k: usize, b: &[f32], n: usize, c: &mut [f32]) {
    if m == 0 || n == 0 {
        return;
    }
    if p == Precision::Bf16 && amx::available() {
        let done = with_packed_bf16(|packed| {
            packed.repack_rows(b, k, n);
            amx::matmul_bf16(a, m, packed, c).is_ok()
        });
        if done {
            return;
        }
    }
    with_packed_b(|packed| {
        packed.pack_rows_of(b, n, k, n);
        matmul(a, k, m, packed, c, n);
    });
}

/// `c[m × n] = a[m × k] · bᵀ` with `b` stored row-major as `n × k`.
pub fn nt(p: Precision, a: &[f32], m: usize, k: usize, b: &[f32], n: usize, c: &mut [f32]) {
    if m == 0 || n == 0 {
        return;
    }
    if p == Precision::Bf16 && amx::available() {
        let done = with_packed_bf16(|packed| {
            packed.repack_transposed(b, k, n);
            amx::matmul_bf16(a, m, packed, c).is_ok()
        });
        if done {
            return;
        }
    }
    with_packed_b(|packed| {
        packed.pack_transposed_of(b, k, k, n);
        matmul(a, k, m, packed, c, n);
    });
}

/// `c[m × n] = aᵀ · b` with `a` stored row-major as `k × m` and `b` as
/// `k × n`: a weight gradient `Xᵀ·dY`, summed over the `k` rows.
pub fn tn(p: Precision, a: &[f32], k: usize, m: usize, b: &[f32], n: usize, c: &mut [f32]) {
    if m == 0 || n == 0 {
        return;
    }
    if p == Precision::Bf16 && amx::available() {
        let done = with_packed_bf16(|packed| {
            packed.repack_rows(b, k, n);
            amx::matmul_bf16_transposed(a, m, packed, c).is_ok()
        });
        if done {
            return;
        }
    }
    with_packed_b(|packed| {
        packed.pack_rows_of(b, n, k, n);
        matmul_transposed(a, m, m, packed, c, n);
    });
}

/// The transpose of a row-major `rows × cols` matrix.
pub fn transpose(a: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; rows * cols];
    const BLOCK: usize = 32;
    for r0 in (0..rows).step_by(BLOCK) {
        for c0 in (0..cols).step_by(BLOCK) {
            for r in r0..(r0 + BLOCK).min(rows) {
                for c in c0..(c0 + BLOCK).min(cols) {
                    t[c * rows + r] = a[r * cols + c];
                }
            }
        }
    }
    t
}

/// Adds the column sums of a row-major `rows × cols` matrix to `out` (a
/// bias gradient).
pub fn add_column_sums(a: &[f32], cols: usize, out: &mut [f32]) {
    for row in a.chunks_exact(cols) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference(a: &[f32], m: usize, k: usize, b: &[f32], n: usize) -> Vec<f32> {
        let mut c = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|l| a[i * k + l] * b[l * n + j]).sum();
            }
        }
        c
    }

    fn data(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| (((i as u32).wrapping_mul(2_654_435_761) ^ seed) % 1000) as f32 / 500.0 - 1.0)
            .collect()
    }

    #[test]
    fn the_three_products_agree_with_the_definition() {
        for (m, k, n) in [(37, 45, 29), (256, 306, 200), (160, 64, 768)] {
            products_agree(m, k, n);
        }
    }

    fn products_agree(m: usize, k: usize, n: usize) {
        let a = data(m * k, 1);
        let b = data(k * n, 2);
        let want = reference(&a, m, k, &b, n);
        for p in [Precision::F32, Precision::fastest()] {
            let tol = if p == Precision::F32 {
                1e-4
            } else {
                0.02 * (k as f32).sqrt()
            };
            let mut c = vec![0.0; m * n];
            nn(p, &a, m, k, &b, n, &mut c);
            let worst = c
                .iter()
                .zip(&want)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            assert!(worst < tol, "{p:?} nn: {worst}");
            let bt = transpose(&b, k, n);
            nt(p, &a, m, k, &bt, n, &mut c);
            let worst = c
                .iter()
                .zip(&want)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            assert!(worst < tol, "{p:?} nt: {worst}");
            let at = transpose(&a, m, k);
            tn(p, &at, k, m, &b, n, &mut c);
            let worst = c
                .iter()
                .zip(&want)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max);
            assert!(worst < tol, "{p:?} tn: {worst}");
        }
    }
}
