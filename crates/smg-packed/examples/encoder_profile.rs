//! Times the encoder of the motion model's shape (102 tokens, d = 256,
//! d_ff = 1024, 4 layers, 4 heads) with random weights, per kernel:
//! `cargo run --release -p smg-packed --example encoder_profile [reps]`.

use smg_packed::{Encoder, EncoderWeights, Kernel};
use std::time::Instant;

fn main() {
    let reps: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let (d, tokens) = (256, 102);
    let w = EncoderWeights::random(4, d, 1024, 4, 7);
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
