//! Times the CPU trainer's network step (forward, backward, AdamW) at the
//! motion model's shape (102 tokens, d = 256, d_ff = 1024, 4 layers, 4
//! heads; `tgm`: the trajectory model's 57 tokens and 8 layers) with random
//! weights, for a profiler to look at:
//! `cargo run --release -p smg-packed --example train_profile [steps] [batch] [mdm|tgm] [f32|bf16]`.

use smg_packed::train::{
    seeded_values, AdamWSettings, Dense, Embed, Group, Layer, Precision, TokenNet,
};
use std::time::Instant;

fn values(n: usize, seed: u64) -> Vec<f32> {
    seeded_values(n, seed, 0.1)
}

fn dense(d_in: usize, d_out: usize, seed: u64) -> Dense {
    Dense::seeded(d_in, d_out, seed, 0.1)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let steps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(20);
    let batch: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(32);
    let tgm = args.next().as_deref() == Some("tgm");
    let precision = match args.next().as_deref() {
        Some("bf16") => Precision::Bf16,
        _ => Precision::F32,
    };
    let (d, d_ff) = (256, 1024);
    let (features, tokens, out_tokens, layers, out_features) = if tgm {
        (8, 57, 45, 8, 8)
    } else {
        (300, 102, 45, 4, 300)
    };
    let layer = |seed: u64| Layer {
        query: dense(d, d, seed),
        key: dense(d, d, seed + 2),
        value: dense(d, d, seed + 4),
        output: dense(d, d, seed + 6),
        ff_inner: dense(d, d_ff, seed + 8),
        ff_outer: dense(d_ff, d, seed + 10),
        norm_1_gamma: vec![1.0; d],
        norm_1_beta: vec![0.0; d],
        norm_2_gamma: vec![1.0; d],
        norm_2_beta: vec![0.0; d],
    };
    let mut net = TokenNet {
        groups: vec![
            Group {
                tokens: 1,
                embed: Embed::Mlp(dense(1, d, 20), dense(d, d, 22)),
            },
            Group {
                tokens: tokens - 1,
                embed: Embed::Linear(dense(features, d, 24)),
            },
        ],
        positions: values(tokens * d, 26),
        layers: (0..layers).map(|l| layer(30 + 20 * l as u64)).collect(),
        out: dense(d, out_features, 70),
        out_tokens,
        heads: 4,
        eps: 1e-5,
        dropout: 0.1,
    };
    let mut adamw = net.adamw(AdamWSettings::default());
    let inputs = [
        values(batch, 80),
        values(batch * (tokens - 1) * features, 81),
    ];
    let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
    let start = Instant::now();
    for step in 0..steps {
        let (out, tape) = net
            .forward(precision, &refs, batch, true, step as u64)
            .expect("shapes");
        let d_out: Vec<f32> = out.iter().map(|v| 2.0 * v).collect();
        let mut grads = net.backward(&tape, &d_out).expect("shapes");
        adamw.step(1e-4, net.params_mut(), grads.params_mut());
        grads.recycle();
    }
    let s = start.elapsed().as_secs_f64();
    println!(
        "{:.1} windows/s ({})",
        (steps * batch) as f64 / s,
        precision.name()
    );
}
