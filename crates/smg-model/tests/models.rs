//! Token paths, training progress on a tiny dataset, weight files, and the
//! committed weights against random ones.

use burn::tensor::{Device, Tensor};
use smg_core::Rng;
use smg_data::dataset::{Dataset, Split};
use smg_data::synth::{generate, SynthConfig};
use smg_model::batch::{make_batch, make_batch_with_goal, GoalPoint, WindowIndex};
use smg_model::tokens::{one_hot, tensor2, tensor3};
use smg_model::train::*;
use smg_model::weights::*;
use smg_model::*;
use std::sync::OnceLock;

fn tiny_dataset() -> &'static Dataset {
    static DS: OnceLock<Dataset> = OnceLock::new();
    DS.get_or_init(|| {
        Dataset::build(
            generate(
                &SynthConfig {
                    frames: 6_000,
                    seed: 21,
                    players: 16,
                },
                &|_| {},
            ),
            21,
            "test".into(),
        )
        .unwrap()
    })
}

fn small_tgm() -> TgmConfig {
    TgmConfig {
        layers: 2,
        heads: 2,
        d_model: 32,
        d_ff: 64,
        dropout: 0.0,
    }
}

fn small_mdm() -> MdmConfig {
    MdmConfig {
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
    }
}

#[test]
fn token_paths_have_the_papers_shapes() {
    let dev = Device::flex();
    let tgm = TgmConfig::default().init(&dev);
    let b = 2;
    let out = tgm.forward(TgmInput {
        skill: tensor2(one_hot(&[0, 3], 6), b, 6, &dev),
        past: Tensor::zeros([b, 10, 8], &dev),
        goal: Tensor::zeros([b, 8], &dev),
        noise: Tensor::ones([b, 45, 8], &dev),
    });
    assert_eq!(out.dims(), [2, 45, 8]);
    assert_eq!(Tgm::TOKENS, 57);
    let mdm = MdmConfig::default().init(&dev);
    let cond = MdmCondition {
        skill: tensor2(one_hot(&[1, 5], 6), b, 6, &dev),
        trajectory: Tensor::zeros([b, 45, 8], &dev),
        past: Tensor::zeros([b, 10, 168], &dev),
    };
    let x0 = mdm.forward(
        Tensor::zeros([b, 45, 168], &dev),
        mdm.time_features(&[7, 0], &dev),
        &cond,
    );
    assert_eq!(x0.dims(), [2, 45, 168]);
    assert_eq!(Mdm::TOKENS, 102);
    // Paper-sized parameter counts (≈ 6.3 M for the 8-layer TGM, ≈ 3.3 M for the MDM).
    let count = |p: Vec<(String, Vec<usize>, Vec<f32>)>| p.iter().map(|x| x.2.len()).sum::<usize>();
    let (nt, nm) = (count(parameters(&tgm)), count(parameters(&mdm)));
    assert!((6_000_000..7_000_000).contains(&nt), "{nt}");
    assert!((3_000_000..3_800_000).contains(&nm), "{nm}");
}

struct Quiet(Vec<LogPoint>);
impl TrainObserver for Quiet {
    fn log(&mut self, p: &LogPoint, _: usize) {
        self.0.push(p.clone());
    }
    fn checkpoint(&mut self, _: &[u8], _: &[u8], _: &Progress) {}
}

fn schedule(steps: usize) -> OptimSchedule {
    OptimSchedule {
        steps,
        batch_size: 16,
        lr: 3e-3,
        weight_decay: 0.0,
        warmup: 5,
        ema_decay: 0.9,
        epoch_steps: steps,
        eval_windows: 16,
        stride: 4,
        seed: 5,
        grad_clip: 1.0,
        event_lead_frames: None,
        onset_oversample: None,
        skill_oversample: None,
        goal: Default::default(),
    }
}

#[test]
fn tgm_loss_falls_by_a_third_within_160_steps() {
    let ds = tiny_dataset();
    let mut obs = Quiet(Vec::new());
    let cfg = TgmTrainConfig {
        model: small_tgm(),
        optim: schedule(160),
    };
    let (_, progress) =
        train_tgm(ds, &cfg, &Device::flex(), None, &mut obs, String::new()).unwrap();
    let first = obs.0.first().unwrap().train;
    let last = obs.0.last().unwrap().train;
    assert!(last < 0.7 * first, "TGM loss {first} -> {last}");
    assert_eq!(progress.step, 160);
}

#[test]
fn mdm_loss_falls_by_a_third_within_60_steps() {
    let ds = tiny_dataset();
    let mut obs = Quiet(Vec::new());
    let cfg = MdmTrainConfig {
        model: small_mdm(),
        optim: schedule(60),
        loss: smg_model::losses::MdmLossWeights::official(),
    };
    train_mdm(ds, &cfg, &Device::flex(), None, &mut obs, String::new()).unwrap();
    let first = obs.0.first().unwrap().train;
    let last = obs.0.last().unwrap().train;
    assert!(last < 0.7 * first, "MDM loss {first} -> {last}");
}

fn meta<C>(config: C, ds: &Dataset) -> WeightsMeta<C> {
    WeightsMeta {
        config,
        motion_norm: ds.norm.motion.clone(),
        traj_norm: ds.norm.trajectory.clone(),
        provenance: "test".into(),
    }
}

#[test]
fn save_load_is_bit_exact_and_f16_is_close() {
    let dev = Device::flex();
    let ds = tiny_dataset();
    let m = small_mdm().init(&dev);
    let bytes = save(&m, ModelKind::Mdm, &meta(small_mdm(), ds), Precision::F32).unwrap();
    let (back, meta_back) = load::<MdmConfig>(&bytes, Some(&sha256_hex(&bytes)), &dev).unwrap();
    assert_eq!(parameters(&m), parameters(&back));
    assert_eq!(meta_back.config, small_mdm());
    assert_eq!(meta_back.motion_norm, ds.norm.motion);
    let half = save(&m, ModelKind::Mdm, &meta(small_mdm(), ds), Precision::F16).unwrap();
    let (h, _) = load::<MdmConfig>(&half, None, &dev).unwrap();
    for ((_, _, a), (_, _, b)) in parameters(&m).iter().zip(parameters(&h).iter()) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-3 * x.abs().max(1e-2));
        }
    }
    // And f16 saving is stable: saving the loaded model again gives the same parameters.
    let again = save(&h, ModelKind::Mdm, &meta(small_mdm(), ds), Precision::F16).unwrap();
    let (h2, _) = load::<MdmConfig>(&again, None, &dev).unwrap();
    assert_eq!(parameters(&h), parameters(&h2));
}

#[test]
fn bad_weights_are_rejected_with_clear_errors() {
    let dev = Device::flex();
    let ds = tiny_dataset();
    let tgm_bytes = save(
        &small_tgm().init(&dev),
        ModelKind::Tgm,
        &meta(small_tgm(), ds),
        Precision::F16,
    )
    .unwrap();
    // Truncated.
    let e = load::<TgmConfig>(&tgm_bytes[..tgm_bytes.len() - 100], None, &dev)
        .err()
        .unwrap();
    assert!(matches!(e, WeightsError::Container(_)), "{e}");
    // The other model.
    let e = load::<MdmConfig>(&tgm_bytes, None, &dev).err().unwrap();
    assert_eq!(
        e,
        WeightsError::WrongModel {
            expected: "mdm",
            found: "tgm".into()
        }
    );
    assert!(e.to_string().contains("tgm weights file, expected mdm"));
    // SHA mismatch.
    let e = load::<TgmConfig>(&tgm_bytes, Some(&"0".repeat(64)), &dev)
        .err()
        .unwrap();
    assert!(matches!(e, WeightsError::Sha { .. }), "{e}");
    // Wrong shapes: weights of a 32-wide model under a config that says 48.
    let wide = TgmConfig {
        d_model: 48,
        ..small_tgm()
    };
    let mislabelled = save(
        &small_tgm().init(&dev),
        ModelKind::Tgm,
        &meta(wide, ds),
        Precision::F16,
    )
    .unwrap();
    let e = load::<TgmConfig>(&mislabelled, None, &dev).err().unwrap();
    assert!(matches!(e, WeightsError::Shape { .. }), "{e}");
    // A missing parameter: a 1-layer file under a 2-layer config.
    let shallow = save(
        &TgmConfig {
            layers: 1,
            ..small_tgm()
        }
        .init(&dev),
        ModelKind::Tgm,
        &meta(small_tgm(), ds),
        Precision::F16,
    )
    .unwrap();
    assert!(matches!(
        load::<TgmConfig>(&shallow, None, &dev).err().unwrap(),
        WeightsError::Missing(_)
    ));
    // Parameters the model does not have: a 2-layer file under a 1-layer config.
    let deep = save(
        &small_tgm().init(&dev),
        ModelKind::Tgm,
        &meta(
            TgmConfig {
                layers: 1,
                ..small_tgm()
            },
            ds,
        ),
        Precision::F16,
    )
    .unwrap();
    let e = load::<TgmConfig>(&deep, None, &dev).err().unwrap();
    assert!(matches!(e, WeightsError::Unused(n, _) if n > 0), "{e}");
    // A NaN anywhere, here in the normalisation.
    let mut poisoned = meta(small_tgm(), ds);
    poisoned.traj_norm.mean[3] = f32::NAN;
    let nan = save(
        &small_tgm().init(&dev),
        ModelKind::Tgm,
        &poisoned,
        Precision::F16,
    )
    .unwrap();
    let e = load::<TgmConfig>(&nan, None, &dev).err().unwrap();
    assert!(e.to_string().contains("NaN"), "{e}");
    // A dataset file is not weights.
    let e = load::<TgmConfig>(&ds.to_bytes().unwrap(), None, &dev)
        .err()
        .unwrap();
    assert!(matches!(e, WeightsError::Container(_)), "{e}");
}

/// FK position error (m) of the x̂_0 prediction from pure noise at t = T−1 on held-out windows.
fn x0_fk_error(
    model: &Mdm,
    cfg: &MdmConfig,
    ds: &Dataset,
    norm: &smg_core::NormStats,
    dev: &Device,
) -> f32 {
    let idx = WindowIndex::new(ds, Split::Test, 15);
    let windows = idx.spread(48);
    let mut b = make_batch(ds, &windows);
    // Re-normalise with the weights' statistics.
    let renorm = |v: &mut Vec<f32>, width: usize| {
        for (k, x) in v.iter_mut().enumerate() {
            let f = k % width;
            let raw = *x * ds.norm.motion.std[f] + ds.norm.motion.mean[f];
            *x = (raw - norm.mean[f]) / norm.std[f];
        }
    };
    renorm(&mut b.past_motion, 168);
    renorm(&mut b.future_motion, 168);
    let t = cfg.steps - 1;
    let mut rng = Rng::new(77);
    let noise: Vec<f32> = (0..b.size * 45 * 168).map(|_| rng.normal()).collect();
    let cond = mdm_condition(&b, &b.skill, b.past_motion.clone(), dev);
    let pred = model.forward(
        tensor3(noise, b.size, 45, 168, dev),
        model.time_features(&vec![t; b.size], dev),
        &cond,
    );
    let nt = smg_model::losses::norm_tensors(norm, 168, dev);
    let den = |x: Tensor<3>| x * nt.1.clone() + nt.0.clone();
    let target = tensor3(b.future_motion.clone(), b.size, 45, 168, dev);
    let skel = smg_core::Skeleton::reference();
    let p = smg_model::fk::forward_kinematics(den(pred), &skel, dev);
    let g = smg_model::fk::forward_kinematics(den(target), &skel, dev);
    (p - g)
        .powf_scalar(2.0)
        .sum_dim(3)
        .sqrt()
        .mean()
        .into_scalar::<f32>()
}

#[test]
fn committed_mdm_beats_random_weights_on_held_out_windows() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/mdm.safetensors");
    let Ok(bytes) = std::fs::read(&path) else {
        panic!(
            "committed weights missing at {} (run ./scripts/train.sh)",
            path.display()
        );
    };
    let dev = Device::flex();
    let (trained, meta) = load::<MdmConfig>(&bytes, None, &dev).unwrap();
    // Unseen players and seed: a fresh held-out set.
    let ds = Dataset::build(
        generate(
            &SynthConfig {
                frames: 12_000,
                seed: 991,
                players: 32,
            },
            &|_| {},
        ),
        991,
        "held-out".into(),
    )
    .unwrap();
    let e_trained = x0_fk_error(&trained, &meta.config, &ds, &meta.motion_norm, &dev);
    dev.seed(3);
    let random = meta.config.init(&dev);
    let e_random = x0_fk_error(&random, &meta.config, &ds, &meta.motion_norm, &dev);
    eprintln!("x0 FK error from t = T: trained {e_trained:.3} m, random {e_random:.3} m");
    // Measured with the shipped weights: trained 0.34 m, random 1.90 m.
    assert!(
        e_trained < 0.3 * e_random,
        "trained {e_trained} vs random {e_random}"
    );
    assert!(e_trained < 0.45, "trained weights should place joints within 45 cm on average from pure noise, got {e_trained}");
}

#[test]
fn committed_tgm_beats_random_weights_on_held_out_windows() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/tgm.safetensors");
    let bytes = std::fs::read(&path)
        .unwrap_or_else(|_| panic!("committed weights missing at {}", path.display()));
    let dev = Device::flex();
    let (trained, meta) = load::<TgmConfig>(&bytes, None, &dev).unwrap();
    let ds = Dataset::build(
        generate(
            &SynthConfig {
                frames: 12_000,
                seed: 992,
                players: 32,
            },
            &|_| {},
        ),
        992,
        "held-out".into(),
    )
    .unwrap();
    let windows = WindowIndex::new(&ds, Split::Test, 15).spread(48);
    // The kind of target point G the committed TGM was trained with (its
    // manifest's schedule; the official code's endpoint when it says none).
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(path.with_file_name("tgm.manifest.json")).expect("the TGM's manifest"),
    )
    .expect("the TGM's manifest is JSON");
    let goal: GoalPoint =
        serde_json::from_value(manifest["schedule"]["goal"].clone()).unwrap_or(GoalPoint::Endpoint);
    let b = make_batch_with_goal(&ds, &windows, goal);
    let renorm = |v: &[f32]| -> Vec<f32> {
        v.iter()
            .enumerate()
            .map(|(k, x)| {
                let f = k % 8;
                (x * ds.norm.trajectory.std[f] + ds.norm.trajectory.mean[f]
                    - meta.traj_norm.mean[f])
                    / meta.traj_norm.std[f]
            })
            .collect()
    };
    // Mean ground-position error (m) of the predicted 1.5 s future.
    let error = |m: &Tgm| -> f32 {
        let mut rng = Rng::new(5);
        let noise: Vec<f32> = (0..b.size * 45 * 8).map(|_| rng.normal()).collect();
        let pred = m.forward(TgmInput {
            skill: tensor2(one_hot(&b.skill, 6), b.size, 6, &dev),
            past: tensor3(renorm(&b.past_traj), b.size, 10, 8, &dev),
            goal: tensor2(renorm(&b.goal), b.size, 8, &dev),
            noise: tensor3(noise, b.size, 45, 8, &dev),
        });
        let p = pred
            .into_data()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .unwrap();
        let g = renorm(&b.future_traj);
        let mut sum = 0.0;
        for i in 0..b.size * 45 {
            let d =
                |v: &[f32], k: usize| v[i * 8 + k] * meta.traj_norm.std[k] + meta.traj_norm.mean[k];
            sum += ((d(&p, 0) - d(&g, 0)).powi(2) + (d(&p, 1) - d(&g, 1)).powi(2)).sqrt();
        }
        sum / (b.size * 45) as f32
    };
    let e_trained = error(&trained);
    dev.seed(4);
    let e_random = error(&meta.config.init(&dev));
    eprintln!("TGM future position error: trained {e_trained:.3} m, random {e_random:.3} m");
    // Measured with the shipped weights: trained 0.20 m, random 1.6–2.2 m
    // (the v2 TGM, endpoint G); the v3 TGM with its command G for the steering
    // skills 0.13 m, random 1.61 m (given endpoint G, which it was not trained
    // on for those skills, 0.41 m against 1.29 m).
    assert!(
        e_trained < 0.3 * e_random,
        "trained {e_trained} vs random {e_random}"
    );
}

struct Keep(Option<(Vec<u8>, Vec<u8>, Progress)>);
impl TrainObserver for Keep {
    fn log(&mut self, _: &LogPoint, _: usize) {}
    fn checkpoint(&mut self, m: &[u8], e: &[u8], p: &Progress) {
        self.0 = Some((m.to_vec(), e.to_vec(), p.clone()));
    }
}

#[test]
fn training_resumes_from_a_checkpoint() {
    let ds = tiny_dataset();
    let mut o = schedule(20);
    o.epoch_steps = 10;
    let cfg = TgmTrainConfig {
        model: small_tgm(),
        optim: o.clone(),
    };
    // A run stopped after its first epoch…
    let mut first = Keep(None);
    let short = TgmTrainConfig {
        optim: OptimSchedule {
            steps: 10,
            ..o.clone()
        },
        ..cfg.clone()
    };
    train_tgm(ds, &short, &Device::flex(), None, &mut first, String::new()).unwrap();
    let (m, e, p) = first.0.expect("a checkpoint after the first epoch");
    assert_eq!(p.step, 10);
    // …continues from step 10 to 20 with the saved weights and EMA.
    let mut second = Keep(None);
    let (_, progress) = train_tgm(
        ds,
        &cfg,
        &Device::flex(),
        Some(Resume {
            model: &m,
            ema: &e,
            progress: p,
        }),
        &mut second,
        String::new(),
    )
    .unwrap();
    assert_eq!(progress.step, 20);
    assert!(
        progress.history.iter().any(|h| h.step == 10)
            && progress.history.iter().any(|h| h.step == 20)
    );
    // A corrupt checkpoint is refused, not silently restarted.
    let bad = Resume {
        model: &m[..m.len() / 2],
        ema: &e,
        progress: Progress::default(),
    };
    assert!(train_tgm(
        ds,
        &cfg,
        &Device::flex(),
        Some(bad),
        &mut Keep(None),
        String::new()
    )
    .is_err());
}
