//! Both networks trained on smg-packed's CPU trainer: the burn models are
//! converted to [`TokenNet`]s (and back, for checkpoints and weight files),
//! the network's forward and backward passes run on the packed kernels (AMX
//! bf16 products where the CPU has them), and only the loss and its
//! gradient with respect to the network output are computed in burn, so
//! the FK, velocity, contact and ball losses are burn's own.
//!
//! Same batches, noise, schedule, EMA, held-out loss, checkpoints and weight
//! files as [`crate::train`]; `tests/packed_training.rs` pins the gradients
//! to burn autodiff.

use crate::batch::{make_batch_with_goal, HostBatch, WindowIndex};
use crate::losses::{mdm_loss, norm_tensors, tgm_loss};
use crate::own_past::{with_own_past, OwnPast};
use crate::tokens::{one_hot, sinusoid, tensor3};
use crate::train::{
    lr_at, mdm_noising, scalar, start, LogPoint, MdmNoising, MdmTrainConfig, OptimSchedule,
    Progress, Resume, TgmTrainConfig, TrainError, TrainObserver,
};
use crate::weights::{
    assign, save, ModelKind, Precision as FilePrecision, WeightsError, WeightsMeta,
};
use crate::{Mdm, MdmConfig, Schedule, Tgm, TgmConfig};
use burn::module::{ModuleMapper, Param};
use burn::tensor::{DType, Device, Tensor, TensorData};
use smg_core::frame::NET_FRAME_DIM;
use smg_core::trajectory::TRAJ_DIM;
use smg_core::{Rng, Skeleton, Skill, FUTURE_FRAMES};
use smg_data::dataset::{Dataset, Split};
use smg_packed::train::{
    ema_update, AdamW, AdamWSettings, Dense, Embed, Group, Layer, Precision, TokenNet,
};
use smg_packed::{EncoderWeights, LinearWeights, PackedError};
use std::collections::HashMap;
use std::time::Instant;

fn dense(name: &str, l: LinearWeights) -> Result<Dense, PackedError> {
    let bias = l
        .bias
        .ok_or_else(|| PackedError::Shape(format!("{name} has no bias")))?;
    Ok(Dense {
        d_in: l.d_in,
        d_out: l.d_out,
        weight: l.weight,
        bias,
    })
}

fn layers(e: EncoderWeights) -> Result<Vec<Layer>, PackedError> {
    e.layers
        .into_iter()
        .enumerate()
        .map(|(i, l)| {
            Ok(Layer {
                query: dense(&format!("layer {i} query"), l.query)?,
                key: dense(&format!("layer {i} key"), l.key)?,
                value: dense(&format!("layer {i} value"), l.value)?,
                output: dense(&format!("layer {i} output"), l.output)?,
                ff_inner: dense(&format!("layer {i} ff_inner"), l.ff_inner)?,
                ff_outer: dense(&format!("layer {i} ff_outer"), l.ff_outer)?,
                norm_1_gamma: l.norm_1.gamma,
                norm_1_beta: l.norm_1.beta,
                norm_2_gamma: l.norm_2.gamma,
                norm_2_beta: l.norm_2.beta,
            })
        })
        .collect()
}

fn linear_group(name: &str, tokens: usize, l: LinearWeights) -> Result<Group, PackedError> {
    Ok(Group {
        tokens,
        embed: Embed::Linear(dense(name, l)?),
    })
}

impl Mdm {
    /// The network as a trainable [`TokenNet`]; token groups: timestep
    /// (MLP), skill, trajectory, past motion, noisy motion.
    pub fn token_net(&self, dropout: f64) -> Result<TokenNet, PackedError> {
        let w = self.packed_weights()?;
        let (heads, eps) = (w.encoder.heads, w.encoder.eps);
        Ok(TokenNet {
            groups: vec![
                Group {
                    tokens: 1,
                    embed: Embed::Mlp(dense("time_in", w.time_in)?, dense("time_out", w.time_out)?),
                },
                linear_group("skill", 1, w.skill)?,
                linear_group("trajectory", w.future_frames, w.trajectory)?,
                linear_group("past", w.past_frames, w.past)?,
                linear_group("noisy", w.future_frames, w.noisy)?,
            ],
            positions: w.positions,
            layers: layers(w.encoder)?,
            out: dense("out", w.out)?,
            out_tokens: w.future_frames,
            heads,
            eps,
            dropout: dropout as f32,
        })
    }

    /// This model with the parameters of `net` (from [`Mdm::token_net`]).
    pub fn with_token_net(self, net: &TokenNet, device: &Device) -> Result<Mdm, WeightsError> {
        let names = ["time_in", "skill", "trajectory", "past", "noisy"];
        assign(self, named_tensors(net, &names, Some("time_out")), device)
    }
}

impl Tgm {
    /// The network as a trainable [`TokenNet`]; token groups: skill, past
    /// trajectory, target point, noise.
    pub fn token_net(&self, dropout: f64) -> Result<TokenNet, PackedError> {
        let w = self.packed_weights()?;
        let (heads, eps) = (w.encoder.heads, w.encoder.eps);
        Ok(TokenNet {
            groups: vec![
                linear_group("skill", 1, w.skill)?,
                linear_group("past", w.past_frames, w.past)?,
                linear_group("goal", 1, w.goal)?,
                linear_group("noise", w.future_frames, w.noise)?,
            ],
            positions: w.positions,
            layers: layers(w.encoder)?,
            out: dense("out", w.out)?,
            out_tokens: w.future_frames,
            heads,
            eps,
            dropout: dropout as f32,
        })
    }

    /// This model with the parameters of `net` (from [`Tgm::token_net`]).
    pub fn with_token_net(self, net: &TokenNet, device: &Device) -> Result<Tgm, WeightsError> {
        assign(
            self,
            named_tensors(net, &["skill", "past", "goal", "noise"], None),
            device,
        )
    }
}

/// burn's parameter paths for a token net whose groups are named `groups`
/// (an MLP group's second layer is `mlp_second`).
fn named_tensors(
    net: &TokenNet,
    groups: &[&str],
    mlp_second: Option<&str>,
) -> HashMap<String, (Vec<usize>, Vec<f32>)> {
    let mut out = HashMap::new();
    let mut put = |name: String, l: &Dense| {
        out.insert(
            format!("{name}.weight"),
            (vec![l.d_in, l.d_out], l.weight.clone()),
        );
        out.insert(format!("{name}.bias"), (vec![l.d_out], l.bias.clone()));
    };
    for (g, name) in net.groups.iter().zip(groups) {
        match &g.embed {
            Embed::Linear(l) => put(name.to_string(), l),
            Embed::Mlp(a, b) => {
                put(name.to_string(), a);
                put(mlp_second.unwrap_or("second").to_string(), b);
            }
        }
    }
    for (i, l) in net.layers.iter().enumerate() {
        let p = format!("encoder.layers.{i}");
        for (n, d) in [
            ("mha.query", &l.query),
            ("mha.key", &l.key),
            ("mha.value", &l.value),
            ("mha.output", &l.output),
            ("pwff.linear_inner", &l.ff_inner),
            ("pwff.linear_outer", &l.ff_outer),
        ] {
            put(format!("{p}.{n}"), d);
        }
    }
    put("out".into(), &net.out);
    for (i, l) in net.layers.iter().enumerate() {
        let p = format!("encoder.layers.{i}");
        let d = l.norm_1_gamma.len();
        for (n, v) in [
            ("norm_1.gamma", &l.norm_1_gamma),
            ("norm_1.beta", &l.norm_1_beta),
            ("norm_2.gamma", &l.norm_2_gamma),
            ("norm_2.beta", &l.norm_2_beta),
        ] {
            out.insert(format!("{p}.{n}"), (vec![d], v.clone()));
        }
    }
    out
}

/// Replaces each parameter of an autodiff module by its gradient (zeros
/// where it has none), on `device`: the gradients in the module's shape.
pub struct GradientsAsParams<'a> {
    /// The gradients of a backward pass.
    pub grads: &'a burn::tensor::Gradients,
    /// Device of the result (without autodiff).
    pub device: &'a Device,
}

impl ModuleMapper for GradientsAsParams<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let value = param.val();
        let shape = value.dims();
        let data = match value.grad(self.grads) {
            Some(g) => g.into_data().convert::<f32>(),
            None => TensorData::new(vec![0.0f32; shape.iter().product()], shape.to_vec()),
        };
        let t = Tensor::<D>::from_data(data, (self.device, DType::F32));
        let id = param.id;
        param.transform_for_load(t, id)
    }
}

/// What one step of the CPU trainer computes.
struct StepOut {
    loss: f32,
    terms: Vec<(String, f32)>,
    grads: Option<TokenNet>,
}

fn packed_err(e: PackedError) -> TrainError {
    TrainError::Checkpoint(WeightsError::Config(e.to_string()))
}

/// The loss and its gradient with respect to the network output, in burn.
fn output_gradient(
    pred: Vec<f32>,
    dims: [usize; 3],
    ad: &Device,
    loss: impl FnOnce(Tensor<3>) -> (Tensor<1>, Vec<(&'static str, Tensor<1>)>),
    log_terms: bool,
) -> (f32, Vec<(String, f32)>, Vec<f32>) {
    let leaf = Tensor::<3>::from_data(TensorData::new(pred, dims), ad).require_grad();
    let (total, terms) = loss(leaf.clone());
    let terms = if log_terms {
        terms
            .into_iter()
            .map(|(n, t)| (n.to_string(), scalar(t)))
            .collect()
    } else {
        Vec::new()
    };
    let value = scalar(total.clone());
    let grads = total.backward();
    let g = leaf
        .grad(&grads)
        .and_then(|g| g.into_data().convert::<f32>().try_to_vec::<f32>().ok())
        .unwrap_or_default();
    (value, terms, g)
}

/// The MDM's inputs for the token net, in group order.
fn mdm_inputs(b: &HostBatch, noising: &MdmNoising, d: usize) -> Vec<Vec<f32>> {
    let time: Vec<f32> = noising
        .steps
        .iter()
        .flat_map(|t| sinusoid(*t as f32, d))
        .collect();
    vec![
        time,
        one_hot(&noising.skill, Skill::COUNT),
        b.future_traj.clone(),
        noising.past.clone(),
        noising.x_t.clone(),
    ]
}

/// The MDM's loss and parameter gradients on one batch.
#[allow(clippy::too_many_arguments)]
fn mdm_step(
    net: &TokenNet,
    cfg: &MdmTrainConfig,
    own_past_from: Option<&Dataset>,
    schedule: &Schedule,
    norm: &(Tensor<3>, Tensor<3>),
    skeleton: &Skeleton,
    b: &HostBatch,
    rng: &mut Rng,
    train: bool,
    fixed_t: Option<usize>,
    precision: Precision,
    seed: u64,
    log_terms: bool,
    ad: &Device,
) -> Result<StepOut, TrainError> {
    let own;
    let b = if let (true, Some(ds)) = (train && cfg.model.own_past > 0.0, own_past_from) {
        let options = OwnPast {
            share: cfg.model.own_past,
            steps: cfg.model.own_past_steps,
        };
        own = with_own_past(net, schedule, ds, b, options, precision, rng).map_err(packed_err)?;
        &own
    } else {
        b
    };
    let noising = mdm_noising(cfg, schedule, b, rng, train, fixed_t);
    let inputs = mdm_inputs(b, &noising, net.d_model());
    let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
    let (pred, tape) = net
        .forward(precision, &refs, b.size, train, seed)
        .map_err(packed_err)?;
    let n = b.size;
    let target = tensor3(b.future_motion.clone(), n, FUTURE_FRAMES, NET_FRAME_DIM, ad);
    let contacts = tensor3(b.contacts.clone(), n, FUTURE_FRAMES, 6, ad);
    let (loss, terms, d_out) = output_gradient(
        pred,
        [n, FUTURE_FRAMES, NET_FRAME_DIM],
        ad,
        |p| mdm_loss(p, target, contacts, norm, skeleton, &cfg.loss, ad),
        log_terms,
    );
    let grads = if train {
        Some(net.backward(&tape, &d_out).map_err(packed_err)?)
    } else {
        None
    };
    Ok(StepOut { loss, terms, grads })
}

/// The TGM's loss and parameter gradients on one batch.
fn tgm_step(
    net: &TokenNet,
    b: &HostBatch,
    rng: &mut Rng,
    train: bool,
    precision: Precision,
    seed: u64,
    log_terms: bool,
    ad: &Device,
) -> Result<StepOut, TrainError> {
    let n = b.size;
    let noise: Vec<f32> = (0..n * FUTURE_FRAMES * TRAJ_DIM)
        .map(|_| rng.normal())
        .collect();
    let inputs = [
        one_hot(&b.skill, Skill::COUNT),
        b.past_traj.clone(),
        b.goal.clone(),
        noise,
    ];
    let refs: Vec<&[f32]> = inputs.iter().map(|v| v.as_slice()).collect();
    let (pred, tape) = net
        .forward(precision, &refs, n, train, seed)
        .map_err(packed_err)?;
    let target = tensor3(b.future_traj.clone(), n, FUTURE_FRAMES, TRAJ_DIM, ad);
    let (loss, terms, d_out) = output_gradient(
        pred,
        [n, FUTURE_FRAMES, TRAJ_DIM],
        ad,
        |p| {
            let (total, recon, vel) = tgm_loss(p, target);
            (total, vec![("recon", recon), ("vel", vel)])
        },
        log_terms,
    );
    let grads = if train {
        Some(net.backward(&tape, &d_out).map_err(packed_err)?)
    } else {
        None
    };
    Ok(StepOut { loss, terms, grads })
}

/// The optimizer state as a safetensors file (moments `m1.{i}`, `m2.{i}`
/// in [`TokenNet::params`] order; the step count in the metadata).
pub fn optimizer_bytes(opt: &AdamW) -> Vec<u8> {
    let mut tensors: Vec<(String, Vec<u8>, usize)> = Vec::new();
    for (i, (m, v)) in opt.moment_1.iter().zip(&opt.moment_2).enumerate() {
        for (name, t) in [("m1", m), ("m2", v)] {
            tensors.push((
                format!("{name}.{i}"),
                t.iter().flat_map(|x| x.to_le_bytes()).collect(),
                t.len(),
            ));
        }
    }
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .filter_map(|(n, b, len)| {
            safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![*len], b)
                .ok()
                .map(|v| (n.clone(), v))
        })
        .collect();
    let meta: HashMap<String, String> = [("time".to_string(), opt.time.to_string())].into();
    safetensors::serialize(views, Some(meta)).unwrap_or_default()
}

/// Reads [`optimizer_bytes`] back into `opt` (whose shapes it must match).
pub fn load_optimizer(opt: &mut AdamW, bytes: &[u8]) -> Result<(), WeightsError> {
    let (_, meta) = safetensors::SafeTensors::read_metadata(bytes)
        .map_err(|e| WeightsError::Config(format!("optimizer state: {e}")))?;
    let st = safetensors::SafeTensors::deserialize(bytes)
        .map_err(|e| WeightsError::Config(format!("optimizer state: {e}")))?;
    let time = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get("time"))
        .and_then(|t| t.parse().ok())
        .ok_or_else(|| WeightsError::Config("optimizer state without a step count".into()))?;
    for i in 0..opt.moment_1.len() {
        for (name, target) in [("m1", &mut opt.moment_1[i]), ("m2", &mut opt.moment_2[i])] {
            let t = st
                .tensor(&format!("{name}.{i}"))
                .map_err(|e| WeightsError::Config(format!("optimizer state {name}.{i}: {e}")))?;
            if t.data().len() != target.len() * 4 {
                return Err(WeightsError::Config(format!(
                    "optimizer state {name}.{i}: wrong length"
                )));
            }
            for (v, c) in target.iter_mut().zip(t.data().chunks_exact(4)) {
                *v = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
            }
        }
    }
    opt.time = time;
    Ok(())
}

/// One step of a model: (net, batch, rng, train, dropout seed, log terms).
type StepFn<'a> =
    dyn Fn(&TokenNet, &HostBatch, &mut Rng, bool, u64, bool) -> Result<StepOut, TrainError> + 'a;

/// The CPU trainer's loop, shared by both models.
struct PackedLoop<'a> {
    o: &'a OptimSchedule,
    ds: &'a Dataset,
}

impl PackedLoop<'_> {
    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        net: &mut TokenNet,
        ema: &mut TokenNet,
        opt: &mut AdamW,
        progress: &mut Progress,
        observer: &mut dyn TrainObserver,
        step_fn: &StepFn<'_>,
        file_of: &dyn Fn(&TokenNet) -> Result<Vec<u8>, TrainError>,
    ) -> Result<(), TrainError> {
        let o = self.o;
        let train_idx = WindowIndex::training(self.ds, o);
        let test_idx = WindowIndex::new(self.ds, Split::Test, o.stride.max(5));
        if train_idx.is_empty() {
            return Err(TrainError::NoWindows("training"));
        }
        let eval_windows = if test_idx.is_empty() {
            train_idx.spread(o.eval_windows)
        } else {
            test_idx.spread(o.eval_windows)
        };
        let eval_batch = make_batch_with_goal(self.ds, &eval_windows, o.goal);
        let start = Instant::now();
        let wall0 = progress.wall_s;
        let mut last_log = Instant::now();
        let (mut acc, mut acc_n, mut samples) = (0.0f64, 0usize, 0usize);
        let ema_every = 5;
        while progress.step < o.steps {
            let step = progress.step;
            let mut rng = Rng::derive(o.seed, step as u64 + 1);
            let windows = train_idx.sample(&mut rng, o.batch_size);
            let batch = make_batch_with_goal(self.ds, &windows, o.goal);
            let log_now = (step + 1).is_multiple_of(10) || step + 1 == o.steps;
            let out = step_fn(
                net,
                &batch,
                &mut rng,
                true,
                o.seed.wrapping_mul(1_000_003) ^ step as u64,
                log_now,
            )?;
            if !out.loss.is_finite() {
                return Err(TrainError::Diverged(step + 1));
            }
            let lr = lr_at(o, step);
            let mut grads = out.grads.ok_or(TrainError::Diverged(step + 1))?;
            opt.step(lr, net.params_mut(), grads.params_mut());
            grads.recycle();
            progress.step += 1;
            acc += out.loss as f64;
            acc_n += 1;
            samples += batch.size;
            if progress.step.is_multiple_of(ema_every) {
                ema_update(ema.params_mut(), net.params(), o.ema_decay, ema_every);
            }
            let epoch_end = progress.step.is_multiple_of(o.epoch_steps) || progress.step == o.steps;
            if log_now || epoch_end {
                let mut point = LogPoint {
                    step: progress.step,
                    train: (acc / acc_n.max(1) as f64) as f32,
                    held_out: None,
                    lr,
                    samples_per_s: samples as f32 / last_log.elapsed().as_secs_f32().max(1e-6),
                    terms: out.terms,
                };
                if epoch_end {
                    let mut erng = Rng::derive(o.seed ^ 0xE7A1, 0);
                    point.held_out =
                        Some(step_fn(net, &eval_batch, &mut erng, false, 0, false)?.loss);
                }
                progress.wall_s = wall0 + start.elapsed().as_secs_f64();
                progress.history.push(point.clone());
                observer.log(&point, o.steps);
                acc = 0.0;
                acc_n = 0;
                samples = 0;
                last_log = Instant::now();
                if epoch_end {
                    observer.checkpoint(&file_of(net)?, &file_of(ema)?, progress);
                    observer.optimizer_state(&optimizer_bytes(opt));
                }
            }
        }
        Ok(())
    }
}

fn adamw_for(o: &OptimSchedule, net: &TokenNet) -> AdamW {
    net.adamw(AdamWSettings {
        weight_decay: o.weight_decay,
        clip_norm: o.grad_clip,
        ..Default::default()
    })
}

/// A burn model the CPU trainer trains: to and from a [`TokenNet`].
trait TokenModel: burn::module::Module + burn::module::ModuleDisplay + Sized {
    fn to_net(&self, dropout: f64) -> Result<TokenNet, PackedError>;
    fn with_net(self, net: &TokenNet, device: &Device) -> Result<Self, WeightsError>;
}

impl TokenModel for Mdm {
    fn to_net(&self, dropout: f64) -> Result<TokenNet, PackedError> {
        self.token_net(dropout)
    }
    fn with_net(self, net: &TokenNet, device: &Device) -> Result<Self, WeightsError> {
        self.with_token_net(net, device)
    }
}

impl TokenModel for Tgm {
    fn to_net(&self, dropout: f64) -> Result<TokenNet, PackedError> {
        self.token_net(dropout)
    }
    fn with_net(self, net: &TokenNet, device: &Device) -> Result<Self, WeightsError> {
        self.with_token_net(net, device)
    }
}

/// What both models' CPU runs share: the start (fresh, resumed or
/// initialised, with the optimizer state), the loop, and the EMA model.
struct PackedRun<'a, C, M> {
    ds: &'a Dataset,
    optim: &'a OptimSchedule,
    kind: ModelKind,
    meta: WeightsMeta<C>,
    dropout: f64,
    fresh: &'a dyn Fn(&Device) -> M,
}

impl<C: serde::Serialize + serde::de::DeserializeOwned, M: TokenModel> PackedRun<'_, C, M> {
    /// `ad`: the autodiff device (seeded) the fresh model is initialised on.
    fn run(
        &self,
        device: &Device,
        ad: &Device,
        resume: Option<Resume>,
        optimizer: Option<&[u8]>,
        observer: &mut dyn TrainObserver,
        step_fn: &StepFn<'_>,
    ) -> Result<(M, Progress), TrainError> {
        let (model, ema, mut progress) =
            start::<_, C>((self.fresh)(ad), self.kind, resume, self.optim.ema_decay)?;
        let mut net = model.to_net(self.dropout).map_err(packed_err)?;
        let mut ema_net = ema
            .apply((self.fresh)(device), device)
            .to_net(self.dropout)
            .map_err(packed_err)?;
        let mut opt = adamw_for(self.optim, &net);
        if let Some(bytes) = optimizer {
            load_optimizer(&mut opt, bytes)?;
        }
        let file_of = |n: &TokenNet| -> Result<Vec<u8>, TrainError> {
            let m = (self.fresh)(device).with_net(n, device)?;
            Ok(save(&m, self.kind, &self.meta, FilePrecision::F32)?)
        };
        PackedLoop {
            o: self.optim,
            ds: self.ds,
        }
        .run(
            &mut net,
            &mut ema_net,
            &mut opt,
            &mut progress,
            observer,
            step_fn,
            &file_of,
        )?;
        Ok(((self.fresh)(device).with_net(&ema_net, device)?, progress))
    }
}

fn meta_of<C>(ds: &Dataset, config: C, provenance: String) -> WeightsMeta<C> {
    WeightsMeta {
        config,
        motion_norm: ds.norm.motion.clone(),
        traj_norm: ds.norm.trajectory.clone(),
        provenance,
    }
}

/// Trains the trajectory model on the CPU trainer; returns its EMA weights
/// and the progress (as [`crate::train::train_tgm`]). `optimizer` is a
/// saved optimizer state to resume from.
#[allow(clippy::too_many_arguments)]
pub fn train_tgm_packed(
    ds: &Dataset,
    cfg: &TgmTrainConfig,
    device: &Device,
    resume: Option<Resume>,
    optimizer: Option<&[u8]>,
    observer: &mut dyn TrainObserver,
    provenance: String,
    precision: Precision,
) -> Result<(Tgm, Progress), TrainError> {
    let ad = device.clone().autodiff();
    ad.seed(cfg.optim.seed);
    let step_fn =
        |n: &TokenNet, b: &HostBatch, rng: &mut Rng, train: bool, seed: u64, log: bool| {
            tgm_step(n, b, rng, train, precision, seed, log, &ad)
        };
    PackedRun::<TgmConfig, Tgm> {
        ds,
        optim: &cfg.optim,
        kind: ModelKind::Tgm,
        meta: meta_of(ds, cfg.model.clone(), provenance),
        dropout: cfg.model.dropout,
        fresh: &|d: &Device| cfg.model.init(d),
    }
    .run(device, &ad, resume, optimizer, observer, &step_fn)
}

/// Trains the motion model on the CPU trainer; returns its EMA weights and
/// the progress (as [`crate::train::train_mdm`]).
#[allow(clippy::too_many_arguments)]
pub fn train_mdm_packed(
    ds: &Dataset,
    cfg: &MdmTrainConfig,
    device: &Device,
    resume: Option<Resume>,
    optimizer: Option<&[u8]>,
    observer: &mut dyn TrainObserver,
    provenance: String,
    precision: Precision,
) -> Result<(Mdm, Progress), TrainError> {
    let ad = device.clone().autodiff();
    ad.seed(cfg.optim.seed);
    let schedule = Schedule::cosine(cfg.model.steps)
        .map_err(|e| TrainError::Checkpoint(WeightsError::Config(e.to_string())))?;
    let skeleton = Skeleton::reference();
    let norm = norm_tensors(&ds.norm.motion, NET_FRAME_DIM, &ad);
    let step_fn =
        |n: &TokenNet, b: &HostBatch, rng: &mut Rng, train: bool, seed: u64, log: bool| {
            let fixed_t = if train { None } else { Some(0) };
            mdm_step(
                n,
                cfg,
                Some(ds),
                &schedule,
                &norm,
                &skeleton,
                b,
                rng,
                train,
                fixed_t,
                precision,
                seed,
                log,
                &ad,
            )
        };
    PackedRun::<MdmConfig, Mdm> {
        ds,
        optim: &cfg.optim,
        kind: ModelKind::Mdm,
        meta: meta_of(ds, cfg.model.clone(), provenance),
        dropout: cfg.model.dropout,
        fresh: &|d: &Device| cfg.model.init(d),
    }
    .run(device, &ad, resume, optimizer, observer, &step_fn)
}

/// One training step's loss and gradients for a benchmark or a test: the
/// MDM's full step (network + every loss) on `b`, without the update.
#[allow(clippy::too_many_arguments)]
pub fn mdm_gradients(
    net: &TokenNet,
    cfg: &MdmTrainConfig,
    ds_norm: &smg_core::NormStats,
    b: &HostBatch,
    seed: u64,
    train: bool,
    precision: Precision,
) -> Result<(f32, Option<TokenNet>), TrainError> {
    let ad = Device::flex().autodiff();
    let schedule = Schedule::cosine(cfg.model.steps)
        .map_err(|e| TrainError::Checkpoint(WeightsError::Config(e.to_string())))?;
    let norm = norm_tensors(ds_norm, NET_FRAME_DIM, &ad);
    let mut rng = Rng::new(seed);
    let out = mdm_step(
        net,
        cfg,
        None,
        &schedule,
        &norm,
        &Skeleton::reference(),
        b,
        &mut rng,
        train,
        None,
        precision,
        seed,
        false,
        &ad,
    )?;
    Ok((out.loss, out.grads))
}

/// The TGM's loss and parameter gradients on one batch (noise from `seed`),
/// without the update: for benchmarks and tests.
pub fn tgm_gradients(
    net: &TokenNet,
    b: &HostBatch,
    seed: u64,
    precision: Precision,
) -> Result<(f32, Option<TokenNet>), TrainError> {
    let ad = Device::flex().autodiff();
    let mut rng = Rng::new(seed);
    let out = tgm_step(net, b, &mut rng, true, precision, seed, false, &ad)?;
    Ok((out.loss, out.grads))
}
