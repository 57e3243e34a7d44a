//! Forward and backward passes of the element-wise and attention pieces of
//! a post-norm transformer layer (burn's semantics: biased variance in the
//! layer norm, exact erf GELU, inverted dropout after the softmax, after
//! the attention output, after the GELU and after the feed-forward).

use super::products::transpose;
use super::scratch;
use crate::gemm::{matmul, PackedMatrix};
use crate::kernels::Kernel;
use crate::ops::{erf, exp, multiversion};

/// A seeded SplitMix64 stream for dropout masks.
#[derive(Clone, Debug)]
pub struct MaskRng(u64);

impl MaskRng {
    /// A stream for `seed`.
    pub fn new(seed: u64) -> MaskRng {
        MaskRng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// `n` inverted-dropout factors: 0 with probability `p` (to 1/65536),
    /// else `1/(1−p)`; four draws per 64-bit number.
    pub fn keep_factors(&mut self, n: usize, p: f32) -> Vec<f32> {
        let keep = 1.0 / (1.0 - p);
        let threshold = (p as f64 * 65536.0).round().min(65535.0) as u32;
        let mut draws: Vec<u16> = Vec::with_capacity(n + 3);
        while draws.len() < n {
            let r = self.next_u64();
            draws.extend([
                r as u16,
                (r >> 16) as u16,
                (r >> 32) as u16,
                (r >> 48) as u16,
            ]);
        }
        let mut out = scratch::take(n);
        keep_from_draws(&mut out, &draws, threshold as u16, keep);
        out
    }
}

multiversion! {
/// Dropout factors from 16-bit draws: 0 below `threshold`, else `keep`.
pub fn keep_from_draws(out: &mut [f32], draws: &[u16], threshold: u16, keep: f32) {
    for (v, d) in out.iter_mut().zip(draws) {
        *v = if *d < threshold { 0.0 } else { keep };
    }
}
}

multiversion! {
/// Multiplies `x` by dropout factors (none when `keep` is empty).
pub fn apply_keep(x: &mut [f32], keep: &[f32]) {
    if keep.is_empty() {
        return;
    }
    for (v, k) in x.iter_mut().zip(keep) {
        *v *= k;
    }
}
}

multiversion! {
/// `out = x · keep` (a copy when `keep` is empty): a dropout branch's
/// gradient without a separate copy.
pub fn kept_copy(x: &[f32], keep: &[f32], out: &mut [f32]) {
    if keep.is_empty() {
        out.copy_from_slice(x);
        return;
    }
    for ((o, v), k) in out.iter_mut().zip(x).zip(keep) {
        *o = v * k;
    }
}
}

/// What a layer norm keeps for its backward pass.
#[derive(Clone, Debug, Default)]
pub struct NormTape {
    /// The normalised rows `(x − mean)/σ`.
    pub normalized: Vec<f32>,
    /// `1/σ` per row.
    pub inv_std: Vec<f32>,
}

/// Layer norm of each `d`-wide row in place; returns what the backward needs.
pub fn layer_norm_forward(
    x: &mut [f32],
    d: usize,
    gamma: &[f32],
    beta: &[f32],
    eps: f32,
) -> NormTape {
    let mut tape = NormTape {
        normalized: scratch::take(x.len()),
        inv_std: scratch::take(x.len() / d),
    };
    layer_norm_rows(
        x,
        d,
        gamma,
        beta,
        eps,
        &mut tape.normalized,
        &mut tape.inv_std,
    );
    tape
}

multiversion! {
/// The rows of [`layer_norm_forward`].
pub fn layer_norm_rows(x: &mut [f32], d: usize, gamma: &[f32], beta: &[f32], eps: f32, normalized: &mut [f32], inv_std: &mut [f32]) {
    for ((row, norm), inv_out) in x.chunks_exact_mut(d).zip(normalized.chunks_exact_mut(d)).zip(inv_std.iter_mut()) {
        let mean = row.iter().sum::<f32>() / d as f32;
        let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d as f32;
        let inv = 1.0 / (var + eps).sqrt();
        *inv_out = inv;
        for (((v, n), g), b) in row.iter_mut().zip(norm.iter_mut()).zip(gamma).zip(beta) {
            *n = (*v - mean) * inv;
            *v = *n * g + b;
        }
    }
}
}

multiversion! {
/// Layer-norm backward: `dy` (in place) becomes the input gradient; the
/// scale and shift gradients are added to `d_gamma`, `d_beta`.
pub fn layer_norm_backward(
    dy: &mut [f32],
    d: usize,
    gamma: &[f32],
    tape: &NormTape,
    d_gamma: &mut [f32],
    d_beta: &mut [f32],
) {
    for ((row, norm), inv) in dy.chunks_exact_mut(d).zip(tape.normalized.chunks_exact(d)).zip(&tape.inv_std) {
        let (mut sum_g, mut sum_gn) = (0.0f32, 0.0f32);
        for ((((y, n), g), dg), db) in row.iter().zip(norm).zip(gamma).zip(d_gamma.iter_mut()).zip(d_beta.iter_mut()) {
            *dg += y * n;
            *db += y;
            let gy = y * g;
            sum_g += gy;
            sum_gn += gy * n;
        }
        let (mean_g, mean_gn) = (sum_g / d as f32, sum_gn / d as f32);
        for ((y, n), g) in row.iter_mut().zip(norm).zip(gamma) {
            *y = inv * (*y * g - mean_g - n * mean_gn);
        }
    }
}
}

/// GELU (erf form) of `pre` and its derivative `Φ(x) + x·φ(x)` (kept for
/// the backward pass instead of the input).
pub fn gelu_forward(pre: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let mut act = scratch::take(pre.len());
    let mut grad = scratch::take(pre.len());
    gelu_with_derivative(pre, &mut act, &mut grad);
    (act, grad)
}

multiversion! {
/// GELU of `pre` into `act`, its derivative into `grad`.
pub fn gelu_with_derivative(pre: &[f32], act: &mut [f32], grad: &mut [f32]) {
    const INV_SQRT_2PI: f32 = 0.398_942_3;
    for ((x, a), g) in pre.iter().zip(act.iter_mut()).zip(grad.iter_mut()) {
        let cdf = 0.5 * (1.0 + erf(x * std::f32::consts::FRAC_1_SQRT_2));
        *a = x * cdf;
        *g = cdf + x * INV_SQRT_2PI * exp(-0.5 * x * x);
    }
}
}

multiversion! {
/// Multiplies `dy` by GELU's derivative (from [`gelu_forward`]).
pub fn gelu_backward(dy: &mut [f32], derivative: &[f32]) {
    for (g, d) in dy.iter_mut().zip(derivative) {
        *g *= d;
    }
}
}

/// SiLU of `pre` into a new vector.
pub fn silu_forward(pre: &[f32]) -> Vec<f32> {
    pre.iter().map(|x| x / (1.0 + exp(-x))).collect()
}

/// Multiplies `dy` by SiLU's derivative at `pre`: `σ(x)(1 + x(1 − σ(x)))`.
pub fn silu_backward(dy: &mut [f32], pre: &[f32]) {
    for (g, x) in dy.iter_mut().zip(pre) {
        let s = 1.0 / (1.0 + exp(-x));
        *g *= s * (1.0 + x * (1.0 - s));
    }
}

/// Shape of one attention call: `windows` sequences of `tokens` rows, `heads`
/// heads of width `d / heads`; rows of `qkv` hold `[q | k | v]` (`3d` wide).
#[derive(Clone, Copy, Debug)]
pub struct AttentionShape {
    /// Sequences in the batch.
    pub windows: usize,
    /// Tokens per sequence.
    pub tokens: usize,
    /// Model width.
    pub d: usize,
    /// Heads.
    pub heads: usize,
}

impl AttentionShape {
    fn dk(&self) -> usize {
        self.d / self.heads
    }

    fn probs_per_head(&self) -> usize {
        self.tokens * self.tokens
    }
}

/// What attention keeps for its backward pass.
#[derive(Clone, Debug, Default)]
pub struct AttentionTape {
    /// Softmax probabilities, `windows × heads × tokens × tokens`.
    pub probs: Vec<f32>,
    /// Their dropout factors (empty without dropout).
    pub keep: Vec<f32>,
}

multiversion! {
/// Softmax of `scale ·` each `t`-wide row of `p`, in place.
pub fn softmax_rows(p: &mut [f32], t: usize, scale: f32) {
    for row in p.chunks_exact_mut(t) {
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0.0;
        for v in row.iter_mut() {
            *v = exp((*v - max) * scale);
            sum += *v;
        }
        let inv = 1.0 / sum;
        row.iter_mut().for_each(|v| *v *= inv);
    }
}
}

multiversion! {
/// The softmax's backward on each `t`-wide row: `dp` (the gradient of the
/// probabilities `p`) becomes `scale · p ⊙ (dp − Σ dp ⊙ p)`, the logits'.
pub fn softmax_backward_rows(dp: &mut [f32], p: &[f32], t: usize, scale: f32) {
    for (g_row, p_row) in dp.chunks_exact_mut(t).zip(p.chunks_exact(t)) {
        let dot: f32 = g_row.iter().zip(p_row).map(|(a, b)| a * b).sum();
        for (g, pv) in g_row.iter_mut().zip(p_row) {
            *g = pv * (*g - dot) * scale;
        }
    }
}
}

/// Scaled dot-product attention of every window and head: `ctx` (`rows × d`)
/// from `qkv` (`rows × 3d`), with dropout factors `keep` on the probabilities.
pub fn attention_forward(
    s: AttentionShape,
    qkv: &[f32],
    keep: Vec<f32>,
    ctx: &mut [f32],
) -> AttentionTape {
    let (t, d, dk) = (s.tokens, s.d, s.dk());
    let scale = 1.0 / (dk as f32).sqrt();
    let kernel = Kernel::detect();
    let mut probs = scratch::take(s.windows * s.heads * s.probs_per_head());
    let mut keys = PackedMatrix::empty(kernel);
    let mut values = PackedMatrix::empty(kernel);
    let mut dropped = vec![0.0f32; t * t];
    for w in 0..s.windows {
        let base = &qkv[w * t * 3 * d..(w + 1) * t * 3 * d];
        for h in 0..s.heads {
            let at = (w * s.heads + h) * t * t;
            let p = &mut probs[at..at + t * t];
            keys.pack_transposed_of(&base[d + h * dk..], 3 * d, dk, t);
            matmul(&base[h * dk..], 3 * d, t, &keys, p, t);
            softmax_rows(p, t, scale);
            let used: &[f32] = if keep.is_empty() {
                p
            } else {
                kept_copy(p, &keep[at..at + t * t], &mut dropped);
                &dropped
            };
            values.pack_rows_of(&base[2 * d + h * dk..], 3 * d, t, dk);
            matmul(used, t, t, &values, &mut ctx[w * t * d + h * dk..], d);
        }
    }
    AttentionTape { probs, keep }
}

/// Attention backward: `dqkv` (`rows × 3d`, overwritten) from `d_ctx`.
pub fn attention_backward(
    s: AttentionShape,
    qkv: &[f32],
    tape: &AttentionTape,
    d_ctx: &[f32],
    dqkv: &mut [f32],
) {
    let (t, d, dk) = (s.tokens, s.d, s.dk());
    let scale = 1.0 / (dk as f32).sqrt();
    let kernel = Kernel::detect();
    let mut packed = PackedMatrix::empty(kernel);
    let mut dp = vec![0.0f32; t * t];
    let mut used = vec![0.0f32; t * t];
    for w in 0..s.windows {
        let base = &qkv[w * t * 3 * d..(w + 1) * t * 3 * d];
        let g_ctx = &d_ctx[w * t * d..(w + 1) * t * d];
        let out = &mut dqkv[w * t * 3 * d..(w + 1) * t * 3 * d];
        for h in 0..s.heads {
            let at = (w * s.heads + h) * t * t;
            let p = &tape.probs[at..at + t * t];
            let keep = if tape.keep.is_empty() {
                None
            } else {
                Some(&tape.keep[at..at + t * t])
            };
            kept_copy(p, keep.unwrap_or_default(), &mut used);
            // dP' = dctx · Vᵀ
            packed.pack_transposed_of(&base[2 * d + h * dk..], 3 * d, dk, t);
            matmul(&g_ctx[h * dk..], d, t, &packed, &mut dp, t);
            // dV = P'ᵀ · dctx
            let used_t = transpose(&used, t, t);
            packed.pack_rows_of(&g_ctx[h * dk..], d, t, dk);
            matmul(&used_t, t, t, &packed, &mut out[2 * d + h * dk..], 3 * d);
            // dS = P ⊙ (dP − Σ dP ⊙ P), scaled for the logits q·kᵀ.
            if let Some(k) = keep {
                apply_keep(&mut dp, k);
            }
            softmax_backward_rows(&mut dp, p, t, scale);
            // dQ = dS · K, dK = dSᵀ · Q
            packed.pack_rows_of(&base[d + h * dk..], 3 * d, t, dk);
            matmul(&dp, t, t, &packed, &mut out[h * dk..], 3 * d);
            let ds_t = transpose(&dp, t, t);
            packed.pack_rows_of(&base[h * dk..], 3 * d, t, dk);
            matmul(&ds_t, t, t, &packed, &mut out[d + h * dk..], 3 * d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(n: usize, seed: u64) -> Vec<f32> {
        let mut r = MaskRng::new(seed);
        (0..n)
            .map(|_| (r.next_u64() % 2000) as f32 / 1000.0 - 1.0)
            .collect()
    }

    /// Central differences of `f` against an analytic gradient.
    fn check(name: &str, x: &[f32], analytic: &[f32], f: impl Fn(&[f32]) -> f64) {
        let h = 1e-3f32;
        for i in (0..x.len()).step_by(7) {
            let mut xp = x.to_vec();
            xp[i] += h;
            let mut xm = x.to_vec();
            xm[i] -= h;
            let num = ((f(&xp) - f(&xm)) / (2.0 * h as f64)) as f32;
            assert!(
                (num - analytic[i]).abs() < 2e-2 * (1.0 + num.abs()),
                "{name}[{i}]: numeric {num} vs analytic {}",
                analytic[i]
            );
        }
    }

    #[test]
    fn layer_norm_gelu_and_silu_gradients_match_finite_differences() {
        let d = 16;
        let x = data(3 * d, 1);
        let gamma = data(d, 2);
        let beta = data(d, 3);
        let weights = data(3 * d, 4);
        let loss = |x: &[f32]| -> f64 {
            let mut y = x.to_vec();
            layer_norm_forward(&mut y, d, &gamma, &beta, 1e-5);
            y.iter().zip(&weights).map(|(a, b)| (a * b) as f64).sum()
        };
        let mut y = x.clone();
        let tape = layer_norm_forward(&mut y, d, &gamma, &beta, 1e-5);
        let mut g = weights.clone();
        let (mut dg, mut db) = (vec![0.0; d], vec![0.0; d]);
        layer_norm_backward(&mut g, d, &gamma, &tape, &mut dg, &mut db);
        check("layer norm", &x, &g, loss);

        let mut g = weights.clone();
        gelu_backward(&mut g, &gelu_forward(&x).1);
        check("gelu", &x, &g, |x| {
            gelu_forward(x)
                .0
                .iter()
                .zip(&weights)
                .map(|(a, b)| (a * b) as f64)
                .sum()
        });
        let mut g = weights.clone();
        silu_backward(&mut g, &x);
        check("silu", &x, &g, |x| {
            silu_forward(x)
                .iter()
                .zip(&weights)
                .map(|(a, b)| (a * b) as f64)
                .sum()
        });
    }

    #[test]
    fn attention_gradients_match_finite_differences_with_and_without_dropout() {
        let s = AttentionShape {
            windows: 2,
            tokens: 5,
            d: 8,
            heads: 2,
        };
        let rows = s.windows * s.tokens;
        let qkv = data(rows * 3 * s.d, 5);
        let weights = data(rows * s.d, 6);
        for p in [0.0f32, 0.3] {
            let keep = if p > 0.0 {
                MaskRng::new(9).keep_factors(s.windows * s.heads * s.tokens * s.tokens, p)
            } else {
                Vec::new()
            };
            let loss = |q: &[f32]| -> f64 {
                let mut ctx = vec![0.0; rows * s.d];
                attention_forward(s, q, keep.clone(), &mut ctx);
                ctx.iter().zip(&weights).map(|(a, b)| (a * b) as f64).sum()
            };
            let mut ctx = vec![0.0; rows * s.d];
            let tape = attention_forward(s, &qkv, keep.clone(), &mut ctx);
            let mut dqkv = vec![0.0; rows * 3 * s.d];
            attention_backward(s, &qkv, &tape, &weights, &mut dqkv);
            check(&format!("attention p={p}"), &qkv, &dqkv, loss);
        }
    }

    #[test]
    fn dropout_keeps_about_one_minus_p_and_is_seeded() {
        let a = MaskRng::new(3).keep_factors(10_000, 0.1);
        let b = MaskRng::new(3).keep_factors(10_000, 0.1);
        assert_eq!(a, b);
        let kept = a.iter().filter(|v| **v > 0.0).count() as f32 / 1e4;
        assert!((kept - 0.9).abs() < 0.02, "{kept}");
    }
}
