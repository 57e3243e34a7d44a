//! Training of both networks: AdamW, linear warm-up then cosine decay, EMA
//! weights that are saved and used, a fixed held-out set evaluated every
//! epoch, checkpoints and resume.

use crate::batch::{make_batch_with_goal, HostBatch, WindowIndex};
use crate::losses::{mdm_loss, norm_tensors, tgm_loss, MdmLossWeights};
use crate::tokens::{one_hot, tensor2, tensor3};
use crate::weights::{
    assign, load_parameters, parameters, read, save, ModelKind, Precision, WeightsMeta,
};
use crate::{Mdm, MdmCondition, MdmConfig, Schedule, Tgm, TgmConfig, TgmInput};
use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};
use smg_core::frame::NET_FRAME_DIM;
use smg_core::trajectory::TRAJ_DIM;
use smg_core::{Rng, Skeleton, Skill, FUTURE_FRAMES, PAST_FRAMES};
use smg_data::dataset::{Dataset, Split};
use std::collections::HashMap;
use std::time::Instant;

/// Optimisation settings shared by both models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimSchedule {
    /// Optimiser steps.
    pub steps: usize,
    /// Windows per step.
    pub batch_size: usize,
    /// Peak learning rate.
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f32,
    /// Linear warm-up steps.
    pub warmup: usize,
    /// EMA decay per step.
    pub ema_decay: f32,
    /// Steps per "epoch": held-out loss and a checkpoint after each.
    pub epoch_steps: usize,
    /// Held-out windows evaluated each epoch.
    pub eval_windows: usize,
    /// Frames between window starts.
    pub stride: usize,
    /// Seed of batches, noise and initialisation.
    pub seed: u64,
    /// Gradient-norm clip.
    pub grad_clip: f32,
    /// Training windows of event clips (shots, celebrations) begin their
    /// future at most this many frames before the event's onset
    /// (`smg_data::events`), so that the label means "now"; `None` keeps
    /// every window. The held-out windows are never filtered.
    #[serde(default)]
    pub event_lead_frames: Option<usize>,
    /// Repeat the training windows at an event's onset
    /// ([`crate::batch::WindowIndex::oversample_onsets`]); `None` keeps
    /// every window once. The held-out windows are never repeated.
    #[serde(default)]
    pub onset_oversample: Option<crate::batch::OnsetOversample>,
    /// Repeat the training windows of one skill
    /// ([`crate::batch::WindowIndex::oversample_skill`]); `None` keeps every
    /// window once. The held-out windows are never repeated.
    #[serde(default)]
    pub skill_oversample: Option<crate::batch::SkillOversample>,
    /// The target point G the trajectory model is given (the motion model
    /// has none). Default the official code's, the window's last sample.
    #[serde(default)]
    pub goal: crate::batch::GoalPoint,
}

/// Training configuration of the trajectory model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TgmTrainConfig {
    /// Network.
    pub model: TgmConfig,
    /// Optimisation.
    pub optim: OptimSchedule,
}

/// Training configuration of the motion model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MdmTrainConfig {
    /// Network.
    pub model: MdmConfig,
    /// Optimisation.
    pub optim: OptimSchedule,
    /// Loss weights.
    pub loss: MdmLossWeights,
}

/// One logged point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LogPoint {
    /// Step (1-based).
    pub step: usize,
    /// Training loss (mean since the previous point).
    pub train: f32,
    /// Held-out loss, at epoch ends.
    pub held_out: Option<f32>,
    /// Learning rate.
    pub lr: f64,
    /// Windows per second.
    pub samples_per_s: f32,
    /// Named loss terms at this step.
    pub terms: Vec<(String, f32)>,
}

/// The state written beside a checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Steps done.
    pub step: usize,
    /// Log so far.
    pub history: Vec<LogPoint>,
    /// Wall seconds so far.
    pub wall_s: f64,
}

/// What a caller sees during training.
pub trait TrainObserver {
    /// Every few steps (and at epoch ends, with the held-out loss).
    fn log(&mut self, point: &LogPoint, total_steps: usize);
    /// After each epoch: the current (f32) and EMA weights, and the progress.
    fn checkpoint(&mut self, model_f32: &[u8], ema: &[u8], progress: &Progress);
    /// After each epoch's checkpoint: the optimizer's moments (CPU trainer).
    fn optimizer_state(&mut self, _bytes: &[u8]) {}
}

pub(crate) fn lr_at(o: &OptimSchedule, step: usize) -> f64 {
    if step < o.warmup {
        return o.lr * (step + 1) as f64 / o.warmup as f64;
    }
    let u = (step - o.warmup) as f64 / (o.steps.saturating_sub(o.warmup)).max(1) as f64;
    o.lr * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * u.min(1.0)).cos()))
}

/// Exponential moving average of parameters, kept on the host.
pub struct Ema {
    decay: f32,
    params: HashMap<String, (Vec<usize>, Vec<f32>)>,
}

impl Ema {
    /// Starts from a module's parameters.
    pub fn new<M: Module>(module: &M, decay: f32) -> Self {
        Ema {
            decay,
            params: parameters(module)
                .into_iter()
                .map(|(p, s, d)| (p, (s, d)))
                .collect(),
        }
    }
    /// Folds in the module's current parameters as `every` steps' worth of decay.
    pub fn update<M: Module>(&mut self, module: &M, every: usize) {
        let d = self.decay.powi(every as i32);
        for (p, _, data) in parameters(module) {
            if let Some((_, e)) = self.params.get_mut(&p) {
                for (a, b) in e.iter_mut().zip(&data) {
                    *a = d * *a + (1.0 - d) * b;
                }
            }
        }
    }
    /// The EMA parameters applied to a module.
    pub fn apply<M: Module>(&self, module: M, device: &Device) -> M {
        assign(module.clone(), self.params.clone(), device).unwrap_or(module)
    }
}

fn skills_tensor(skill: &[usize], device: &Device) -> Tensor<2> {
    tensor2(
        one_hot(skill, Skill::COUNT),
        skill.len(),
        Skill::COUNT,
        device,
    )
}

fn gaussian(rng: &mut Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.normal()).collect()
}

/// One TGM loss on a host batch (noise from `rng`).
pub fn tgm_batch_loss(
    model: &Tgm,
    b: &HostBatch,
    rng: &mut Rng,
    device: &Device,
) -> (Tensor<1>, Vec<(&'static str, Tensor<1>)>) {
    let noise = tensor3(
        gaussian(rng, b.size * FUTURE_FRAMES * TRAJ_DIM),
        b.size,
        FUTURE_FRAMES,
        TRAJ_DIM,
        device,
    );
    let pred = model.forward(TgmInput {
        skill: skills_tensor(&b.skill, device),
        past: tensor3(b.past_traj.clone(), b.size, PAST_FRAMES, TRAJ_DIM, device),
        goal: tensor2(b.goal.clone(), b.size, TRAJ_DIM, device),
        noise,
    });
    let target = tensor3(
        b.future_traj.clone(),
        b.size,
        FUTURE_FRAMES,
        TRAJ_DIM,
        device,
    );
    let (total, recon, vel) = tgm_loss(pred, target);
    (total, vec![("recon", recon), ("vel", vel)])
}

/// The past motion a batch shows the model: the dropped windows' zeroed
/// (normalised zeros: what the model sees when the past is dropped) and, in
/// training with `past_noise` > 0, Gaussian noise of a per-window standard
/// deviation drawn uniformly from [0, `past_noise`] on the others (the model
/// learns not to trust a past that is its own imperfect output).
pub fn past_seen(b: &HostBatch, drop_past: &[bool], past_noise: f32, rng: &mut Rng) -> Vec<f32> {
    let mut past = b.past_motion.clone();
    let w = PAST_FRAMES * NET_FRAME_DIM;
    for (window, dropped) in past.chunks_exact_mut(w).zip(drop_past) {
        if *dropped {
            window.iter_mut().for_each(|x| *x = 0.0);
        } else if past_noise > 0.0 {
            let std = past_noise * rng.uniform();
            window.iter_mut().for_each(|x| *x += std * rng.normal());
        }
    }
    past
}

/// The conditions of a host batch with the skills and the past motion the
/// model sees ([`MdmNoising::skill`], [`past_seen`]).
pub fn mdm_condition(
    b: &HostBatch,
    skill: &[usize],
    past: Vec<f32>,
    device: &Device,
) -> MdmCondition {
    MdmCondition {
        skill: skills_tensor(skill, device),
        trajectory: tensor3(
            b.future_traj.clone(),
            b.size,
            FUTURE_FRAMES,
            TRAJ_DIM,
            device,
        ),
        past: tensor3(past, b.size, PAST_FRAMES, NET_FRAME_DIM, device),
    }
}

/// The noised inputs of one MDM batch.
pub struct MdmNoising {
    /// Diffusion step per window.
    pub steps: Vec<usize>,
    /// `x_t` by q(x_t | x_0), `[b, 45, 168]`.
    pub x_t: Vec<f32>,
    /// Whether each window's past motion is dropped.
    pub drop_past: Vec<bool>,
    /// The past motion the model sees ([`past_seen`]), `[b, 10, 168]`.
    pub past: Vec<f32>,
    /// The skill the model sees per window: the batch's, or
    /// [`NULL_SKILL`] (no skill token input) where it is dropped.
    pub skill: Vec<usize>,
}

/// The skill index of "no skill": its one-hot is all zeros, so the skill
/// token is the embedding's bias alone (what classifier-free guidance
/// contrasts the skill with).
pub const NULL_SKILL: usize = Skill::COUNT;

/// Draws t (uniform, or `fixed_t + i` for held-out batches), the noise and
/// the past-motion dropout (none when `train` is false) of a batch, in the
/// order both trainers use.
pub fn mdm_noising(
    cfg: &MdmTrainConfig,
    schedule: &Schedule,
    b: &HostBatch,
    rng: &mut Rng,
    train: bool,
    fixed_t: Option<usize>,
) -> MdmNoising {
    let n = b.size;
    let per = FUTURE_FRAMES * NET_FRAME_DIM;
    let steps: Vec<usize> = (0..n)
        .map(|i| {
            fixed_t
                .map(|t| (t + i) % schedule.steps)
                .unwrap_or_else(|| rng.below(schedule.steps))
        })
        .collect();
    let noise = gaussian(rng, n * per);
    let mut x_t = vec![0.0f32; n * per];
    for i in 0..n {
        let (a, s) = (
            schedule.sqrt_alphas_cumprod[steps[i]] as f32,
            schedule.sqrt_one_minus_alphas_cumprod[steps[i]] as f32,
        );
        for k in i * per..(i + 1) * per {
            x_t[k] = a * b.future_motion[k] + s * noise[k];
        }
    }
    let drop_past: Vec<bool> = (0..n)
        .map(|_| train && rng.chance(cfg.model.past_dropout))
        .collect();
    let past_noise = if train { cfg.model.past_noise } else { 0.0 };
    let past = past_seen(b, &drop_past, past_noise, rng);
    let skill_dropout = if train { cfg.model.skill_dropout } else { 0.0 };
    let skill = b
        .skill
        .iter()
        .map(|&s| {
            if skill_dropout > 0.0 && rng.chance(skill_dropout) {
                NULL_SKILL
            } else {
                s
            }
        })
        .collect();
    MdmNoising {
        steps,
        x_t,
        drop_past,
        past,
        skill,
    }
}

/// One MDM loss on a host batch: t uniform, x_t by q(x_t | x_0), past dropped
/// with the configured probability (none when `train` is false).
#[allow(clippy::too_many_arguments)]
pub fn mdm_batch_loss(
    model: &Mdm,
    cfg: &MdmTrainConfig,
    schedule: &Schedule,
    norm: &(Tensor<3>, Tensor<3>),
    skeleton: &Skeleton,
    b: &HostBatch,
    rng: &mut Rng,
    train: bool,
    fixed_t: Option<usize>,
    device: &Device,
) -> (Tensor<1>, Vec<(&'static str, Tensor<1>)>) {
    let n = b.size;
    let MdmNoising {
        steps: ts,
        x_t,
        past,
        skill,
        ..
    } = mdm_noising(cfg, schedule, b, rng, train, fixed_t);
    let cond = mdm_condition(b, &skill, past, device);
    let time = model.time_features(&ts, device);
    let pred = model.forward(
        tensor3(x_t, n, FUTURE_FRAMES, NET_FRAME_DIM, device),
        time,
        &cond,
    );
    let target = tensor3(
        b.future_motion.clone(),
        n,
        FUTURE_FRAMES,
        NET_FRAME_DIM,
        device,
    );
    let contacts = tensor3(b.contacts.clone(), n, FUTURE_FRAMES, 6, device);
    mdm_loss(pred, target, contacts, norm, skeleton, &cfg.loss, device)
}

pub(crate) fn scalar(t: Tensor<1>) -> f32 {
    t.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN)
}

/// Errors of training.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The dataset has no training or held-out windows.
    #[error("the dataset has no {0} windows of 55 frames")]
    NoWindows(&'static str),
    /// A checkpoint could not be used.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] crate::weights::WeightsError),
    /// The loss became NaN.
    #[error("the training loss became non-finite at step {0}")]
    Diverged(usize),
    /// A training option this trainer does not have.
    #[error("{0}")]
    Unsupported(&'static str),
}

/// A resumable starting point: f32 model weights, EMA weights and progress.
pub struct Resume<'a> {
    /// Current weights (F32 file).
    pub model: &'a [u8],
    /// EMA weights (F32 file).
    pub ema: &'a [u8],
    /// Progress.
    pub progress: Progress,
}

macro_rules! training_loop {
    ($model:ident, $ds:ident, $opt:expr, $device:ident, $observer:ident, $progress:ident, $ema:ident, $kind:expr, $meta:expr, $loss:expr, $eval:expr, $fresh:expr) => {{
        let o: &OptimSchedule = $opt;
        let ad = $device.clone().autodiff();
        let train_idx = WindowIndex::training($ds, o);
        let test_idx = WindowIndex::new($ds, Split::Test, o.stride.max(5));
        if train_idx.is_empty() {
            return Err(TrainError::NoWindows("training"));
        }
        let eval_windows = if test_idx.is_empty() {
            train_idx.spread(o.eval_windows)
        } else {
            test_idx.spread(o.eval_windows)
        };
        let eval_batch = make_batch_with_goal($ds, &eval_windows, o.goal);
        let mut optim = AdamWConfig::new()
            .with_weight_decay(o.weight_decay)
            .with_grad_clipping(Some(GradientClippingConfig::Norm(o.grad_clip)))
            .init();
        let start = Instant::now();
        let wall0 = $progress.wall_s;
        let mut last_log = Instant::now();
        let (mut acc, mut acc_n, mut samples) = (0.0f64, 0usize, 0usize);
        let ema_every = 5;
        while $progress.step < o.steps {
            let step = $progress.step;
            let mut rng = Rng::derive(o.seed, step as u64 + 1);
            let windows = train_idx.sample(&mut rng, o.batch_size);
            let batch = make_batch_with_goal($ds, &windows, o.goal);
            let (loss, terms) = $loss(&$model, &batch, &mut rng, &ad, true);
            let lr = lr_at(o, step);
            let log_now = (step + 1) % 10 == 0 || step + 1 == o.steps;
            let term_values: Vec<(String, f32)> = if log_now {
                terms
                    .into_iter()
                    .map(|(n, t)| (n.to_string(), scalar(t)))
                    .collect()
            } else {
                Vec::new()
            };
            let lv = scalar(loss.clone());
            if !lv.is_finite() {
                return Err(TrainError::Diverged(step + 1));
            }
            let grads = GradientsParams::from_grads(loss.backward(), &$model);
            $model = optim.step(lr, $model, grads);
            $progress.step += 1;
            acc += lv as f64;
            acc_n += 1;
            samples += batch.size;
            if $progress.step % ema_every == 0 {
                $ema.update(&$model, ema_every);
            }
            let epoch_end = $progress.step % o.epoch_steps == 0 || $progress.step == o.steps;
            if log_now || epoch_end {
                let mut point = LogPoint {
                    step: $progress.step,
                    train: (acc / acc_n.max(1) as f64) as f32,
                    held_out: None,
                    lr,
                    samples_per_s: samples as f32 / last_log.elapsed().as_secs_f32().max(1e-6),
                    terms: term_values,
                };
                if epoch_end {
                    let valid = $model.valid();
                    let mut erng = Rng::derive(o.seed ^ 0xE7A1, 0);
                    point.held_out = Some($eval(&valid, &eval_batch, &mut erng, &ad));
                }
                $progress.wall_s = wall0 + start.elapsed().as_secs_f64();
                $progress.history.push(point.clone());
                $observer.log(&point, o.steps);
                acc = 0.0;
                acc_n = 0;
                samples = 0;
                last_log = Instant::now();
                if epoch_end {
                    let valid = $model.valid();
                    let cur = save(&valid, $kind, $meta, Precision::F32)?;
                    let ema_model = $ema.apply($fresh, $device);
                    let e = save(&ema_model, $kind, $meta, Precision::F32)?;
                    $observer.checkpoint(&cur, &e, &$progress);
                }
            }
        }
        let ema_model = $ema.apply($fresh, $device);
        Ok((ema_model, $progress))
    }};
}

/// The model, EMA and progress to start from: fresh, or a checkpoint's
/// (weights and EMA checked against `fresh`'s parameters and `kind`).
pub(crate) fn start<M: Module + burn::module::ModuleDisplay, C: serde::de::DeserializeOwned>(
    fresh: M,
    kind: ModelKind,
    resume: Option<Resume>,
    decay: f32,
) -> Result<(M, Ema, Progress), TrainError> {
    match resume {
        Some(r) => {
            let load = |bytes, fresh| load_parameters(fresh, &mut read::<C>(bytes, kind, None)?.1);
            let ema = Ema::new(&load(r.ema, fresh.clone())?, decay);
            Ok((load(r.model, fresh)?, ema, r.progress))
        }
        None => {
            let ema = Ema::new(&fresh, decay);
            Ok((fresh, ema, Progress::default()))
        }
    }
}

/// Trains the trajectory model; returns its EMA weights and the progress.
pub fn train_tgm(
    ds: &Dataset,
    cfg: &TgmTrainConfig,
    device: &Device,
    resume: Option<Resume>,
    observer: &mut dyn TrainObserver,
    provenance: String,
) -> Result<(Tgm, Progress), TrainError> {
    let ad = device.clone().autodiff();
    ad.seed(cfg.optim.seed);
    let meta = WeightsMeta {
        config: cfg.model.clone(),
        motion_norm: ds.norm.motion.clone(),
        traj_norm: ds.norm.trajectory.clone(),
        provenance,
    };
    let (mut model, mut ema, mut progress) = start::<_, TgmConfig>(
        cfg.model.init(&ad),
        ModelKind::Tgm,
        resume,
        cfg.optim.ema_decay,
    )?;
    let loss = |m: &Tgm, b: &HostBatch, rng: &mut Rng, dev: &Device, _train: bool| {
        tgm_batch_loss(m, b, rng, dev)
    };
    let eval = |m: &Tgm, b: &HostBatch, rng: &mut Rng, dev: &Device| {
        scalar(tgm_batch_loss(m, b, rng, dev).0)
    };
    training_loop!(
        model,
        ds,
        &cfg.optim,
        device,
        observer,
        progress,
        ema,
        ModelKind::Tgm,
        &meta,
        loss,
        eval,
        cfg.model.init(device)
    )
}

/// Trains the motion diffusion model; returns its EMA weights and the progress.
pub fn train_mdm(
    ds: &Dataset,
    cfg: &MdmTrainConfig,
    device: &Device,
    resume: Option<Resume>,
    observer: &mut dyn TrainObserver,
    provenance: String,
) -> Result<(Mdm, Progress), TrainError> {
    if cfg.model.own_past > 0.0 {
        return Err(TrainError::Unsupported(
            "own_past (scheduled sampling) runs on the CPU trainer only (--trainer cpu)",
        ));
    }
    let ad = device.clone().autodiff();
    ad.seed(cfg.optim.seed);
    let schedule = Schedule::cosine(cfg.model.steps)
        .map_err(|e| TrainError::Checkpoint(crate::weights::WeightsError::Config(e.to_string())))?;
    let skeleton = Skeleton::reference();
    let norm_ad = norm_tensors(&ds.norm.motion, NET_FRAME_DIM, &ad);
    let meta = WeightsMeta {
        config: cfg.model.clone(),
        motion_norm: ds.norm.motion.clone(),
        traj_norm: ds.norm.trajectory.clone(),
        provenance,
    };
    let (mut model, mut ema, mut progress) = start::<_, MdmConfig>(
        cfg.model.init(&ad),
        ModelKind::Mdm,
        resume,
        cfg.optim.ema_decay,
    )?;
    let loss = |m: &Mdm, b: &HostBatch, rng: &mut Rng, dev: &Device, train: bool| {
        mdm_batch_loss(
            m, cfg, &schedule, &norm_ad, &skeleton, b, rng, train, None, dev,
        )
    };
    let eval = |m: &Mdm, b: &HostBatch, rng: &mut Rng, dev: &Device| {
        scalar(
            mdm_batch_loss(
                m,
                cfg,
                &schedule,
                &norm_ad,
                &skeleton,
                b,
                rng,
                false,
                Some(0),
                dev,
            )
            .0,
        )
    };
    training_loop!(
        model,
        ds,
        &cfg.optim,
        device,
        observer,
        progress,
        ema,
        ModelKind::Mdm,
        &meta,
        loss,
        eval,
        cfg.model.init(device)
    )
}

#[cfg(test)]
mod past_tests {
    use super::*;

    fn batch(n: usize) -> HostBatch {
        let w = PAST_FRAMES * NET_FRAME_DIM;
        HostBatch {
            size: n,
            skill: vec![0; n],
            past_traj: Vec::new(),
            future_traj: Vec::new(),
            goal: Vec::new(),
            past_motion: (0..n * w).map(|i| (i % 7) as f32 * 0.1).collect(),
            future_motion: Vec::new(),
            contacts: Vec::new(),
            windows: vec![(0, 0); n],
        }
    }

    #[test]
    fn the_past_is_zeroed_where_dropped_and_noised_within_the_bound_elsewhere() {
        let b = batch(3);
        let w = PAST_FRAMES * NET_FRAME_DIM;
        let mut rng = Rng::new(1);
        let clean = past_seen(&b, &[false, true, false], 0.0, &mut rng);
        assert_eq!(&clean[..w], &b.past_motion[..w]);
        assert!(clean[w..2 * w].iter().all(|x| *x == 0.0));
        assert_eq!(
            rng.next_u32(),
            Rng::new(1).next_u32(),
            "no draws without noise"
        );

        let noisy = past_seen(&b, &[false, true, false], 0.5, &mut Rng::new(2));
        assert!(noisy[w..2 * w].iter().all(|x| *x == 0.0));
        for window in [0, 2] {
            let d: Vec<f32> = (window * w..(window + 1) * w)
                .map(|i| noisy[i] - b.past_motion[i])
                .collect();
            let std = (d.iter().map(|x| x * x).sum::<f32>() / w as f32).sqrt();
            assert!(std > 0.0 && std < 0.55, "window {window}: std {std}");
        }
    }
}
