//! Register-blocked micro-kernels: `C[mr × NR] = bias + A[mr × k] · B[k × NR]`
//! for one packed panel of B, one per instruction set.
//!
//! Each kernel keeps the whole `mr × NR` block of C in registers while it
//! walks k, so every loaded B vector feeds `mr` fused multiply-adds. The
//! order of the additions is fixed (k ascending), which makes every kernel
//! deterministic; different kernels differ only in rounding (FMA or not).

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod scalar;
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128;

/// An instruction set the engine can run on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// x86-64 AVX-512F: 12 × 32 blocks in 24 zmm accumulators.
    Avx512,
    /// x86-64 AVX2 + FMA: 6 × 16 blocks in 12 ymm accumulators.
    Avx2,
    /// wasm32 SIMD128 (`-C target-feature=+simd128`): 4 × 8 blocks.
    Simd128,
    /// Portable Rust (the compiler vectorises what it can): 4 × 8 blocks.
    Scalar,
}

impl Kernel {
    /// The fastest kernel this CPU (or this wasm build) supports.
    pub fn detect() -> Kernel {
        Kernel::available()
            .into_iter()
            .next()
            .unwrap_or(Kernel::Scalar)
    }

    /// Every kernel this CPU (or this wasm build) can run, fastest first.
    pub fn available() -> Vec<Kernel> {
        let mut out = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                out.push(Kernel::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                out.push(Kernel::Avx2);
            }
        }
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        out.push(Kernel::Simd128);
        out.push(Kernel::Scalar);
        out
    }

    /// Whether this CPU (or wasm build) can run the kernel.
    pub fn is_available(self) -> bool {
        Kernel::available().contains(&self)
    }

    /// Columns per packed panel of B.
    pub fn nr(self) -> usize {
        match self {
            Kernel::Avx512 => 32,
            Kernel::Avx2 => 16,
            Kernel::Simd128 | Kernel::Scalar => 8,
        }
    }

    /// Rows of C per block.
    pub fn mr(self) -> usize {
        match self {
            Kernel::Avx512 => 12,
            Kernel::Avx2 => 6,
            Kernel::Simd128 | Kernel::Scalar => 4,
        }
    }

    /// Rows in the next block of A when `remaining` rows are left: `mr`, or
    /// 6 for a short tail on AVX-512 (which has a 6-row variant).
    pub fn block_rows(self, remaining: usize) -> usize {
        match self {
            Kernel::Avx512 if remaining <= 6 => 6,
            k => k.mr(),
        }
    }

    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Avx512 => "avx512",
            Kernel::Avx2 => "avx2",
            Kernel::Simd128 => "simd128",
            Kernel::Scalar => "scalar",
        }
    }
}

/// Where a block's sums start.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Start {
    /// From a bias of `NR` values: `C = bias + A·B`.
    Bias(*const f32),
    /// From what C holds (the sums of an earlier slice of k): `C += A·B`.
    /// Each sum goes on in the same order as if k had not been cut, so a
    /// product done in slices of k is bit for bit the product done whole.
    Output,
}

/// One block: `C[rows × NR] = start + A[w × k] · B[k × NR]`, where A is
/// packed w-interleaved (`a[kk · w + r]`, zero rows past the end), w is
/// [`Kernel::block_rows`] of the rows left, and only the first `rows` rows
/// of C are read (for [`Start::Output`]) and written.
///
/// # Safety
/// `kernel` must be available on this CPU; `a` must hold `k × MR` values,
/// `b` `k × NR` (one packed panel), a bias `NR`; `c` must have room for
/// `rows ≤ MR` rows of `NR` values at stride `ldc`.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn block(
    kernel: Kernel,
    rows: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    start: Start,
    c: *mut f32,
    ldc: usize,
) {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => avx512::block(rows, k, a, b, start, c, ldc),
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => avx2::block(rows, k, a, b, start, c, ldc),
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        Kernel::Simd128 => simd128::block(rows, k, a, b, start, c, ldc),
        _ => scalar::block(rows, k, a, b, start, c, ldc),
    }
}
