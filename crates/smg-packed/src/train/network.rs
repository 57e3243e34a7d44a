//! A token network with a forward pass that keeps its activations and a
//! backward pass to every parameter: groups of input rows each embedded by
//! a dense layer (or a dense–SiLU–dense MLP) into tokens, a fixed
//! positional encoding, post-norm encoder layers, and a dense output head
//! on the last tokens. Both SMGDiff networks have this shape.
//!
//! A batch is split into two halves that run on the two threads of the
//! rayon pool (feature `parallel`); their gradients are summed, so the
//! result does not depend on the thread count.

use super::layers::{
    apply_keep, attention_backward, attention_forward, gelu_backward, gelu_forward, kept_copy,
    layer_norm_backward, layer_norm_forward, silu_backward, silu_forward, AttentionShape,
    AttentionTape, MaskRng, NormTape,
};
use super::optim::{AdamW, AdamWSettings};
use super::products::{add_column_sums, nn, nt, tn, Precision};
use super::scratch;
use crate::ops::add_assign;
use crate::PackedError;

/// A dense layer's parameters (burn's layout: `weight[d_in × d_out]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Input features.
    pub d_in: usize,
    /// Output features.
    pub d_out: usize,
    /// `d_in × d_out`, row-major.
    pub weight: Vec<f32>,
    /// `d_out`.
    pub bias: Vec<f32>,
}

/// `n` seeded values in `[−scale/2, scale/2)` from a fixed LCG, the same on
/// every machine (for tests, benchmarks and profiling).
pub fn seeded_values(n: usize, seed: u64, scale: f32) -> Vec<f32> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * scale
        })
        .collect()
}

impl Dense {
    /// A layer of [`seeded_values`] (the bias from `seed + 1`).
    pub fn seeded(d_in: usize, d_out: usize, seed: u64, scale: f32) -> Dense {
        Dense {
            d_in,
            d_out,
            weight: seeded_values(d_in * d_out, seed, scale),
            bias: seeded_values(d_out, seed + 1, scale),
        }
    }

    fn zeros_like(&self) -> Dense {
        Dense {
            d_in: self.d_in,
            d_out: self.d_out,
            weight: scratch::take_zeroed(self.weight.len()),
            bias: scratch::take_zeroed(self.bias.len()),
        }
    }

    fn recycle(self) {
        scratch::give_all([self.weight, self.bias]);
    }

    fn check(&self, name: &str) -> Result<(), PackedError> {
        if self.weight.len() != self.d_in * self.d_out || self.bias.len() != self.d_out {
            return Err(PackedError::Shape(format!(
                "{name}: {} weights and {} biases for {} × {}",
                self.weight.len(),
                self.bias.len(),
                self.d_in,
                self.d_out
            )));
        }
        Ok(())
    }

    /// `y = x·W + b` for `rows` rows.
    fn forward(&self, p: Precision, x: &[f32], rows: usize) -> Vec<f32> {
        let mut y = scratch::take(rows * self.d_out);
        nn(p, x, rows, self.d_in, &self.weight, self.d_out, &mut y);
        for row in y.chunks_exact_mut(self.d_out) {
            for (v, b) in row.iter_mut().zip(&self.bias) {
                *v += b;
            }
        }
        y
    }

    /// Writes the parameter gradients into `grad` and returns `dx` when asked.
    fn backward(
        &self,
        p: Precision,
        x: &[f32],
        dy: &[f32],
        rows: usize,
        grad: &mut Dense,
        want_dx: bool,
    ) -> Option<Vec<f32>> {
        tn(p, x, rows, self.d_in, dy, self.d_out, &mut grad.weight);
        add_column_sums(dy, self.d_out, &mut grad.bias);
        want_dx.then(|| {
            let mut dx = scratch::take(rows * self.d_in);
            nt(p, dy, rows, self.d_out, &self.weight, self.d_in, &mut dx);
            dx
        })
    }
}

/// How a group of input rows becomes tokens.
#[derive(Clone, Debug, PartialEq)]
pub enum Embed {
    /// One dense layer.
    Linear(Dense),
    /// Dense, SiLU, dense (the diffusion timestep's MLP).
    Mlp(Dense, Dense),
}

impl Embed {
    fn d_in(&self) -> usize {
        match self {
            Embed::Linear(l) | Embed::Mlp(l, _) => l.d_in,
        }
    }

    fn d_out(&self) -> usize {
        match self {
            Embed::Linear(l) | Embed::Mlp(_, l) => l.d_out,
        }
    }
}

/// One group of tokens: `tokens` input rows per window, embedded alike.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Tokens per window.
    pub tokens: usize,
    /// The embedding.
    pub embed: Embed,
}

/// One post-norm encoder layer's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Query projection.
    pub query: Dense,
    /// Key projection.
    pub key: Dense,
    /// Value projection.
    pub value: Dense,
    /// Attention output projection.
    pub output: Dense,
    /// Feed-forward, `d → d_ff`.
    pub ff_inner: Dense,
    /// Feed-forward, `d_ff → d`.
    pub ff_outer: Dense,
    /// Norm after attention: scale.
    pub norm_1_gamma: Vec<f32>,
    /// Norm after attention: shift.
    pub norm_1_beta: Vec<f32>,
    /// Norm after the feed-forward: scale.
    pub norm_2_gamma: Vec<f32>,
    /// Norm after the feed-forward: shift.
    pub norm_2_beta: Vec<f32>,
}

/// A trainable token network (parameters, or gradients of the same shape).
#[derive(Clone, Debug, PartialEq)]
pub struct TokenNet {
    /// Input groups, in token order.
    pub groups: Vec<Group>,
    /// Positional encoding, `tokens × d` (a constant, not trained).
    pub positions: Vec<f32>,
    /// Encoder layers.
    pub layers: Vec<Layer>,
    /// Output head on the last `out_tokens` tokens.
    pub out: Dense,
    /// Tokens that go through the head (the last ones of each window).
    pub out_tokens: usize,
    /// Attention heads.
    pub heads: usize,
    /// Layer-norm epsilon.
    pub eps: f32,
    /// Dropout probability in every encoder layer (burn's four places).
    pub dropout: f32,
}

/// The activations of one half batch.
struct LayerTape {
    x0: Vec<f32>,
    qkv: Vec<f32>,
    attention: AttentionTape,
    ctx: Vec<f32>,
    keep_attention_out: Vec<f32>,
    norm_1: NormTape,
    x1: Vec<f32>,
    gelu_grad: Vec<f32>,
    act: Vec<f32>,
    keep_act: Vec<f32>,
    keep_ff_out: Vec<f32>,
    norm_2: NormTape,
}

struct ChunkTape {
    windows: usize,
    inputs: Vec<Vec<f32>>,
    mlp: Vec<Option<(Vec<f32>, Vec<f32>)>>,
    layers: Vec<LayerTape>,
    top: Vec<f32>,
}

/// What a forward pass keeps for its backward pass.
pub struct Tape {
    chunks: Vec<ChunkTape>,
    fused: Vec<Dense>,
    precision: Precision,
}

impl TokenNet {
    /// Model width.
    pub fn d_model(&self) -> usize {
        self.out.d_in
    }

    /// Tokens per window.
    pub fn tokens(&self) -> usize {
        self.groups.iter().map(|g| g.tokens).sum()
    }

    /// Output values per window.
    pub fn output_len(&self) -> usize {
        self.out_tokens * self.out.d_out
    }

    /// Input values per window of group `g`.
    pub fn input_len(&self, g: usize) -> usize {
        self.groups[g].tokens * self.groups[g].embed.d_in()
    }

    /// Checks every shape.
    pub fn check(&self) -> Result<(), PackedError> {
        let d = self.d_model();
        if self.heads == 0 || !d.is_multiple_of(self.heads) {
            return Err(PackedError::Shape(format!(
                "{} heads for d = {d}",
                self.heads
            )));
        }
        if self.positions.len() < self.tokens() * d {
            return Err(PackedError::Shape("positional encoding too short".into()));
        }
        if self.out_tokens > self.tokens() {
            return Err(PackedError::Shape("more output tokens than tokens".into()));
        }
        for (i, g) in self.groups.iter().enumerate() {
            match &g.embed {
                Embed::Linear(l) => l.check(&format!("group {i}"))?,
                Embed::Mlp(a, b) => {
                    a.check(&format!("group {i} (first)"))?;
                    b.check(&format!("group {i} (second)"))?;
                }
            }
            if g.embed.d_out() != d {
                return Err(PackedError::Shape(format!(
                    "group {i} embeds to {} ≠ {d}",
                    g.embed.d_out()
                )));
            }
        }
        for (i, l) in self.layers.iter().enumerate() {
            for (n, x) in [
                ("query", &l.query),
                ("key", &l.key),
                ("value", &l.value),
                ("output", &l.output),
                ("ff_inner", &l.ff_inner),
                ("ff_outer", &l.ff_outer),
            ] {
                x.check(&format!("layer {i} {n}"))?;
            }
        }
        self.out.check("out")
    }

    /// The same network with every parameter zero (a gradient accumulator),
    /// its tensors from the training step's recycled buffers.
    pub fn zeros_like(&self) -> TokenNet {
        let zeros = |v: &Vec<f32>| scratch::take_zeroed(v.len());
        TokenNet {
            groups: self
                .groups
                .iter()
                .map(|g| Group {
                    tokens: g.tokens,
                    embed: match &g.embed {
                        Embed::Linear(l) => Embed::Linear(l.zeros_like()),
                        Embed::Mlp(a, b) => Embed::Mlp(a.zeros_like(), b.zeros_like()),
                    },
                })
                .collect(),
            positions: self.positions.clone(),
            layers: self
                .layers
                .iter()
                .map(|l| Layer {
                    query: l.query.zeros_like(),
                    key: l.key.zeros_like(),
                    value: l.value.zeros_like(),
                    output: l.output.zeros_like(),
                    ff_inner: l.ff_inner.zeros_like(),
                    ff_outer: l.ff_outer.zeros_like(),
                    norm_1_gamma: zeros(&l.norm_1_gamma),
                    norm_1_beta: zeros(&l.norm_1_beta),
                    norm_2_gamma: zeros(&l.norm_2_gamma),
                    norm_2_beta: zeros(&l.norm_2_beta),
                })
                .collect(),
            out: self.out.zeros_like(),
            ..*self
        }
    }

    /// Gives every tensor's buffer to the training step's pool, for the
    /// next step's gradients and activations (call it on gradients once the
    /// optimizer has used them; dropping them instead is also correct).
    pub fn recycle(self) {
        for g in self.groups {
            match g.embed {
                Embed::Linear(l) => l.recycle(),
                Embed::Mlp(a, b) => {
                    a.recycle();
                    b.recycle();
                }
            }
        }
        for l in self.layers {
            for x in [l.query, l.key, l.value, l.output, l.ff_inner, l.ff_outer] {
                x.recycle();
            }
            scratch::give_all([l.norm_1_gamma, l.norm_1_beta, l.norm_2_gamma, l.norm_2_beta]);
        }
        self.out.recycle();
    }

    /// Every trained tensor, in a fixed order (positions excluded).
    pub fn params(&self) -> Vec<&Vec<f32>> {
        let mut v: Vec<&Vec<f32>> = Vec::new();
        for g in &self.groups {
            match &g.embed {
                Embed::Linear(l) => v.extend([&l.weight, &l.bias]),
                Embed::Mlp(a, b) => v.extend([&a.weight, &a.bias, &b.weight, &b.bias]),
            }
        }
        for l in &self.layers {
            for x in [
                &l.query,
                &l.key,
                &l.value,
                &l.output,
                &l.ff_inner,
                &l.ff_outer,
            ] {
                v.extend([&x.weight, &x.bias]);
            }
            v.extend([
                &l.norm_1_gamma,
                &l.norm_1_beta,
                &l.norm_2_gamma,
                &l.norm_2_beta,
            ]);
        }
        v.extend([&self.out.weight, &self.out.bias]);
        v
    }

    /// AdamW with zero moments for this network's tensors.
    pub fn adamw(&self, settings: AdamWSettings) -> AdamW {
        let lengths: Vec<usize> = self.params().iter().map(|p| p.len()).collect();
        AdamW::new(settings, &lengths)
    }

    /// Every trained tensor, mutable, in the order of [`TokenNet::params`].
    pub fn params_mut(&mut self) -> Vec<&mut Vec<f32>> {
        let mut v: Vec<&mut Vec<f32>> = Vec::new();
        for g in &mut self.groups {
            match &mut g.embed {
                Embed::Linear(l) => v.extend([&mut l.weight, &mut l.bias]),
                Embed::Mlp(a, b) => {
                    v.extend([&mut a.weight, &mut a.bias, &mut b.weight, &mut b.bias])
                }
            }
        }
        for l in &mut self.layers {
            for x in [
                &mut l.query,
                &mut l.key,
                &mut l.value,
                &mut l.output,
                &mut l.ff_inner,
                &mut l.ff_outer,
            ] {
                v.extend([&mut x.weight, &mut x.bias]);
            }
            v.extend([
                &mut l.norm_1_gamma,
                &mut l.norm_1_beta,
                &mut l.norm_2_gamma,
                &mut l.norm_2_beta,
            ]);
        }
        v.extend([&mut self.out.weight, &mut self.out.bias]);
        v
    }

    /// Multiply-adds of one forward pass over `windows` windows.
    pub fn forward_macs(&self, windows: usize) -> usize {
        let (d, t) = (self.d_model(), self.tokens());
        let embed: usize = self
            .groups
            .iter()
            .map(|g| match &g.embed {
                Embed::Linear(l) => g.tokens * l.d_in * l.d_out,
                Embed::Mlp(a, b) => g.tokens * (a.d_in * a.d_out + b.d_in * b.d_out),
            })
            .sum();
        let layer = |l: &Layer| t * (4 * d * d + 2 * d * l.ff_inner.d_out) + 2 * t * t * d;
        windows
            * (embed
                + self.layers.iter().map(layer).sum::<usize>()
                + self.out_tokens * d * self.out.d_out)
    }

    fn fused_qkv(&self) -> Vec<Dense> {
        let d = self.d_model();
        self.layers
            .iter()
            .map(|l| {
                // The three parts cover every row and column.
                let mut weight = scratch::take(d * 3 * d);
                let mut bias = scratch::take(3 * d);
                for (part, lin) in [&l.query, &l.key, &l.value].into_iter().enumerate() {
                    for row in 0..d {
                        weight[row * 3 * d + part * d..row * 3 * d + (part + 1) * d]
                            .copy_from_slice(&lin.weight[row * d..(row + 1) * d]);
                    }
                    bias[part * d..(part + 1) * d].copy_from_slice(&lin.bias);
                }
                Dense {
                    d_in: d,
                    d_out: 3 * d,
                    weight,
                    bias,
                }
            })
            .collect()
    }

    /// Runs `windows` windows (`inputs[g]` holds group g's rows of every
    /// window), with dropout masks drawn from `seed` when `train`; returns
    /// the output (`windows × out_tokens × d_out`) and the tape.
    pub fn forward(
        &self,
        p: Precision,
        inputs: &[&[f32]],
        windows: usize,
        train: bool,
        seed: u64,
    ) -> Result<(Vec<f32>, Tape), PackedError> {
        if inputs.len() != self.groups.len() {
            return Err(PackedError::Input(format!(
                "{} input groups, {} expected",
                inputs.len(),
                self.groups.len()
            )));
        }
        for (g, x) in inputs.iter().enumerate() {
            if x.len() != windows * self.input_len(g) {
                return Err(PackedError::Input(format!(
                    "group {g}: {} values, {} expected",
                    x.len(),
                    windows * self.input_len(g)
                )));
            }
        }
        let fused = self.fused_qkv();
        let splits = split(windows);
        let run = |(start, n): (usize, usize), chunk: u64| {
            let part: Vec<Vec<f32>> = inputs
                .iter()
                .enumerate()
                .map(|(g, x)| {
                    scratch::take_copy(
                        &x[start * self.input_len(g)..(start + n) * self.input_len(g)],
                    )
                })
                .collect();
            self.forward_chunk(
                p,
                &fused,
                part,
                n,
                train,
                seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ chunk,
            )
        };
        let chunks: Vec<(Vec<f32>, ChunkTape)> = if splits.len() == 2 {
            #[cfg(feature = "parallel")]
            {
                let (a, b) = rayon::join(|| run(splits[0], 0), || run(splits[1], 1));
                vec![a, b]
            }
            #[cfg(not(feature = "parallel"))]
            {
                vec![run(splits[0], 0), run(splits[1], 1)]
            }
        } else {
            splits
                .iter()
                .enumerate()
                .map(|(i, s)| run(*s, i as u64))
                .collect()
        };
        let mut out = Vec::with_capacity(windows * self.output_len());
        let mut tapes = Vec::new();
        for (o, t) in chunks {
            out.extend_from_slice(&o);
            scratch::give(o);
            tapes.push(t);
        }
        Ok((
            out,
            Tape {
                chunks: tapes,
                fused,
                precision: p,
            },
        ))
    }

    fn forward_chunk(
        &self,
        p: Precision,
        fused: &[Dense],
        inputs: Vec<Vec<f32>>,
        n: usize,
        train: bool,
        seed: u64,
    ) -> (Vec<f32>, ChunkTape) {
        let (d, s) = (self.d_model(), self.tokens());
        let rows = n * s;
        // Every token of every window is some group's, so x is written in full.
        let mut x = scratch::take(rows * d);
        let mut mlp = Vec::new();
        let mut offset = 0;
        for (g, group) in self.groups.iter().enumerate() {
            let r = n * group.tokens;
            let (e, cache) = match &group.embed {
                Embed::Linear(l) => (l.forward(p, &inputs[g], r), None),
                Embed::Mlp(a, b) => {
                    let pre = a.forward(p, &inputs[g], r);
                    let act = silu_forward(&pre);
                    (b.forward(p, &act, r), Some((pre, act)))
                }
            };
            mlp.push(cache);
            for w in 0..n {
                for j in 0..group.tokens {
                    let dst = (w * s + offset + j) * d;
                    x[dst..dst + d].copy_from_slice(
                        &e[(w * group.tokens + j) * d..(w * group.tokens + j + 1) * d],
                    );
                }
            }
            scratch::give(e);
            offset += group.tokens;
        }
        for row in x.chunks_exact_mut(s * d) {
            add_assign(row, &self.positions[..s * d]);
        }
        let mut rng = MaskRng::new(seed);
        let drop = if train { self.dropout } else { 0.0 };
        let mut keep = |len: usize| {
            if drop > 0.0 {
                rng.keep_factors(len, drop)
            } else {
                Vec::new()
            }
        };
        let shape = AttentionShape {
            windows: n,
            tokens: s,
            d,
            heads: self.heads,
        };
        let mut layers = Vec::with_capacity(self.layers.len());
        for (l, qkv_w) in self.layers.iter().zip(fused) {
            // The layer's input goes to the tape as it is; each residual sum
            // is made in its branch's output buffer, so nothing is copied.
            let x0 = x;
            let qkv = qkv_w.forward(p, &x0, rows);
            let mut ctx = scratch::take(rows * d);
            let attention = attention_forward(shape, &qkv, keep(n * self.heads * s * s), &mut ctx);
            let mut x1 = l.output.forward(p, &ctx, rows);
            let keep_attention_out = keep(rows * d);
            apply_keep(&mut x1, &keep_attention_out);
            add_assign(&mut x1, &x0);
            let norm_1 = layer_norm_forward(&mut x1, d, &l.norm_1_gamma, &l.norm_1_beta, self.eps);
            let pre = l.ff_inner.forward(p, &x1, rows);
            let (mut act, gelu_grad) = gelu_forward(&pre);
            scratch::give(pre);
            let keep_act = keep(act.len());
            apply_keep(&mut act, &keep_act);
            let mut f = l.ff_outer.forward(p, &act, rows);
            let keep_ff_out = keep(rows * d);
            apply_keep(&mut f, &keep_ff_out);
            add_assign(&mut f, &x1);
            let norm_2 = layer_norm_forward(&mut f, d, &l.norm_2_gamma, &l.norm_2_beta, self.eps);
            x = f;
            layers.push(LayerTape {
                x0,
                qkv,
                attention,
                ctx,
                keep_attention_out,
                norm_1,
                x1,
                gelu_grad,
                act,
                keep_act,
                keep_ff_out,
                norm_2,
            });
        }
        let mut top = scratch::take(n * self.out_tokens * d);
        for w in 0..n {
            top[w * self.out_tokens * d..(w + 1) * self.out_tokens * d]
                .copy_from_slice(&x[(w * s + s - self.out_tokens) * d..(w + 1) * s * d]);
        }
        scratch::give(x);
        // The head stays in f32: its output is the prediction the loss compares
        // with a close target, where bf16 rounding would dominate the gradient.
        let y = self.out.forward(Precision::F32, &top, n * self.out_tokens);
        (
            y,
            ChunkTape {
                windows: n,
                inputs,
                mlp,
                layers,
                top,
            },
        )
    }

    /// Gradients of every parameter from the output gradient `d_out`
    /// (same layout as the forward's output).
    pub fn backward(&self, tape: &Tape, d_out: &[f32]) -> Result<TokenNet, PackedError> {
        let windows: usize = tape.chunks.iter().map(|c| c.windows).sum();
        if d_out.len() != windows * self.output_len() {
            return Err(PackedError::Input(format!(
                "output gradient: {} values, {} expected",
                d_out.len(),
                windows * self.output_len()
            )));
        }
        let mut starts = Vec::new();
        let mut at = 0;
        for c in &tape.chunks {
            starts.push(at);
            at += c.windows * self.output_len();
        }
        let run = |i: usize| {
            let c = &tape.chunks[i];
            self.backward_chunk(
                tape.precision,
                &tape.fused,
                c,
                &d_out[starts[i]..starts[i] + c.windows * self.output_len()],
            )
        };
        let mut grads: Vec<TokenNet> = if tape.chunks.len() == 2 {
            #[cfg(feature = "parallel")]
            {
                let (a, b) = rayon::join(|| run(0), || run(1));
                vec![a, b]
            }
            #[cfg(not(feature = "parallel"))]
            {
                vec![run(0), run(1)]
            }
        } else {
            (0..tape.chunks.len()).map(run).collect()
        };
        let mut total = grads.remove(0);
        for g in grads {
            for (a, b) in total.params_mut().into_iter().zip(g.params()) {
                add_assign(a, b);
            }
            g.recycle();
        }
        Ok(total)
    }

    fn backward_chunk(
        &self,
        p: Precision,
        fused: &[Dense],
        c: &ChunkTape,
        d_out: &[f32],
    ) -> TokenNet {
        let (d, s, n) = (self.d_model(), self.tokens(), c.windows);
        let rows = n * s;
        let mut g = self.zeros_like();
        let d_top = self
            .out
            .backward(
                Precision::F32,
                &c.top,
                d_out,
                n * self.out_tokens,
                &mut g.out,
                true,
            )
            .unwrap_or_default();
        let mut dx = scratch::take_zeroed(rows * d);
        for w in 0..n {
            let dst = (w * s + s - self.out_tokens) * d;
            dx[dst..dst + self.out_tokens * d]
                .copy_from_slice(&d_top[w * self.out_tokens * d..(w + 1) * self.out_tokens * d]);
        }
        scratch::give(d_top);
        let shape = AttentionShape {
            windows: n,
            tokens: s,
            d,
            heads: self.heads,
        };
        for (i, (l, t)) in self.layers.iter().zip(&c.layers).enumerate().rev() {
            let gl = &mut g.layers[i];
            layer_norm_backward(
                &mut dx,
                d,
                &l.norm_2_gamma,
                &t.norm_2,
                &mut gl.norm_2_gamma,
                &mut gl.norm_2_beta,
            );
            // dx is now d(x1 + f'); the feed-forward branch:
            let mut df = scratch::take(dx.len());
            kept_copy(&dx, &t.keep_ff_out, &mut df);
            let mut d_act = l
                .ff_outer
                .backward(p, &t.act, &df, rows, &mut gl.ff_outer, true)
                .unwrap_or_default();
            scratch::give(df);
            apply_keep(&mut d_act, &t.keep_act);
            gelu_backward(&mut d_act, &t.gelu_grad);
            let d_x1 = l
                .ff_inner
                .backward(p, &t.x1, &d_act, rows, &mut gl.ff_inner, true)
                .unwrap_or_default();
            scratch::give(d_act);
            add_assign(&mut dx, &d_x1);
            scratch::give(d_x1);
            layer_norm_backward(
                &mut dx,
                d,
                &l.norm_1_gamma,
                &t.norm_1,
                &mut gl.norm_1_gamma,
                &mut gl.norm_1_beta,
            );
            // dx is now d(x0 + a'); the attention branch:
            let mut da = scratch::take(dx.len());
            kept_copy(&dx, &t.keep_attention_out, &mut da);
            let d_ctx = l
                .output
                .backward(p, &t.ctx, &da, rows, &mut gl.output, true)
                .unwrap_or_default();
            scratch::give(da);
            let mut dqkv = scratch::take(rows * 3 * d);
            attention_backward(shape, &t.qkv, &t.attention, &d_ctx, &mut dqkv);
            scratch::give(d_ctx);
            let mut g_fused = fused[i].zeros_like();
            let d_x0 = fused[i]
                .backward(p, &t.x0, &dqkv, rows, &mut g_fused, true)
                .unwrap_or_default();
            scratch::give(dqkv);
            for row in 0..d {
                for (part, target) in [&mut gl.query, &mut gl.key, &mut gl.value]
                    .into_iter()
                    .enumerate()
                {
                    target.weight[row * d..(row + 1) * d].copy_from_slice(
                        &g_fused.weight[row * 3 * d + part * d..row * 3 * d + (part + 1) * d],
                    );
                }
            }
            for (part, target) in [&mut gl.query, &mut gl.key, &mut gl.value]
                .into_iter()
                .enumerate()
            {
                target
                    .bias
                    .copy_from_slice(&g_fused.bias[part * d..(part + 1) * d]);
            }
            g_fused.recycle();
            add_assign(&mut dx, &d_x0);
            scratch::give(d_x0);
        }
        let mut offset = 0;
        for (gi, group) in self.groups.iter().enumerate() {
            let r = n * group.tokens;
            // Every row of the group's tokens is copied in.
            let mut de = scratch::take(r * d);
            for w in 0..n {
                for j in 0..group.tokens {
                    let src = (w * s + offset + j) * d;
                    de[(w * group.tokens + j) * d..(w * group.tokens + j + 1) * d]
                        .copy_from_slice(&dx[src..src + d]);
                }
            }
            match (&group.embed, &mut g.groups[gi].embed, &c.mlp[gi]) {
                (Embed::Linear(l), Embed::Linear(gl), _) => {
                    l.backward(p, &c.inputs[gi], &de, r, gl, false);
                }
                (Embed::Mlp(a, b), Embed::Mlp(ga, gb), Some((pre, act))) => {
                    let mut d_act = b.backward(p, act, &de, r, gb, true).unwrap_or_default();
                    silu_backward(&mut d_act, pre);
                    a.backward(p, &c.inputs[gi], &d_act, r, ga, false);
                    scratch::give(d_act);
                }
                _ => {}
            }
            scratch::give(de);
            offset += group.tokens;
        }
        scratch::give(dx);
        g
    }
}

impl Drop for Tape {
    /// Gives the activations to the training step's pool for the next pass.
    fn drop(&mut self) {
        for c in self.chunks.drain(..) {
            scratch::give_all(c.inputs);
            for (pre, act) in c.mlp.into_iter().flatten() {
                scratch::give_all([pre, act]);
            }
            for l in c.layers {
                scratch::give_all([
                    l.x0,
                    l.qkv,
                    l.attention.probs,
                    l.attention.keep,
                    l.ctx,
                    l.keep_attention_out,
                    l.norm_1.normalized,
                    l.norm_1.inv_std,
                    l.x1,
                    l.gelu_grad,
                    l.act,
                    l.keep_act,
                    l.keep_ff_out,
                    l.norm_2.normalized,
                    l.norm_2.inv_std,
                ]);
            }
            scratch::give(c.top);
        }
        for f in self.fused.drain(..) {
            f.recycle();
        }
    }
}

/// Half batches (one window stays whole).
fn split(windows: usize) -> Vec<(usize, usize)> {
    if windows >= 2 {
        let a = windows / 2;
        vec![(0, a), (a, windows - a)]
    } else {
        vec![(0, windows)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: u64) -> Vec<f32> {
        seeded_values(n, seed, 1.0)
    }

    fn dense(d_in: usize, d_out: usize, seed: u64) -> Dense {
        Dense::seeded(d_in, d_out, seed, 1.0)
    }

    /// A small network of both embedding kinds whose buffers are large
    /// enough to go through the pool.
    fn network() -> TokenNet {
        let d = 32;
        let layer = |seed: u64| Layer {
            query: dense(d, d, seed),
            key: dense(d, d, seed + 2),
            value: dense(d, d, seed + 4),
            output: dense(d, d, seed + 6),
            ff_inner: dense(d, 64, seed + 8),
            ff_outer: dense(64, d, seed + 10),
            norm_1_gamma: vec![1.0; d],
            norm_1_beta: vec![0.0; d],
            norm_2_gamma: vec![1.1; d],
            norm_2_beta: vec![0.1; d],
        };
        TokenNet {
            groups: vec![
                Group {
                    tokens: 1,
                    embed: Embed::Mlp(dense(1, d, 20), dense(d, d, 22)),
                },
                Group {
                    tokens: 5,
                    embed: Embed::Linear(dense(7, d, 24)),
                },
            ],
            positions: values(6 * d, 26),
            layers: vec![layer(30), layer(50)],
            out: dense(d, 7, 70),
            out_tokens: 5,
            heads: 4,
            eps: 1e-5,
            dropout: 0.1,
        }
    }

    fn gradients(net: &TokenNet) -> (Vec<f32>, TokenNet) {
        let windows = 12;
        let inputs = [values(windows, 80), values(windows * 35, 81)];
        let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
        let (out, tape) = net
            .forward(Precision::F32, &refs, windows, true, 9)
            .expect("shapes");
        let d_out: Vec<f32> = out.iter().map(|v| 2.0 * v).collect();
        let g = net.backward(&tape, &d_out).expect("shapes");
        (out, g)
    }

    #[test]
    fn recycled_buffers_never_leak_into_a_step() {
        let net = network();
        net.check().expect("a valid network");
        let (out_a, grad_a) = gradients(&net);
        // Fill the pool with NaN buffers of every size the step uses; a
        // value read before it is written would then poison the result.
        let lengths: Vec<usize> = (0..400).map(|i| 1024 + i * 97).collect();
        for len in lengths {
            scratch::give(vec![f32::NAN; len]);
        }
        let (out_b, grad_b) = gradients(&net);
        assert!(out_a.iter().all(|v| v.is_finite()));
        assert_eq!(out_a, out_b);
        assert_eq!(grad_a.params(), grad_b.params());
        assert!(grad_b
            .params()
            .iter()
            .all(|t| t.iter().all(|v| v.is_finite())));
        grad_a.recycle();
        grad_b.recycle();
    }
}
