//! `smg bench train`: training samples per second of both paper-sized
//! networks on the CPU trainer (smg-packed), f32 and bf16, at batch 32 and
//! 64 — the network step (forward + backward + AdamW) and the MDM's full
//! step (with the FK, velocity, contact and ball losses in burn) — beside
//! burn's own step, with the GFLOP/s the products reach.

use anyhow::Context;
use burn::tensor::Device;
use smg_core::Rng;
use smg_model::batch::{make_batch, WindowIndex};
use smg_model::losses::MdmLossWeights;
use smg_model::packed_train::{mdm_gradients, tgm_gradients};
use smg_model::train::{MdmTrainConfig, OptimSchedule};
use smg_model::{MdmConfig, TgmConfig};
use smg_packed::train::{AdamW, AdamWSettings, Precision, TokenNet};
use std::path::Path;
use std::time::Instant;

fn optimizer(net: &TokenNet) -> AdamW {
    net.adamw(AdamWSettings {
        weight_decay: 0.0,
        clip_norm: 1.0,
        ..Default::default()
    })
}

/// Seconds per call of `f`, best of `reps` after one warm-up.
fn best_seconds(reps: usize, mut f: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<f64> {
    f()?;
    let mut best = f64::INFINITY;
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        f()?;
        best = best.min(t0.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// The network step alone: forward, backward from a fixed output gradient, AdamW.
fn network_step(
    net: &mut TokenNet,
    opt: &mut AdamW,
    p: Precision,
    batch: usize,
    seed: u64,
) -> anyhow::Result<()> {
    let mut rng = Rng::new(seed);
    let inputs: Vec<Vec<f32>> = (0..net.groups.len())
        .map(|g| {
            (0..batch * net.input_len(g))
                .map(|_| rng.normal())
                .collect()
        })
        .collect();
    let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
    let (out, tape) = net.forward(p, &refs, batch, true, seed)?;
    let d_out: Vec<f32> = out.iter().map(|v| 2.0 * v / out.len() as f32).collect();
    let mut g = net.backward(&tape, &d_out)?;
    opt.step(1e-4, net.params_mut(), g.params_mut());
    g.recycle();
    Ok(())
}

/// Runs the benchmark, printing a Markdown table.
pub fn run(
    data: &Path,
    reps: usize,
    precisions: &[String],
    batches: &[usize],
) -> anyhow::Result<()> {
    let dev = Device::flex();
    let ds = crate::load_dataset(data)?;
    let index = WindowIndex::new(&ds, smg_data::dataset::Split::Train, 2);
    let mdm_cfg = MdmTrainConfig {
        model: MdmConfig::default(),
        optim: OptimSchedule {
            steps: 1,
            batch_size: 32,
            lr: 1e-4,
            weight_decay: 0.0,
            warmup: 1,
            ema_decay: 0.99,
            epoch_steps: 1,
            eval_windows: 1,
            stride: 2,
            seed: 1,
            grad_clip: 1.0,
            event_lead_frames: None,
            onset_oversample: None,
            skill_oversample: None,
            goal: Default::default(),
        },
        loss: MdmLossWeights::official(),
    };
    let mdm = MdmConfig::default().init(&dev).token_net(0.1)?;
    let tgm = TgmConfig::default().init(&dev).token_net(0.1)?;
    println!("| network | step | precision | batch | samples/s | GFLOP/s (3 × forward) |");
    println!("|---|---|---|---|---|---|");
    let mut chosen = Vec::new();
    for name in precisions {
        match name.as_str() {
            "f32" => chosen.push(Precision::F32),
            "bf16" if Precision::fastest() == Precision::Bf16 => chosen.push(Precision::Bf16),
            "bf16" => eprintln!("no bf16 products (AMX or AVX512-BF16) on this CPU: skipping bf16"),
            other => anyhow::bail!("unknown precision {other:?} (f32, bf16)"),
        }
    }
    for p in chosen {
        for &batch in batches {
            for (name, base) in [("MDM", &mdm), ("TGM", &tgm)] {
                let mut net = base.clone();
                let mut opt = optimizer(&net);
                let mut seed = 0;
                let s = best_seconds(reps, || {
                    seed += 1;
                    network_step(&mut net, &mut opt, p, batch, seed)
                })?;
                let gflops = 3.0 * 2.0 * net.forward_macs(batch) as f64 / s / 1e9;
                println!(
                    "| {name} | network + AdamW | {} | {batch} | {:.1} | {gflops:.0} |",
                    p.name(),
                    batch as f64 / s
                );
            }
            for (name, is_mdm) in [("MDM", true), ("TGM", false)] {
                let mut net = if is_mdm { mdm.clone() } else { tgm.clone() };
                let mut opt = optimizer(&net);
                let mut seed = 0;
                let s = best_seconds(reps, || {
                    seed += 1;
                    let b = make_batch(&ds, &index.sample(&mut Rng::new(seed), batch));
                    let (_, g) = if is_mdm {
                        mdm_gradients(&net, &mdm_cfg, &ds.norm.motion, &b, seed, true, p)
                    } else {
                        tgm_gradients(&net, &b, seed, p)
                    }?;
                    let mut g = g.context("no gradients")?;
                    opt.step(1e-4, net.params_mut(), g.params_mut());
                    g.recycle();
                    Ok(())
                })?;
                let gflops = 3.0 * 2.0 * net.forward_macs(batch) as f64 / s / 1e9;
                println!("| {name} | full training step (batch, losses, AdamW) | {} | {batch} | {:.1} | {gflops:.0} |", p.name(), batch as f64 / s);
            }
        }
    }
    println!("\n(threads: {}; burn's own step: `smg bench models`; PyTorch: `python3 bench/torch_train.py`)", smg_packed::threads());
    Ok(())
}
