//! The CPU trainer against burn: the same parameters after a round trip,
//! the same gradients of the full training step (f32 to 1e-4 relative on
//! every tensor; bf16 within a stated bound) and the same loss curve.

use burn::module::Module;
use burn::tensor::Device;
use smg_core::{Rng, Skeleton};
use smg_data::dataset::{Dataset, Split};
use smg_data::synth::{generate, SynthConfig};
use smg_model::batch::{make_batch, HostBatch, WindowIndex};
use smg_model::losses::{norm_tensors, MdmLossWeights};
use smg_model::packed_train::*;
use smg_model::train::*;
use smg_model::*;
use smg_packed::train::{Precision, TokenNet};
use std::sync::OnceLock;

fn tiny_dataset() -> &'static Dataset {
    static DS: OnceLock<Dataset> = OnceLock::new();
    DS.get_or_init(|| {
        let clips = generate(
            &SynthConfig {
                frames: 6_000,
                seed: 23,
                players: 16,
            },
            &|_| {},
        );
        Dataset::build(clips, 23, "test".into()).unwrap()
    })
}

fn batch(n: usize, seed: u64) -> HostBatch {
    let ds = tiny_dataset();
    let idx = WindowIndex::new(ds, Split::Train, 3);
    make_batch(ds, &idx.sample(&mut Rng::new(seed), n))
}

fn paper_mdm() -> MdmConfig {
    MdmConfig {
        dropout: 0.0,
        ..MdmConfig::default()
    }
}

fn paper_tgm() -> TgmConfig {
    TgmConfig {
        dropout: 0.0,
        ..TgmConfig::default()
    }
}

fn mdm_train_config(model: MdmConfig, steps: usize) -> MdmTrainConfig {
    MdmTrainConfig {
        model,
        optim: OptimSchedule {
            steps,
            batch_size: 6,
            lr: 1e-3,
            weight_decay: 0.01,
            warmup: 3,
            ema_decay: 0.9,
            epoch_steps: steps,
            eval_windows: 8,
            stride: 4,
            seed: 9,
            grad_clip: 1.0,
            event_lead_frames: None,
            onset_oversample: None,
            skill_oversample: None,
            goal: Default::default(),
        },
        loss: MdmLossWeights::official(),
    }
}

/// Worst per-tensor relative difference `‖a − b‖ / ‖b‖`, with its index.
/// Tensors whose gradient is zero in exact arithmetic (the key biases:
/// softmax ignores a constant per row) are measured against 1e-4 of the
/// largest tensor's norm instead of their own rounding noise.
fn worst_relative(a: &TokenNet, b: &TokenNet) -> (f64, usize) {
    let norm = |y: &Vec<f32>| y.iter().map(|q| (*q as f64).powi(2)).sum::<f64>().sqrt();
    let floor = 1e-4 * b.params().into_iter().map(norm).fold(0.0, f64::max);
    let mut worst = (0.0f64, 0usize);
    for (i, (x, y)) in a.params().into_iter().zip(b.params()).enumerate() {
        let diff: f64 = x
            .iter()
            .zip(y)
            .map(|(p, q)| ((p - q) as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        let rel = diff / norm(y).max(floor).max(1e-12);
        if rel > worst.0 {
            worst = (rel, i);
        }
    }
    worst
}

/// `‖a − b‖ / ‖b‖` over all parameters together.
fn whole_relative(a: &TokenNet, b: &TokenNet) -> f64 {
    let (mut diff, mut norm) = (0.0f64, 0.0f64);
    for (x, y) in a.params().into_iter().zip(b.params()) {
        for (p, q) in x.iter().zip(y) {
            diff += ((p - q) as f64).powi(2);
            norm += (*q as f64).powi(2);
        }
    }
    (diff / norm.max(1e-30)).sqrt()
}

#[test]
fn token_nets_round_trip_through_the_burn_models() {
    let dev = Device::flex();
    let mdm = paper_mdm().init(&dev);
    let net = mdm.token_net(0.0).unwrap();
    let back = paper_mdm().init(&dev).with_token_net(&net, &dev).unwrap();
    assert_eq!(back.token_net(0.0).unwrap(), net);
    let tgm = paper_tgm().init(&dev);
    let net = tgm.token_net(0.0).unwrap();
    let back = paper_tgm().init(&dev).with_token_net(&net, &dev).unwrap();
    assert_eq!(back.token_net(0.0).unwrap(), net);
}

/// burn's gradients of the full MDM step (every loss) as a token net.
fn burn_mdm_gradients(model: &Mdm, cfg: &MdmTrainConfig, b: &HostBatch, seed: u64) -> TokenNet {
    let dev = Device::flex();
    let ad = dev.clone().autodiff();
    let schedule = Schedule::cosine(cfg.model.steps).unwrap();
    let norm = norm_tensors(
        &tiny_dataset().norm.motion,
        smg_core::frame::NET_FRAME_DIM,
        &ad,
    );
    let mut rng = Rng::new(seed);
    let (loss, _) = mdm_batch_loss(
        model,
        cfg,
        &schedule,
        &norm,
        &Skeleton::reference(),
        b,
        &mut rng,
        true,
        None,
        &ad,
    );
    let grads = loss.backward();
    let g = model.clone().map(&mut GradientsAsParams {
        grads: &grads,
        device: &dev,
    });
    g.token_net(0.0).unwrap()
}

#[test]
fn the_mdm_steps_gradients_match_burn_autodiff_on_every_tensor() {
    let cfg = mdm_train_config(paper_mdm(), 1);
    let model = cfg.model.init(&Device::flex().autodiff());
    let b = batch(5, 3);
    let want = burn_mdm_gradients(&model, &cfg, &b, 11);
    let net = model.token_net(0.0).unwrap();
    let (_, got) = mdm_gradients(
        &net,
        &cfg,
        &tiny_dataset().norm.motion,
        &b,
        11,
        true,
        Precision::F32,
    )
    .unwrap();
    let (rel, at) = worst_relative(&got.unwrap(), &want);
    assert!(
        rel < 1e-4,
        "f32 gradients differ from burn's by {rel:.2e} (tensor {at})"
    );
}

/// The committed (trained) MDM as a token net.
fn committed_mdm() -> TokenNet {
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../weights/mdm.safetensors"
    ))
    .expect("committed weights");
    let (mdm, _) =
        smg_model::weights::load::<smg_model::MdmConfig>(&bytes, None, &Device::flex()).unwrap();
    mdm.token_net(0.0).unwrap()
}

/// The bound of the bf16 path, on the network itself: the trained MDM's
/// output within 2 % of f32's and its parameter gradients (from a fixed
/// output gradient) within 5 %. Through the full training step the
/// difference is larger (6–13 % on the shipped weights, three batches,
/// printed by the second test): a trained model's output is close to its
/// target, so the loss gradient is a small difference that the bf16 forward
/// perturbs. That the bf16 run learns like the f32 run is shown by their
/// loss curves (docs/training.md).
#[test]
fn bf16_products_keep_the_trained_mdm_within_two_percent_of_f32() {
    if Precision::fastest() != Precision::Bf16 {
        eprintln!("no AMX on this CPU: the bf16 path falls back to f32");
    }
    let net = committed_mdm();
    let n = 6;
    let mut rng = Rng::new(8);
    let inputs: Vec<Vec<f32>> = (0..net.groups.len())
        .map(|g| (0..n * net.input_len(g)).map(|_| rng.normal()).collect())
        .collect();
    let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
    let (y32, t32) = net.forward(Precision::F32, &refs, n, false, 1).unwrap();
    let (y16, t16) = net.forward(Precision::Bf16, &refs, n, false, 1).unwrap();
    let rel = |a: &[f32], b: &[f32]| {
        let d: f64 = a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
        let m: f64 = b.iter().map(|y| (*y as f64).powi(2)).sum();
        (d / m.max(1e-30)).sqrt()
    };
    let out = rel(&y16, &y32);
    let d_out: Vec<f32> = (0..y32.len()).map(|_| rng.normal() * 1e-3).collect();
    let g32 = net.backward(&t32, &d_out).unwrap();
    let g16 = net.backward(&t16, &d_out).unwrap();
    let whole = whole_relative(&g16, &g32);
    let (worst, at) = worst_relative(&g16, &g32);
    eprintln!(
        "bf16 vs f32: output {out:.2e}; gradients whole {whole:.2e}, worst tensor {at} {worst:.2e}"
    );
    assert!(out < 0.02, "output {out:.2e}");
    assert!(
        whole < 0.05,
        "gradients {whole:.2e} (worst tensor {at}: {worst:.2e})"
    );
}

#[test]
fn bf16_full_training_steps_gradients_are_measured() {
    let cfg = mdm_train_config(paper_mdm(), 1);
    let net = committed_mdm();
    let norm = &tiny_dataset().norm.motion;
    for seed in [4, 5, 6] {
        let b = batch(6, seed);
        let (l32, f32_grads) =
            mdm_gradients(&net, &cfg, norm, &b, seed, true, Precision::F32).unwrap();
        let (l16, bf16_grads) =
            mdm_gradients(&net, &cfg, norm, &b, seed, true, Precision::Bf16).unwrap();
        let (h, f) = (bf16_grads.unwrap(), f32_grads.unwrap());
        let whole = whole_relative(&h, &f);
        eprintln!(
            "batch {seed}: loss {l32:.4} (f32) vs {l16:.4} (bf16); gradients differ by {whole:.2e}"
        );
        assert!(
            (l16 - l32).abs() < 0.02 * l32.abs(),
            "the loss itself agrees"
        );
        assert!(whole < 0.5, "the gradient keeps its direction: {whole:.2e}");
    }
}

#[test]
fn the_tgm_gradients_match_burn_autodiff_on_every_tensor() {
    let dev = Device::flex();
    let ad = dev.clone().autodiff();
    let model = paper_tgm().init(&ad);
    let b = batch(5, 5);
    let burn_model = model.clone();
    let mut rng = Rng::new(13);
    let (loss, _) = tgm_batch_loss(&burn_model, &b, &mut rng, &ad);
    let grads = loss.backward();
    let want = burn_model
        .map(&mut GradientsAsParams {
            grads: &grads,
            device: &dev,
        })
        .token_net(0.0)
        .unwrap();
    let (_, got) = tgm_gradients(&model.token_net(0.0).unwrap(), &b, 13, Precision::F32).unwrap();
    let (rel, at) = worst_relative(&got.unwrap(), &want);
    assert!(
        rel < 1e-4,
        "f32 gradients differ from burn's by {rel:.2e} (tensor {at})"
    );
}

struct Curve(Vec<LogPoint>);
impl TrainObserver for Curve {
    fn log(&mut self, p: &LogPoint, _: usize) {
        self.0.push(p.clone());
    }
    fn checkpoint(&mut self, _: &[u8], _: &[u8], _: &Progress) {}
}

#[test]
fn the_cpu_trainer_follows_burns_loss_curve_and_writes_the_same_model() {
    let ds = tiny_dataset();
    let small = MdmConfig {
        layers: 2,
        heads: 2,
        d_model: 32,
        d_ff: 64,
        dropout: 0.0,
        steps: 4,
        past_dropout: 0.15,
        past_noise: 0.0,
        own_past: 0.0,
        own_past_steps: 2,
        skill_dropout: 0.0,
    };
    let cfg = mdm_train_config(small, 30);
    let dev = Device::flex();
    // Both start from the same saved weights (the device's random stream is
    // shared with the tests that run beside this one).
    let meta = smg_model::weights::WeightsMeta {
        config: cfg.model.clone(),
        motion_norm: ds.norm.motion.clone(),
        traj_norm: ds.norm.trajectory.clone(),
        provenance: String::new(),
    };
    let start = smg_model::weights::save(
        &cfg.model.init(&dev),
        smg_model::weights::ModelKind::Mdm,
        &meta,
        smg_model::weights::Precision::F32,
    )
    .unwrap();
    let resume = || Resume {
        model: &start,
        ema: &start,
        progress: Progress::default(),
    };
    let mut burn_curve = Curve(Vec::new());
    let (burn_model, _) = train_mdm(
        ds,
        &cfg,
        &dev,
        Some(resume()),
        &mut burn_curve,
        String::new(),
    )
    .unwrap();
    let mut packed_curve = Curve(Vec::new());
    let (packed_model, progress) = train_mdm_packed(
        ds,
        &cfg,
        &dev,
        Some(resume()),
        None,
        &mut packed_curve,
        String::new(),
        Precision::F32,
    )
    .unwrap();
    assert_eq!(progress.step, 30);
    for (a, b) in burn_curve.0.iter().zip(&packed_curve.0) {
        assert!(
            (a.train - b.train).abs() < 2e-3 * a.train.abs().max(1.0),
            "step {}: burn {} vs CPU trainer {}",
            a.step,
            a.train,
            b.train
        );
    }
    let (rel, at) = worst_relative(
        &packed_model.token_net(0.0).unwrap(),
        &burn_model.token_net(0.0).unwrap(),
    );
    assert!(
        rel < 1e-3,
        "EMA weights after 30 steps differ by {rel:.2e} (tensor {at})"
    );
}
