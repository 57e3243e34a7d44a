//! Times the encoder of the motion model's shape (102 tokens, d = 256,
//! d_ff = 1024, 4 layers, 4 heads) with random weights, per kernel:
//! `cargo run --release -p smg-packed --example encoder_profile [reps]`.

use smg_packed::{
    Encoder, EncoderLayerWeights, EncoderWeights, Kernel, LinearWeights, NormWeights,
};
use std::time::Instant;

fn lin(d_in: usize, d_out: usize, seed: &mut u32) -> LinearWeights {
    let mut next = || {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 17;
        *seed ^= *seed << 5;
        (*seed as f32 / u32::MAX as f32 - 0.5) * 0.1
    };
    LinearWeights {
        d_in,
        d_out,
        weight: (0..d_in * d_out).map(|_| next()).collect(),
        bias: Some((0..d_out).map(|_| next()).collect()),
    }
}

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let (d, f, tokens) = (256, 1024, 102);
    let mut seed = 7u32;
    let norm = NormWeights {
        gamma: vec![1.0; d],
        beta: vec![0.0; d],
    };
    let layers = (0..4)
        .map(|_| EncoderLayerWeights {
            query: lin(d, d, &mut seed),
            key: lin(d, d, &mut seed),
            value: lin(d, d, &mut seed),
            output: lin(d, d, &mut seed),
            ff_inner: lin(d, f, &mut seed),
            ff_outer: lin(f, d, &mut seed),
            norm_1: norm.clone(),
            norm_2: norm.clone(),
        })
        .collect();
    let w = EncoderWeights {
        d_model: d,
        d_ff: f,
        heads: 4,
        eps: 1e-5,
        layers,
    };
    let only = std::env::var("KERNEL").ok();
    for kernel in Kernel::available() {
        if only.as_deref().is_some_and(|k| k != kernel.name()) {
            continue;
        }
        let enc = Encoder::new(kernel, &w).unwrap();
        let x0: Vec<f32> = (0..tokens * d)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0)
            .collect();
        let mut times = Vec::new();
        for _ in 0..reps {
            let mut x = x0.clone();
            let t = Instant::now();
            enc.forward(&mut x);
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let med = times[reps / 2];
        println!(
            "{}: {med:.2} ms median, {:.0} GFLOP/s",
            kernel.name(),
            2.0 * enc.macs(tokens) as f64 / med / 1e6
        );
    }
}
