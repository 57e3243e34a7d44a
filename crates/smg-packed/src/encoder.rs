//! A post-norm transformer encoder (burn's `TransformerEncoder` with
//! `norm_first = false`, GELU, no masks) on packed weights:
//! `x = LN₁(x + MHA(x))`, `x = LN₂(x + W₂·GELU(W₁·x))`.
//!
//! The query, key and value projections are fused into one `d × 3d`
//! product; each head's scores and context go through the same GEMM with
//! the key (transposed) and value packed per call.

use crate::gemm::{matmul, PackedMatrix};
use crate::kernels::Kernel;
use crate::ops::{add_assign, gelu, layer_norm, softmax_rows};
use crate::PackedError;

/// A dense layer's weights as burn stores them: `weight[d_in × d_out]` row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearWeights {
    /// Input features.
    pub d_in: usize,
    /// Output features.
    pub d_out: usize,
    /// `d_in × d_out` values, row-major.
    pub weight: Vec<f32>,
    /// `d_out` values, if the layer has a bias.
    pub bias: Option<Vec<f32>>,
}

impl LinearWeights {
    /// Checks the shape (`d_in × d_out`, bias `d_out`) and that every value is finite.
    pub(crate) fn check(&self, name: &str, d_in: usize, d_out: usize) -> Result<(), PackedError> {
        let bias_ok = self.bias.as_ref().is_none_or(|b| b.len() == d_out);
        if self.d_in != d_in || self.d_out != d_out || self.weight.len() != d_in * d_out || !bias_ok
        {
            return Err(PackedError::Shape(format!(
                "{name}: expected {d_in} × {d_out}, got {} × {} ({} values)",
                self.d_in,
                self.d_out,
                self.weight.len()
            )));
        }
        if self
            .weight
            .iter()
            .chain(self.bias.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err(PackedError::NonFinite(name.to_string()));
        }
        Ok(())
    }

    /// Packs the layer for a kernel.
    pub fn pack(&self, kernel: Kernel) -> PackedMatrix {
        PackedMatrix::from_rows(
            kernel,
            &self.weight,
            self.d_in,
            self.d_out,
            self.bias.as_deref(),
        )
    }
}

/// A layer norm's scale and shift.
#[derive(Clone, Debug, PartialEq)]
pub struct NormWeights {
    /// Scale, `d` values.
    pub gamma: Vec<f32>,
    /// Shift, `d` values (zeros when the norm has none).
    pub beta: Vec<f32>,
}

/// One encoder layer's weights.
#[derive(Clone, Debug, PartialEq)]
pub struct EncoderLayerWeights {
    /// Query projection.
    pub query: LinearWeights,
    /// Key projection.
    pub key: LinearWeights,
    /// Value projection.
    pub value: LinearWeights,
    /// Attention output projection.
    pub output: LinearWeights,
    /// Feed-forward, `d → d_ff`.
    pub ff_inner: LinearWeights,
    /// Feed-forward, `d_ff → d`.
    pub ff_outer: LinearWeights,
    /// The norm after attention.
    pub norm_1: NormWeights,
    /// The norm after the feed-forward.
    pub norm_2: NormWeights,
}

/// An encoder's weights and shape.
#[derive(Clone, Debug, PartialEq)]
pub struct EncoderWeights {
    /// Model width.
    pub d_model: usize,
    /// Feed-forward width.
    pub d_ff: usize,
    /// Attention heads.
    pub heads: usize,
    /// Layer-norm epsilon (burn's default 1e-5).
    pub eps: f32,
    /// The layers, first to last.
    pub layers: Vec<EncoderLayerWeights>,
}

impl EncoderWeights {
    /// Weights of the given shape for benchmarks and tests: every weight and
    /// bias drawn uniformly from ±0.05 by a xorshift generator started at
    /// `seed` (not 0), norms at scale 1 and shift 0, epsilon 1e-5.
    pub fn random(layers: usize, d_model: usize, d_ff: usize, heads: usize, seed: u32) -> Self {
        let mut state = seed.max(1);
        let mut lin = |d_in: usize, d_out: usize| {
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                (state as f32 / u32::MAX as f32 - 0.5) * 0.1
            };
            LinearWeights {
                d_in,
                d_out,
                weight: (0..d_in * d_out).map(|_| next()).collect(),
                bias: Some((0..d_out).map(|_| next()).collect()),
            }
        };
        let norm = NormWeights {
            gamma: vec![1.0; d_model],
            beta: vec![0.0; d_model],
        };
        let (d, f) = (d_model, d_ff);
        let layers = (0..layers)
            .map(|_| EncoderLayerWeights {
                query: lin(d, d),
                key: lin(d, d),
                value: lin(d, d),
                output: lin(d, d),
                ff_inner: lin(d, f),
                ff_outer: lin(f, d),
                norm_1: norm.clone(),
                norm_2: norm.clone(),
            })
            .collect();
        EncoderWeights {
            d_model,
            d_ff,
            heads,
            eps: 1e-5,
            layers,
        }
    }
}

struct Layer {
    qkv: PackedMatrix,
    output: PackedMatrix,
    ff_inner: PackedMatrix,
    ff_outer: PackedMatrix,
    norm_1: NormWeights,
    norm_2: NormWeights,
}

/// The encoder, packed for one kernel.
pub struct Encoder {
    kernel: Kernel,
    d: usize,
    d_ff: usize,
    heads: usize,
    eps: f32,
    layers: Vec<Layer>,
}

impl Encoder {
    /// Checks the shapes and packs every layer.
    pub fn new(kernel: Kernel, w: &EncoderWeights) -> Result<Encoder, PackedError> {
        let (d, f) = (w.d_model, w.d_ff);
        if w.heads == 0 || d % w.heads != 0 {
            return Err(PackedError::Shape(format!(
                "{} heads do not divide d_model {d}",
                w.heads
            )));
        }
        let mut layers = Vec::with_capacity(w.layers.len());
        for (i, l) in w.layers.iter().enumerate() {
            for (name, lin, di, dout) in [
                ("query", &l.query, d, d),
                ("key", &l.key, d, d),
                ("value", &l.value, d, d),
                ("output", &l.output, d, d),
                ("ff_inner", &l.ff_inner, d, f),
                ("ff_outer", &l.ff_outer, f, d),
            ] {
                lin.check(&format!("layer {i} {name}"), di, dout)?;
            }
            for (name, n) in [("norm_1", &l.norm_1), ("norm_2", &l.norm_2)] {
                if n.gamma.len() != d || n.beta.len() != d {
                    return Err(PackedError::Shape(format!(
                        "layer {i} {name}: expected {d} values"
                    )));
                }
            }
            let mut fused = vec![0.0f32; d * 3 * d];
            let mut bias = vec![0.0f32; 3 * d];
            for (part, lin) in [&l.query, &l.key, &l.value].into_iter().enumerate() {
                for row in 0..d {
                    fused[row * 3 * d + part * d..row * 3 * d + (part + 1) * d]
                        .copy_from_slice(&lin.weight[row * d..(row + 1) * d]);
                }
                if let Some(b) = &lin.bias {
                    bias[part * d..(part + 1) * d].copy_from_slice(b);
                }
            }
            layers.push(Layer {
                qkv: PackedMatrix::from_rows(kernel, &fused, d, 3 * d, Some(&bias)),
                output: l.output.pack(kernel),
                ff_inner: l.ff_inner.pack(kernel),
                ff_outer: l.ff_outer.pack(kernel),
                norm_1: l.norm_1.clone(),
                norm_2: l.norm_2.clone(),
            });
        }
        Ok(Encoder {
            kernel,
            d,
            d_ff: f,
            heads: w.heads,
            eps: w.eps,
            layers,
        })
    }

    /// Model width.
    pub fn d_model(&self) -> usize {
        self.d
    }

    /// Multiply-adds of one pass over `tokens` tokens.
    pub fn macs(&self, tokens: usize) -> usize {
        let per_layer = self.layers.first().map_or(0, |l| {
            l.qkv.macs(tokens)
                + l.output.macs(tokens)
                + l.ff_inner.macs(tokens)
                + l.ff_outer.macs(tokens)
        });
        self.layers.len() * (per_layer + 2 * tokens * tokens * self.d)
    }

    /// Runs every layer over `x` (`tokens × d_model`, row-major) in place,
    /// with a helper thread where there is a pool ([`crate::team::pass`]).
    pub fn forward(&self, x: &mut [f32]) {
        crate::team::pass(|| self.forward_here(x));
    }

    /// [`Encoder::forward`] on the calling thread.
    fn forward_here(&self, x: &mut [f32]) {
        let d = self.d;
        let t = x.len() / d;
        let mut qkv = vec![0.0f32; t * 3 * d];
        let mut ctx = vec![0.0f32; t * d];
        let mut proj = vec![0.0f32; t * d];
        let mut hidden = vec![0.0f32; t * self.d_ff];
        for layer in &self.layers {
            matmul(x, d, t, &layer.qkv, &mut qkv, 3 * d);
            self.attention(&mut qkv, t, &mut ctx);
            matmul(&ctx, d, t, &layer.output, &mut proj, d);
            add_assign(x, &proj);
            layer_norm(x, d, &layer.norm_1.gamma, &layer.norm_1.beta, self.eps);
            matmul(x, d, t, &layer.ff_inner, &mut hidden, self.d_ff);
            gelu(&mut hidden);
            matmul(&hidden, self.d_ff, t, &layer.ff_outer, &mut proj, d);
            add_assign(x, &proj);
            layer_norm(x, d, &layer.norm_2.gamma, &layer.norm_2.beta, self.eps);
        }
    }

    /// Scaled dot-product attention of every head; `qkv` holds `[q | k | v]`
    /// per token (q is scaled in place), the context goes to `ctx`.
    fn attention(&self, qkv: &mut [f32], t: usize, ctx: &mut [f32]) {
        let (d, dk) = (self.d, self.d / self.heads);
        let scale = 1.0 / (dk as f32).sqrt();
        for row in qkv.chunks_exact_mut(3 * d) {
            for v in &mut row[..d] {
                *v *= scale;
            }
        }
        let qkv: &[f32] = qkv;
        let head = |h: usize| -> Vec<f32> {
            let mut keys = PackedMatrix::empty(self.kernel);
            keys.pack_transposed_of(&qkv[d + h * dk..], 3 * d, dk, t);
            let mut scores = vec![0.0f32; t * t];
            matmul(&qkv[h * dk..], 3 * d, t, &keys, &mut scores, t);
            softmax_rows(&mut scores, t);
            let mut values = PackedMatrix::empty(self.kernel);
            values.pack_rows_of(&qkv[2 * d + h * dk..], 3 * d, t, dk);
            let mut out = vec![0.0f32; t * dk];
            matmul(&scores, t, t, &values, &mut out, dk);
            out
        };
        #[cfg(feature = "parallel")]
        let heads: Vec<Vec<f32>> = if crate::team::active() {
            let slots: Vec<std::sync::OnceLock<Vec<f32>>> = (0..self.heads)
                .map(|_| std::sync::OnceLock::new())
                .collect();
            crate::team::share(self.heads, &|h| {
                let _ = slots[h].set(head(h));
            });
            slots
                .into_iter()
                .map(|s| s.into_inner().unwrap_or_default())
                .collect()
        } else {
            use rayon::prelude::*;
            (0..self.heads).into_par_iter().map(head).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let heads: Vec<Vec<f32>> = (0..self.heads).map(head).collect();
        for (h, out) in heads.iter().enumerate() {
            for (row, src) in ctx.chunks_exact_mut(d).zip(out.chunks_exact(dk)) {
                row[h * dk..(h + 1) * dk].copy_from_slice(src);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forward_pass_is_the_same_bit_for_bit_on_a_team_and_alone() {
        // The motion model's shape (57 tokens, d 256, d_ff 1024, 4 heads), 2 layers.
        let w = EncoderWeights::random(2, 256, 1024, 4, 11);
        let enc = Encoder::new(Kernel::detect(), &w).expect("shapes");
        let input: Vec<f32> = (0..57 * 256)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.01)
            .collect();
        let mut alone = input.clone();
        enc.forward_here(&mut alone);
        // A team of this thread and nobody: every chunk is claimed here.
        let mut solo_team = input.clone();
        let team = crate::team::Team::new();
        crate::team::with(&team, || enc.forward_here(&mut solo_team));
        assert_eq!(alone, solo_team);
        // The pool's team (two threads where the pool has them), many times.
        for _ in 0..20 {
            let mut pooled = input.clone();
            enc.forward(&mut pooled);
            assert_eq!(alone, pooled);
        }
    }
}
