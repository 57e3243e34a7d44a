//! bf16 matrix products with f32 accumulation: the product kernel of the
//! CPU trainer's fast path, on Intel AMX tiles (x86-64 with `amx_bf16`,
//! Sapphire Rapids and later; Linux 5.16+) or, where there are none, on
//! AVX512-BF16 dot products ([`dot`]: AMD Zen 4 and later).
//!
//! `C[m × n] = A[m × k] · B[k × n]`: A and B are rounded to bf16 (round to
//! nearest even), every product is summed in f32 (`tdpbf16ps` or
//! `vdpbf16ps`). A is packed per call into 16-row tiles of 32 bf16; B is
//! packed once into 16-column panels in the pair-interleaved ("VNNI") layout
//! both instructions read: one tile row holds `B[2i][j], B[2i+1][j]` for 16
//! columns `j`. Each step of the tile micro-kernel keeps a 32 × 32 block of C
//! in four tile registers and feeds it two A tiles and two B tiles (32
//! values of k).
//!
//! The process must ask Linux for the tile state once
//! (`arch_prctl(ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA)`); [`available`]
//! does that and answers false where neither unit runs, so callers fall
//! back to the f32 kernels in [`crate::gemm`].

#[cfg(target_arch = "x86_64")]
pub mod dot;

/// The hardware a bf16 product runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Bf16Unit {
    /// Intel AMX tiles (`tdpbf16ps`, 16 × 16 × 32 per instruction).
    Amx,
    /// AVX512-BF16 (`vdpbf16ps`, 16 pairs per instruction).
    Avx512Bf16,
}

impl Bf16Unit {
    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Bf16Unit::Amx => "amx",
            Bf16Unit::Avx512Bf16 => "avx512-bf16",
        }
    }
}

/// Every unit this CPU and OS run bf16 products on, fastest first.
pub fn units() -> Vec<Bf16Unit> {
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
    let mut out = Vec::new();
    #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
    {
        static AMX: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        if *AMX.get_or_init(x86::request_tiles) {
            out.push(Bf16Unit::Amx);
        }
    }
    #[cfg(target_arch = "x86_64")]
    if dot::available() {
        out.push(Bf16Unit::Avx512Bf16);
    }
    out
}

/// The fastest unit for bf16 products here, if any.
pub fn unit() -> Option<Bf16Unit> {
    static UNIT: std::sync::OnceLock<Option<Bf16Unit>> = std::sync::OnceLock::new();
    *UNIT.get_or_init(|| units().first().copied())
}

/// Rounds an f32 to bf16 (nearest, ties to even; NaN stays NaN).
#[inline]
pub fn to_bf16(x: f32) -> u16 {
    // Branch-free so that packing loops vectorise.
    let bits = x.to_bits();
    let rounded = (bits.wrapping_add(0x7FFF + ((bits >> 16) & 1)) >> 16) as u16;
    let quiet_nan = ((bits >> 16) as u16) | 0x0040;
    if x.is_nan() {
        quiet_nan
    } else {
        rounded
    }
}

/// The f32 value of a bf16.
pub fn from_bf16(h: u16) -> f32 {
    f32::from_bits((h as u32) << 16)
}

crate::ops::multiversion! {
/// Writes rows `2i` and `2i+1` of B (`r0`, `r1`) into every panel at
/// `offset`: 16 columns × (r0, r1) pairs per panel.
pub fn interleave_pair(data: &mut [u16], offset: usize, panel_len: usize, r0: &[f32], r1: &[f32]) {
    for (p, (c0, c1)) in r0.chunks(TILE_ROWS).zip(r1.chunks(TILE_ROWS)).enumerate() {
        let dst = &mut data[p * panel_len + offset..p * panel_len + offset + 2 * TILE_ROWS];
        for ((pair, a), b) in dst.chunks_exact_mut(2).zip(c0).zip(c1) {
            pair[0] = to_bf16(*a);
            pair[1] = to_bf16(*b);
        }
    }
}
}

crate::ops::multiversion! {
/// Writes one column of B (`values`, k of them) into a panel at `offset`.
pub fn scatter_column(panel: &mut [u16], offset: usize, values: &[f32]) {
    for (row, v) in values.iter().enumerate() {
        panel[(row / 2) * 32 + offset + row % 2] = to_bf16(*v);
    }
}
}

crate::ops::multiversion! {
/// Rounds a row of A to bf16.
pub fn round_row(dst: &mut [u16], src: &[f32]) {
    for (d, v) in dst.iter_mut().zip(src) {
        *d = to_bf16(*v);
    }
}
}

crate::ops::multiversion! {
/// Rows `first..first + dst.len() / k_pad` of Aᵀ from `at` (`k × m_total`),
/// rounded to bf16, in blocks of 32 values of k.
pub fn round_transposed(dst: &mut [u16], at: &[f32], k: usize, k_pad: usize, m_total: usize, first: usize, m: usize) {
    for l0 in (0..k).step_by(TILE_K) {
        for i in 0..m {
            let row = &mut dst[i * k_pad..i * k_pad + k];
            for l in l0..(l0 + TILE_K).min(k) {
                row[l] = to_bf16(at[l * m_total + first + i]);
            }
        }
    }
}
}

/// The row a pair starts with past an odd k's last row: `n` zeros (none
/// for an even k).
fn zero_row_for_odd(k: usize, n: usize) -> Vec<f32> {
    vec![0.0; if k % 2 == 1 { n } else { 0 }]
}

/// Rows `2·pair` and `2·pair + 1` of `src` (`k` rows of stride `ld`),
/// columns `first..first + n`; the second is `zeros` past the last row.
fn row_pair<'a>(
    src: &'a [f32],
    k: usize,
    ld: usize,
    first: usize,
    n: usize,
    pair: usize,
    zeros: &'a [f32],
) -> (&'a [f32], &'a [f32]) {
    let row = |r: usize| &src[r * ld + first..r * ld + first + n];
    let second = if 2 * pair + 1 < k {
        row(2 * pair + 1)
    } else {
        &zeros[..n]
    };
    (row(2 * pair), second)
}

/// [`round_row`] by the CPU's conversion instruction where it has one.
fn round_row_fastest(dst: &mut [u16], src: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if dot::available() {
        // SAFETY: the CPU runs AVX512-BF16.
        return unsafe { dot::round_row(dst, src) };
    }
    round_row(dst, src)
}

/// [`interleave_pair`] by the CPU's conversion instruction where it has one.
fn interleave_pair_fastest(
    data: &mut [u16],
    offset: usize,
    panel_len: usize,
    r0: &[f32],
    r1: &[f32],
) {
    #[cfg(target_arch = "x86_64")]
    if dot::available() {
        // SAFETY: the CPU runs AVX512-BF16.
        return unsafe { dot::interleave_pair(data, offset, panel_len, r0, r1) };
    }
    interleave_pair(data, offset, panel_len, r0, r1)
}

/// Rows and k values of one A tile, columns of one B panel.
const TILE_ROWS: usize = 16;
/// bf16 values of k in one tile row (64 bytes).
const TILE_K: usize = 32;
/// Rows and columns of C per micro-kernel step (2 × 2 tiles).
const BLOCK: usize = 32;

/// B packed once for [`matmul_bf16`]: 16-column panels, pair-interleaved.
#[derive(Clone, Debug, PartialEq)]
pub struct PackedBf16 {
    k: usize,
    n: usize,
    k_pad: usize,
    n_pad: usize,
    data: Vec<u16>,
}

impl PackedBf16 {
    /// Packs a row-major `b[k × n]`.
    ///
    /// Panics if `b` is shorter than `k * n`.
    pub fn from_rows(b: &[f32], k: usize, n: usize) -> PackedBf16 {
        let mut packed = PackedBf16::empty();
        packed.repack_rows(b, k, n);
        packed
    }

    /// Packs the transpose of a row-major `src[n × k]`: B = srcᵀ (`k × n`),
    /// the right-hand side of `A · Wᵀ` in a backward pass.
    ///
    /// Panics if `src` is shorter than `n * k`.
    pub fn from_transposed(src: &[f32], k: usize, n: usize) -> PackedBf16 {
        let mut packed = PackedBf16::empty();
        packed.repack_transposed(src, k, n);
        packed
    }

    /// An empty packing, for [`PackedBf16::repack_rows`] and
    /// [`PackedBf16::repack_transposed`] to fill.
    pub fn empty() -> PackedBf16 {
        PackedBf16::zeroed(0, 0)
    }

    /// [`PackedBf16::from_rows`] into this packing's buffer (kept between
    /// products, so a training step does not allocate one per product).
    ///
    /// Panics if `b` is shorter than `k * n`.
    pub fn repack_rows(&mut self, b: &[f32], k: usize, n: usize) {
        assert!(b.len() >= k * n, "B is not k × n");
        self.reset(k, n);
        self.fill_rows(b);
    }

    /// [`PackedBf16::from_transposed`] into this packing's buffer.
    ///
    /// Panics if `src` is shorter than `n * k`.
    pub fn repack_transposed(&mut self, src: &[f32], k: usize, n: usize) {
        assert!(src.len() >= k * n, "B is not n × k");
        self.reset(k, n);
        self.fill_transposed(src);
    }

    /// Packs `k × n` values given by `value(row, col)`.
    pub fn pack_with(k: usize, n: usize, value: impl Fn(usize, usize) -> f32) -> PackedBf16 {
        let mut packed = PackedBf16::zeroed(k, n);
        let panel_len = packed.panel_len();
        for p in 0..packed.n_pad / TILE_ROWS {
            for pair in 0..k.div_ceil(2) {
                for col in 0..TILE_ROWS {
                    let j = p * TILE_ROWS + col;
                    for h in 0..2 {
                        let row = 2 * pair + h;
                        if row < k && j < n {
                            packed.data[p * panel_len + pair * 32 + col * 2 + h] =
                                to_bf16(value(row, j));
                        }
                    }
                }
            }
        }
        packed
    }

    /// Writes `b[k × n]` into the zeroed panels.
    fn fill_rows(&mut self, b: &[f32]) {
        let (k, n) = (self.k, self.n);
        let panel_len = self.panel_len();
        let zeros = zero_row_for_odd(k, n);
        for pair in 0..k.div_ceil(2) {
            let (r0, r1) = row_pair(b, k, n, 0, n, pair, &zeros);
            interleave_pair_fastest(&mut self.data, pair * 32, panel_len, r0, r1);
        }
    }

    /// Writes the transpose of `src[n × k]` into the zeroed panels.
    fn fill_transposed(&mut self, src: &[f32]) {
        let (k, n) = (self.k, self.n);
        let panel_len = self.panel_len();
        for j in 0..n {
            let (p, col) = (j / TILE_ROWS, j % TILE_ROWS);
            let panel = &mut self.data[p * panel_len..(p + 1) * panel_len];
            scatter_column(panel, col * 2, &src[j * k..(j + 1) * k]);
        }
    }

    fn zeroed(k: usize, n: usize) -> PackedBf16 {
        let mut packed = PackedBf16 {
            k: 0,
            n: 0,
            k_pad: 0,
            n_pad: 0,
            data: Vec::new(),
        };
        packed.reset(k, n);
        packed
    }

    /// Sets the shape and zeroes the panels (the buffer keeps its capacity).
    fn reset(&mut self, k: usize, n: usize) {
        self.k = k;
        self.n = n;
        self.k_pad = k.div_ceil(TILE_K) * TILE_K;
        self.n_pad = n.div_ceil(BLOCK) * BLOCK;
        let panels = self.n_pad / TILE_ROWS;
        let len = panels * self.panel_len();
        self.data.clear();
        self.data.resize(len, 0);
    }

    fn panel_len(&self) -> usize {
        (self.k_pad / 2) * TILE_ROWS * 2
    }

    /// Rows of B (the product's k).
    pub fn k(&self) -> usize {
        self.k
    }

    /// Columns of B.
    pub fn n(&self) -> usize {
        self.n
    }
}

/// Whether this CPU and OS run bf16 products (AMX tiles or AVX512-BF16);
/// asks Linux for the tile state the first time (the permission holds for
/// the whole process).
pub fn available() -> bool {
    unit().is_some()
}

/// Errors of the bf16 path.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AmxError {
    /// The CPU or the OS runs neither AMX bf16 tiles nor AVX512-BF16.
    #[error("bf16 products (AMX tiles or AVX512-BF16) are not available on this machine")]
    Unavailable,
    /// Slices too short for the shapes.
    #[error("matrix product shapes: {0}")]
    Shape(String),
}

/// The left operand of a product: A itself, or the matrix whose transpose A is.
#[derive(Clone, Copy)]
enum Left<'a> {
    /// A row-major `m × k`.
    Rows(&'a [f32]),
    /// A row-major `k × m`, read as its transpose.
    Transposed(&'a [f32]),
}

/// `c[m × n] = a[m × k] · b` (row-major, `c` overwritten), bf16 products
/// with f32 sums; on two threads with the `parallel` feature (split by
/// 32-row blocks, so the result does not depend on the split).
pub fn matmul_bf16(a: &[f32], m: usize, b: &PackedBf16, c: &mut [f32]) -> Result<(), AmxError> {
    product(unit(), Left::Rows(a), m, b, c)
}

/// [`matmul_bf16`] on the given unit ([`AmxError::Unavailable`] where it
/// does not run): for tests and benchmarks that compare the units.
pub fn matmul_bf16_on(
    unit: Bf16Unit,
    a: &[f32],
    m: usize,
    b: &PackedBf16,
    c: &mut [f32],
) -> Result<(), AmxError> {
    let runs = units().contains(&unit);
    product(runs.then_some(unit), Left::Rows(a), m, b, c)
}

/// `c[m × n] = atᵀ · b` where `at` is row-major `k × m` (a weight gradient
/// `Xᵀ·dY` without materialising `Xᵀ`: the transpose happens while A is
/// rounded to bf16).
pub fn matmul_bf16_transposed(
    at: &[f32],
    m: usize,
    b: &PackedBf16,
    c: &mut [f32],
) -> Result<(), AmxError> {
    product(unit(), Left::Transposed(at), m, b, c)
}

fn product(
    unit: Option<Bf16Unit>,
    a: Left,
    m: usize,
    b: &PackedBf16,
    c: &mut [f32],
) -> Result<(), AmxError> {
    let Some(unit) = unit else {
        return Err(AmxError::Unavailable);
    };
    let a_len = match a {
        Left::Rows(x) | Left::Transposed(x) => x.len(),
    };
    if a_len < m * b.k {
        return Err(AmxError::Shape(format!(
            "A has {a_len} values, not {m} × {}",
            b.k
        )));
    }
    if c.len() < m * b.n {
        return Err(AmxError::Shape(format!(
            "C has {} values, not {m} × {}",
            c.len(),
            b.n
        )));
    }
    if m == 0 || b.n == 0 {
        return Ok(());
    }
    let row_blocks = m.div_ceil(BLOCK);
    let run = |first_block: usize, blocks: usize, c_rows: &mut [f32]| {
        let first = first_block * BLOCK;
        let rows = (blocks * BLOCK).min(m - first);
        product_rows(unit, a, m, first, rows, b, c_rows);
    };
    #[cfg(feature = "parallel")]
    {
        if row_blocks >= 4 {
            let split = row_blocks / 2;
            let (top, bottom) = c[..m * b.n].split_at_mut(split * BLOCK * b.n);
            rayon::join(
                || run(0, split, top),
                || run(split, row_blocks - split, bottom),
            );
            return Ok(());
        }
    }
    run(0, row_blocks, &mut c[..m * b.n]);
    Ok(())
}

/// One thread's rows `first..first + m` of A (of `m_total`): round A to
/// bf16 into tile rows, run the tiles, copy C out of its padding.
fn product_rows(
    unit: Bf16Unit,
    a: Left,
    m_total: usize,
    first: usize,
    m: usize,
    b: &PackedBf16,
    c: &mut [f32],
) {
    let m_pad = m.div_ceil(BLOCK) * BLOCK;
    with_buffers(|a16, c_pad| {
        let a16 = grown(a16, m_pad * b.k_pad);
        match a {
            Left::Rows(a) => {
                for i in 0..m {
                    round_row_fastest(
                        &mut a16[i * b.k_pad..i * b.k_pad + b.k],
                        &a[(first + i) * b.k..(first + i + 1) * b.k],
                    );
                }
            }
            #[cfg(target_arch = "x86_64")]
            Left::Transposed(at) if unit == Bf16Unit::Avx512Bf16 => {
                // SAFETY: the unit runs here; a16 holds k_pad × m_pad values.
                unsafe { dot::pair_rows(a16, at, b.k, b.k_pad, m_total, first, m, m_pad) };
                run_tiles(unit, a16, dot_layout(true), m, m_pad, b, c, c_pad);
                return;
            }
            Left::Transposed(at) => round_transposed(a16, at, b.k, b.k_pad, m_total, first, m),
        }
        // The buffer is reused: its padding of k and of rows is zeroed here.
        for i in 0..m {
            a16[i * b.k_pad + b.k..(i + 1) * b.k_pad].fill(0);
        }
        a16[m * b.k_pad..].fill(0);
        run_tiles(unit, a16, dot_layout(false), m, m_pad, b, c, c_pad);
    });
}

thread_local! {
    /// This thread's bf16 copy of A and padded C, reused by the next product.
    static BUFFERS: std::cell::RefCell<(Vec<u16>, Vec<f32>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Runs `f` with this thread's buffers (fresh ones while they are in use).
fn with_buffers(f: impl FnOnce(&mut Vec<u16>, &mut Vec<f32>)) {
    BUFFERS.with(|cell| match cell.try_borrow_mut() {
        Ok(mut pair) => {
            let (a16, c_pad) = &mut *pair;
            f(a16, c_pad)
        }
        Err(_) => f(&mut Vec::new(), &mut Vec::new()),
    })
}

/// The first `len` values of `v`, grown (never shrunk) to hold them; what
/// an earlier product left there stays.
fn grown<T: Copy + Default>(v: &mut Vec<T>, len: usize) -> &mut [T] {
    if v.len() < len {
        v.resize(len, T::default());
    }
    &mut v[..len]
}

/// The layout of A for the AVX512-BF16 unit: pair-major for a transposed A.
#[cfg(target_arch = "x86_64")]
fn dot_layout(pairs: bool) -> dot::ALayout {
    match pairs {
        true => dot::ALayout::Pairs,
        false => dot::ALayout::Rows,
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn dot_layout(_pairs: bool) {}

/// `c[m × n] = a16 · b` through the unit, via the padded `c_pad` where C's
/// shape is not a whole number of blocks. The tiles read A row-major;
/// `layout` is the AVX512-BF16 unit's.
#[allow(clippy::too_many_arguments)]
fn run_tiles(
    unit: Bf16Unit,
    a16: &[u16],
    #[cfg(target_arch = "x86_64")] layout: dot::ALayout,
    #[cfg(not(target_arch = "x86_64"))] layout: (),
    m: usize,
    m_pad: usize,
    b: &PackedBf16,
    c: &mut [f32],
    c_pad: &mut Vec<f32>,
) {
    // Tiles store straight into C when its shape needs no padding.
    let direct = m == m_pad && b.n == b.n_pad;
    // Every block of the padded C is written by the unit, so it is not zeroed.
    let target: &mut [f32] = if direct {
        &mut c[..m * b.n]
    } else {
        grown(c_pad, m_pad * b.n_pad)
    };
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `unit` runs here (the caller took it from `units()`), and the
    // buffers hold m_pad × k_pad, the packed panels and m_pad × n_pad values.
    unsafe {
        match unit {
            Bf16Unit::Amx => x86::tiles(a16, m_pad, b, target),
            Bf16Unit::Avx512Bf16 => dot::blocks(a16, layout, m_pad, b, target),
        }
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (unit, a16, target, layout);
    if !direct {
        for i in 0..m {
            c[i * b.n..(i + 1) * b.n].copy_from_slice(&c_pad[i * b.n_pad..i * b.n_pad + b.n]);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{PackedBf16, BLOCK, TILE_K, TILE_ROWS};
    use std::arch::asm;

    /// `arch_prctl(ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA)` after checking
    /// CPUID for AMX-TILE and AMX-BF16.
    #[cfg(target_os = "linux")]
    pub fn request_tiles() -> bool {
        let leaf7 = std::arch::x86_64::__cpuid_count(7, 0);
        let amx_bf16 = leaf7.edx & (1 << 22) != 0;
        let amx_tile = leaf7.edx & (1 << 24) != 0;
        if !(amx_bf16 && amx_tile) {
            return false;
        }
        const SYS_ARCH_PRCTL: usize = 158;
        const ARCH_REQ_XCOMP_PERM: usize = 0x1023;
        const XFEATURE_XTILEDATA: usize = 18;
        let ret: isize;
        // SAFETY: a plain Linux system call that only changes this
        // process's permitted extended state.
        unsafe {
            asm!(
                "syscall",
                inlateout("rax") SYS_ARCH_PRCTL as isize => ret,
                in("rdi") ARCH_REQ_XCOMP_PERM,
                in("rsi") XFEATURE_XTILEDATA,
                lateout("rcx") _,
                lateout("r11") _,
                options(nostack),
            );
        }
        ret == 0
    }

    /// The tile configuration: palette 1, eight tiles of 16 rows × 64 bytes
    /// (C: 16 × 16 f32; A: 16 × 32 bf16; B: 16 pairs × 16 columns × 2 bf16).
    fn config() -> [u8; 64] {
        let mut cfg = [0u8; 64];
        cfg[0] = 1;
        for t in 0..8 {
            cfg[16 + 2 * t..18 + 2 * t].copy_from_slice(&64u16.to_le_bytes());
            cfg[48 + t] = TILE_ROWS as u8;
        }
        cfg
    }

    /// `c_pad[m_pad × n_pad] = a16[m_pad × k_pad] · b` on tiles.
    ///
    /// # Safety
    /// The process must have the tile permission ([`request_tiles`]), and the
    /// buffers must have the padded sizes.
    pub unsafe fn tiles(a16: &[u16], m_pad: usize, b: &PackedBf16, c_pad: &mut [f32]) {
        debug_assert!(a16.len() >= m_pad * b.k_pad && c_pad.len() >= m_pad * b.n_pad);
        let cfg = config();
        let a_stride = b.k_pad * 2;
        let c_stride = b.n_pad * 4;
        let panel_len = (b.k_pad / 2) * TILE_ROWS * 2;
        let k_blocks = b.k_pad / TILE_K;
        // SAFETY (whole body): every tile load reads 16 rows of 64 bytes
        // inside the padded buffers; stores write 16 rows of 64 bytes of C.
        unsafe {
            asm!("ldtilecfg [{}]", in(reg) cfg.as_ptr(), options(nostack));
            for rb in 0..m_pad / BLOCK {
                let a0 = a16.as_ptr().add(rb * BLOCK * b.k_pad);
                let a1 = a0.add(TILE_ROWS * b.k_pad);
                for cb in 0..b.n_pad / BLOCK {
                    let b0 = b.data.as_ptr().add(2 * cb * panel_len);
                    let b1 = b0.add(panel_len);
                    asm!(
                        "tilezero tmm0",
                        "tilezero tmm1",
                        "tilezero tmm2",
                        "tilezero tmm3",
                        options(nostack)
                    );
                    for kb in 0..k_blocks {
                        asm!(
                            "tileloadd tmm4, [{a0} + {sa}*1]",
                            "tileloadd tmm5, [{a1} + {sa}*1]",
                            "tileloadd tmm6, [{b0} + {sb}*1]",
                            "tileloadd tmm7, [{b1} + {sb}*1]",
                            "tdpbf16ps tmm0, tmm4, tmm6",
                            "tdpbf16ps tmm1, tmm4, tmm7",
                            "tdpbf16ps tmm2, tmm5, tmm6",
                            "tdpbf16ps tmm3, tmm5, tmm7",
                            a0 = in(reg) a0.add(kb * TILE_K),
                            a1 = in(reg) a1.add(kb * TILE_K),
                            b0 = in(reg) b0.add(kb * TILE_ROWS * 32),
                            b1 = in(reg) b1.add(kb * TILE_ROWS * 32),
                            sa = in(reg) a_stride,
                            sb = in(reg) 64usize,
                            options(nostack)
                        );
                    }
                    let c00 = c_pad.as_mut_ptr().add(rb * BLOCK * b.n_pad + cb * BLOCK);
                    let c01 = c00.add(TILE_ROWS);
                    let c10 = c00.add(TILE_ROWS * b.n_pad);
                    let c11 = c10.add(TILE_ROWS);
                    asm!(
                        "tilestored [{c00} + {sc}*1], tmm0",
                        "tilestored [{c01} + {sc}*1], tmm1",
                        "tilestored [{c10} + {sc}*1], tmm2",
                        "tilestored [{c11} + {sc}*1], tmm3",
                        c00 = in(reg) c00,
                        c01 = in(reg) c01,
                        c10 = in(reg) c10,
                        c11 = in(reg) c11,
                        sc = in(reg) c_stride,
                        options(nostack)
                    );
                }
            }
            asm!("tilerelease", options(nostack));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gemm::tests::data;

    /// The product of the bf16-rounded inputs in f64.
    fn reference(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut c = vec![0f64; m * n];
        let mut mag = vec![0f64; m * n];
        for i in 0..m {
            for p in 0..k {
                let x = from_bf16(to_bf16(a[i * k + p])) as f64;
                for j in 0..n {
                    let y = from_bf16(to_bf16(b[p * n + j])) as f64;
                    c[i * n + j] += x * y;
                    mag[i * n + j] += (x * y).abs();
                }
            }
        }
        (c, mag)
    }

    #[test]
    fn bf16_rounding_is_nearest_even() {
        assert_eq!(to_bf16(1.0), 0x3F80);
        assert_eq!(from_bf16(to_bf16(-2.5)), -2.5);
        // 1 + 2^-8 is exactly between 1 and 1 + 2^-7: ties to the even 1.0.
        assert_eq!(from_bf16(to_bf16(1.0 + 1.0 / 256.0)), 1.0);
        assert_eq!(from_bf16(to_bf16(1.0 + 3.0 / 256.0)), 1.0 + 4.0 / 256.0);
        assert!(from_bf16(to_bf16(f32::NAN)).is_nan());
        assert_eq!(from_bf16(to_bf16(f32::INFINITY)), f32::INFINITY);
    }

    #[test]
    fn products_match_the_reference_on_odd_shapes() {
        let one = PackedBf16::from_rows(&[0.0], 1, 1);
        for missing in [Bf16Unit::Amx, Bf16Unit::Avx512Bf16] {
            if !units().contains(&missing) {
                eprintln!("{} not available here: it is not exercised", missing.name());
                assert_eq!(
                    matmul_bf16_on(missing, &[0.0], 1, &one, &mut [0.0]),
                    Err(AmxError::Unavailable)
                );
            }
        }
        if !available() {
            assert_eq!(
                matmul_bf16(&[0.0], 1, &one, &mut [0.0]),
                Err(AmxError::Unavailable)
            );
        }
        for unit in units() {
            products_match_the_reference_on(unit);
        }
    }

    fn products_match_the_reference_on(unit: Bf16Unit) {
        for &(m, k, n) in &[
            (1, 1, 1),
            (17, 33, 15),
            (64, 256, 96),
            (135, 70, 257),
            (200, 512, 64),
            (230, 1100, 40),
        ] {
            let a = data(m * k, (m * 7 + k) as u32);
            let b = data(k * n, (n * 3 + k) as u32);
            let packed = PackedBf16::from_rows(&b, k, n);
            let mut c = vec![f32::NAN; m * n];
            matmul_bf16_on(unit, &a, m, &packed, &mut c).expect("product");
            let (want, mag) = reference(&a, &b, m, k, n);
            for idx in 0..m * n {
                let err = (c[idx] as f64 - want[idx]).abs();
                assert!(
                    err <= 1e-5 * mag[idx] + 1e-6,
                    "{} {m}×{k}×{n} at {idx}: {} vs {} (err {err})",
                    unit.name(),
                    c[idx],
                    want[idx]
                );
            }
        }
    }

    #[test]
    fn transposed_operands_and_both_packings_agree_with_the_plain_product() {
        if !available() {
            return;
        }
        let (m, k, n) = (70, 45, 37);
        let a = data(m * k, 3);
        let b = data(k * n, 4);
        let mut want = vec![0.0; m * n];
        matmul_bf16(
            &a,
            m,
            &PackedBf16::pack_with(k, n, |r, c| b[r * n + c]),
            &mut want,
        )
        .expect("product");
        let mut at = vec![0.0; k * m];
        for i in 0..m {
            for l in 0..k {
                at[l * m + i] = a[i * k + l];
            }
        }
        let mut bt = vec![0.0; n * k];
        for r in 0..k {
            for c in 0..n {
                bt[c * k + r] = b[r * n + c];
            }
        }
        for (name, packed) in [
            ("rows", PackedBf16::from_rows(&b, k, n)),
            ("transposed", PackedBf16::from_transposed(&bt, k, n)),
        ] {
            let mut got = vec![0.0; m * n];
            matmul_bf16(&a, m, &packed, &mut got).expect("product");
            assert_eq!(got, want, "{name} packing");
            matmul_bf16_transposed(&at, m, &packed, &mut got).expect("product");
            assert_eq!(got, want, "{name} packing, transposed A");
        }
    }

    #[test]
    fn reused_packings_and_buffers_give_the_fresh_product() {
        if !available() {
            return;
        }
        // A large product leaves non-zero values in every reused buffer…
        let (big_m, big_k, big_n) = (96, 130, 70);
        let mut reused = PackedBf16::empty();
        reused.repack_rows(&data(big_k * big_n, 5), big_k, big_n);
        let mut c = vec![0.0; big_m * big_n];
        matmul_bf16(&data(big_m * big_k, 6), big_m, &reused, &mut c).expect("product");
        // …that a smaller one with an odd k and ragged rows must not see.
        let (m, k, n) = (37, 45, 19);
        let (a, b) = (data(m * k, 7), data(k * n, 8));
        let mut want = vec![0.0; m * n];
        matmul_bf16(&a, m, &PackedBf16::from_rows(&b, k, n), &mut want).expect("product");
        reused.repack_rows(&b, k, n);
        let mut got = vec![f32::NAN; m * n];
        matmul_bf16(&a, m, &reused, &mut got).expect("product");
        assert_eq!(got, want, "rows packing reused");
        let mut bt = vec![0.0; n * k];
        for r in 0..k {
            for col in 0..n {
                bt[col * k + r] = b[r * n + col];
            }
        }
        reused.repack_transposed(&bt, k, n);
        matmul_bf16(&a, m, &reused, &mut got).expect("product");
        assert_eq!(got, want, "transposed packing reused");
    }

    #[test]
    fn short_slices_are_refused() {
        if !available() {
            return;
        }
        let b = PackedBf16::from_rows(&data(8 * 4, 1), 8, 4);
        let mut c = vec![0.0; 3 * 4];
        assert!(matches!(
            matmul_bf16(&data(2 * 8, 2), 3, &b, &mut c),
            Err(AmxError::Shape(_))
        ));
        let mut short_c = vec![0.0; 5];
        assert!(matches!(
            matmul_bf16(&data(3 * 8, 2), 3, &b, &mut short_c),
            Err(AmxError::Shape(_))
        ));
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_split() {
        if !available() {
            return;
        }
        let (k, n) = (96, 48);
        let b = PackedBf16::from_rows(&data(k * n, 9), k, n);
        let a = data(160 * k, 4);
        let mut whole = vec![0.0; 160 * n];
        matmul_bf16(&a, 160, &b, &mut whole).expect("product");
        // The first 32 rows on their own (one block, one thread).
        let mut part = vec![0.0; 32 * n];
        matmul_bf16(&a[..32 * k], 32, &b, &mut part).expect("product");
        assert_eq!(&whole[..32 * n], &part[..]);
    }
}
