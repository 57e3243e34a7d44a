//! One replan: the trajectory model (with HFTE) and the guided diffusion sampler
//! ([`crate::sampler::denoise`]) on burn's network (guidance on the device) or
//! the packed CPU engine (guidance on the host), see [`denoisers`]. Per replan the
//! host uploads the conditions and noise and the blended trajectory, and reads the
//! TGM's 45 × 8 output and the final 45 × 168 motion, `async` (no blocking on WebGPU).

mod denoisers;

use crate::guidance::device::LossTensors;
use crate::guidance::host::HostLoss;
use crate::guidance::{GradientVariant, GuidanceOptions};
use crate::hfte::{blend, continue_from_past, straight_line, HfteParams};
use crate::plan::{Plan, PlanTimings, PlannedFrame};
use crate::sampler::{denoise, NoPause, Pause, SamplingError, SamplingSchedule};
use burn::tensor::{Device, Tensor, TensorData};
use denoisers::{host_values, BurnNetwork, PackedDenoiser, SkillContrast, StackedContrast};
use glam::{Vec2, Vec3, Vec3Swizzles};
use serde::{Deserialize, Serialize};
use smg_core::ball_decode::{encoded_distance_m, settle_plan};
use smg_core::frame::{decode, encode, BallEstimate, FRAME_DIM, NET_FRAME_DIM};
use smg_core::trajectory::{command_goal, TrajSample, TRAJ_DIM};
use smg_core::{
    FrameState, GroundFrame, NormStats, Rng, Skeleton, Skill, FPS, FUTURE_FRAMES, PAST_FRAMES,
};
use smg_model::tokens::{one_hot, sinusoid};
use smg_model::weights::{load, WeightsError, WeightsMeta};
use smg_model::{Mdm, MdmCondition, MdmConfig, MdmPrepared, Schedule, Tgm, TgmConfig, TgmInput};
use smg_packed::{Kernel, PackedMdm, PackedTgm};
use web_time::Instant;

/// Horizon of the target point G: G = position + velocity × 1.5 s (45 frames).
pub use smg_core::trajectory::GOAL_HORIZON_S;

/// Options of a planner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerOptions {
    /// Denoising steps (≤ the model's training steps; fewer are respaced). Default the model's.
    pub steps: Option<usize>,
    /// Contact guidance. Default the paper's ([`GuidanceOptions::default`]).
    pub guidance: GuidanceOptions,
    /// Use the trajectory model (false: a straight line, the "w/o TGM" ablation). Default true.
    pub use_tgm: bool,
    /// HFTE blending. Default [`HfteParams::default`].
    pub hfte: HfteParams,
    /// Correct the predicted path so it continues the past ([`continue_from_past`]).
    /// Default false: it was written for a briefly trained TGM whose first sample
    /// was 0.3–0.7 m off at speed; the shipped (v3) TGM scores better without it
    /// on `smg eval` (36 clips: FID 0.649 against 0.717, foot sliding 0.270 against
    /// 0.283, skill accuracy 59 % against 56 %; docs/results.md, "The continuity
    /// correction re-judged").
    pub continuity: bool,
    /// Smooth the planned motion over time ([`smooth_motion`]). Default true.
    pub smoothing: bool,
    /// HFTE's synthetic path follows the velocity the input smoothing will reach
    /// ([`PlanRequest::future_velocity`]), not today's (CAMDM). Default true.
    #[serde(default = "default_true")]
    pub anticipate: bool,
    /// On burn's flex device, run both networks on `smg-packed`'s engine (same
    /// weights, 2.5–3× faster, guidance on the host). Ignored elsewhere. Default true.
    #[serde(default = "default_true")]
    pub packed_cpu: bool,
    /// Classifier-free guidance on the skill ([`SkillGuidance`]; on by default, for a motion
    /// model trained with skill dropout).
    #[serde(default)]
    pub skill_guidance: SkillGuidance,
    /// Decode the planned ball from b' and w_b together, continuing the played
    /// ball ([`smg_core::ball_decode`]), not from b' / w_b alone (false: the
    /// division, which puts the shipped model's ball up to 2 m from the feet). Default true.
    #[serde(default = "default_true")]
    pub settle_ball: bool,
    /// Scale of the trajectory model's starting noise (its one step from
    /// x_T): 1 samples the model's distribution of paths, lower values draw
    /// paths nearer its mean. Default 1.
    #[serde(default = "default_one")]
    pub tgm_noise_scale: f32,
}

/// Classifier-free guidance on the skill: at training timesteps ≥ `min_timestep`,
/// x̂₀ = x̂₀(no skill) + `scale` · (x̂₀(skill) − x̂₀(no skill)), one more network
/// pass a step. Needs a model trained with `skill_dropout`: the planner turns
/// it off for one trained without (its [`Planner::options`] then say scale 1);
/// `scale` 1 is off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SkillGuidance {
    /// Guidance scale (1: the plain conditional model). Default 2.5: with the
    /// shipped (v3) motion model, skill accuracy 65 % against 60 % and FID 0.585
    /// against 0.847 on 36 held-out clips (docs/results.md, "Skill guidance
    /// and the foot lock's plant speed"); the previous (v2) model lost with it
    /// (FID 1.007 against 0.543).
    pub scale: f32,
    /// The least training timestep it applies at (the noisiest steps decide
    /// the motion; the last ones, left to the conditioned model, its detail).
    /// Default 4 of the 8.
    pub min_timestep: usize,
}

impl Default for SkillGuidance {
    fn default() -> Self {
        SkillGuidance {
            scale: 2.5,
            min_timestep: 4,
        }
    }
}

impl SkillGuidance {
    /// Whether it changes anything.
    pub fn is_on(&self) -> bool {
        self.scale != 1.0
    }
}

fn default_true() -> bool {
    true
}

fn default_one() -> f32 {
    1.0
}

impl Default for PlannerOptions {
    fn default() -> Self {
        PlannerOptions {
            steps: None,
            guidance: GuidanceOptions::default(),
            use_tgm: true,
            hfte: HfteParams::default(),
            continuity: false,
            smoothing: true,
            anticipate: true,
            packed_cpu: true,
            skill_guidance: SkillGuidance::default(),
            settle_ball: true,
            tgm_noise_scale: 1.0,
        }
    }
}

/// What a replan needs from the controller.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// The selected skill.
    pub skill: Skill,
    /// The last played frames (at least 10; the last 10 are used), play coordinates.
    pub past: Vec<FrameState>,
    /// Smoothed target velocity (x, z), m/s.
    pub target_velocity: Vec2,
    /// Commanded velocity (x, z), m/s: gives the target point G.
    pub command_velocity: Vec2,
    /// The smoothed target velocity (x, z, m/s) at each planned frame if the input
    /// stays ([`crate::input::InputState::preview_velocities`]), for HFTE's path; a
    /// short list repeats its last value, an empty one means `target_velocity`.
    pub future_velocity: Vec<Vec2>,
    /// Seed of this plan's noise.
    pub seed: u64,
    /// Index of the frame the plan starts at (the one after the last past frame).
    pub first_frame: u64,
    /// A shot has been struck and is still in flight: the shoot skill's
    /// action is done, so its path steers again ([`HfteParams::for_request`]).
    pub shot_in_flight: bool,
    /// The arrows changed since the plan in play was made, and this plan is
    /// the first to answer them: a steering skill's path then leaves the
    /// trajectory model's continuation sooner
    /// ([`HfteParams::input_change_position`]).
    pub arrows_changed: bool,
}

impl PlanRequest {
    /// The request that replays recorded motion: the `PAST_FRAMES` frames from
    /// `start` as the past, and as both velocities the root's mean horizontal one
    /// over the (up to) `FUTURE_FRAMES` after them; `None` if there is none.
    pub fn replaying(frames: &[FrameState], start: usize, skill: Skill, seed: u64) -> Option<Self> {
        let last = start + PAST_FRAMES - 1;
        let until = (last + FUTURE_FRAMES).min(frames.len().checked_sub(1)?);
        if until <= last {
            return None;
        }
        let (p0, p1) = (frames[last].pose.root, frames[until].pose.root);
        let v = Vec2::new(p1.x - p0.x, p1.z - p0.z) / ((until - last) as f32 / FPS);
        Some(PlanRequest {
            skill,
            past: frames[start..=last].to_vec(),
            target_velocity: v,
            command_velocity: v,
            future_velocity: Vec::new(),
            seed,
            first_frame: 0,
            shot_in_flight: false,
            arrows_changed: false,
        })
    }
}

/// Errors of the planner.
#[derive(Debug, thiserror::Error)]
pub enum PlannerError {
    /// A weights file was refused.
    #[error("{model} weights: {source}")]
    Weights {
        /// Which model.
        model: &'static str,
        /// Why.
        #[source]
        source: WeightsError,
    },
    /// The two files do not belong together.
    #[error(
        "the trajectory (tgm) and motion (mdm) weights were trained on different normalisation \
         statistics (files of two different runs?)"
    )]
    MismatchedWeights,
    /// The step count cannot be sampled with this model.
    #[error(transparent)]
    Steps(#[from] SamplingError),
    /// A bad request.
    #[error("plan request: {0}")]
    Request(String),
    /// Reading a tensor back from the device failed.
    #[error("reading from the device: {0}")]
    Read(String),
    /// The packed CPU engine refused the weights or an input.
    #[error("packed CPU engine: {0}")]
    Packed(#[from] smg_packed::PackedError),
    /// The sampler's [`Pause`] stopped the replan (a newer input made it stale).
    #[error("the replan was stopped by a newer input")]
    Interrupted,
}

/// The two networks on the packed CPU engine, with the timestep features.
struct PackedModels {
    tgm: PackedTgm,
    mdm: PackedMdm,
    time: Vec<Vec<f32>>,
    loss: HostLoss,
}

/// The two models with everything a replan reuses, on one device.
pub struct Planner {
    tgm: Tgm,
    mdm: Mdm,
    device: Device,
    skeleton: Skeleton,
    motion_norm: NormStats,
    traj_norm: NormStats,
    sampling: SamplingSchedule,
    time: Vec<Tensor<2>>,
    loss: LossTensors,
    options: PlannerOptions,
    trained_steps: usize,
    packed: Option<PackedModels>,
}

impl Planner {
    /// Loads both models from weight-file bytes (optionally checked against
    /// the manifests' SHA-256) onto `device`.
    pub fn from_bytes(
        tgm: &[u8],
        mdm: &[u8],
        sha: (Option<&str>, Option<&str>),
        device: &Device,
        options: PlannerOptions,
    ) -> Result<Self, PlannerError> {
        let refused = |model| move |source| PlannerError::Weights { model, source };
        let (tgm_model, tgm_meta) =
            load::<TgmConfig>(tgm, sha.0, device).map_err(refused("trajectory (tgm)"))?;
        let (mdm_model, mdm_meta) =
            load::<MdmConfig>(mdm, sha.1, device).map_err(refused("motion (mdm)"))?;
        Planner::new(tgm_model, tgm_meta, mdm_model, mdm_meta, device, options)
    }

    /// Builds a planner from loaded models.
    pub fn new(
        tgm: Tgm,
        tgm_meta: WeightsMeta<TgmConfig>,
        mdm: Mdm,
        mdm_meta: WeightsMeta<MdmConfig>,
        device: &Device,
        options: PlannerOptions,
    ) -> Result<Self, PlannerError> {
        if tgm_meta.traj_norm != mdm_meta.traj_norm {
            return Err(PlannerError::MismatchedWeights);
        }
        let mut options = options;
        if mdm_meta.config.skill_dropout <= 0.0 {
            // Never trained without its skill: its "no skill" prediction is
            // untrained, so there is nothing to guide away from.
            options.skill_guidance.scale = 1.0;
        }
        let trained = Schedule::cosine(mdm_meta.config.steps).map_err(|_| SamplingError::Zero)?;
        let sampling =
            SamplingSchedule::respaced(&trained, options.steps.unwrap_or(trained.steps))?;
        let time = (0..trained.steps)
            .map(|t| mdm.time_features(&[t], device))
            .collect();
        let skeleton = Skeleton::reference();
        let norm = &mdm_meta.motion_norm;
        let loss = LossTensors::new(&norm.mean, &norm.std, &skeleton, device);
        let packed = if options.packed_cpu && *device == Device::flex() {
            let kernel = Kernel::detect();
            let d = mdm_meta.config.d_model;
            Some(PackedModels {
                tgm: tgm.to_packed(kernel)?,
                mdm: mdm.to_packed(kernel)?,
                time: (0..trained.steps).map(|t| sinusoid(t as f32, d)).collect(),
                loss: HostLoss::new(&norm.mean, &norm.std, &skeleton),
            })
        } else {
            None
        };
        Ok(Planner {
            packed,
            tgm,
            mdm,
            device: device.clone(),
            skeleton,
            motion_norm: mdm_meta.motion_norm,
            traj_norm: mdm_meta.traj_norm,
            sampling,
            time,
            loss,
            options,
            trained_steps: trained.steps,
        })
    }

    /// The options in use (skill guidance off for a motion model trained
    /// without skill dropout, whatever was asked).
    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }

    /// Denoising steps per replan.
    pub fn steps(&self) -> usize {
        self.sampling.len()
    }

    /// Steps the motion model was trained with.
    pub fn trained_steps(&self) -> usize {
        self.trained_steps
    }

    /// The skeleton poses are played on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The CPU kernel of the packed engine, when the networks run on it.
    pub fn packed_kernel(&self) -> Option<Kernel> {
        self.packed.as_ref().map(|p| p.mdm.kernel())
    }

    /// Changes guidance, trajectory-model use or HFTE without reloading.
    pub fn set_options(&mut self, options: PlannerOptions) -> Result<(), PlannerError> {
        let trained = Schedule::cosine(self.trained_steps).map_err(|_| SamplingError::Zero)?;
        self.sampling =
            SamplingSchedule::respaced(&trained, options.steps.unwrap_or(self.trained_steps))?;
        self.options = options;
        Ok(())
    }

    fn upload<const D: usize>(&self, data: Vec<f32>, shape: [usize; D]) -> Tensor<D> {
        Tensor::from_data(TensorData::new(data, shape), &self.device)
    }

    async fn read(t: Tensor<3>) -> Result<Vec<f32>, PlannerError> {
        let data = t
            .into_data_async()
            .await
            .map_err(|e| PlannerError::Read(format!("{e:?}")))?;
        host_values(data)
    }

    /// Runs one replan.
    pub async fn plan(&self, req: &PlanRequest) -> Result<Plan, PlannerError> {
        self.plan_with_pause(req, &mut NoPause).await
    }

    /// [`Planner::plan`], awaiting `pause` between the denoising steps: it lets
    /// other work run and may stop the replan ([`PlannerError::Interrupted`]).
    pub async fn plan_with_pause(
        &self,
        req: &PlanRequest,
        pause: &mut impl Pause,
    ) -> Result<Plan, PlannerError> {
        let t0 = Instant::now();
        let mut timings = PlanTimings::default();
        let n = req.past.len();
        let too_few = || PlannerError::Request(format!("{n} past frames, {PAST_FRAMES} needed"));
        let past = &req.past[n.checked_sub(PAST_FRAMES).ok_or_else(too_few)?..];
        let ground = |f: &FrameState| GroundFrame::from_root(f.pose.root, f.pose.rotations[0]);
        let reference = ground(&past[PAST_FRAMES - 1]);
        let has_ball = req.skill.has_ball();
        let local_v = |v: Vec2| {
            let l = reference.to_local_vector(Vec3::new(v.x, 0.0, v.y));
            Some(l.xz()).filter(|_| l.is_finite()).unwrap_or_default()
        };
        let (velocity, command) = (local_v(req.target_velocity), local_v(req.command_velocity));
        // HFTE's target velocities: one per planned frame when anticipating, else today's.
        let velocities: Vec<Vec2> = if self.options.anticipate && !req.future_velocity.is_empty() {
            req.future_velocity.iter().map(|v| local_v(*v)).collect()
        } else {
            vec![velocity]
        };

        // Conditions and noise, normalised, uploaded once.
        let mut past_traj = Vec::with_capacity(PAST_FRAMES * TRAJ_DIM);
        let mut past_motion = Vec::with_capacity(PAST_FRAMES * NET_FRAME_DIM);
        let mut past_rows = Vec::with_capacity(PAST_FRAMES);
        let mut past_samples = Vec::with_capacity(PAST_FRAMES);
        for f in past {
            let sample = TrajSample::from_frame(&reference.to_local_frame(&ground(f)));
            past_samples.push(sample);
            past_rows.push(encode(f, &reference, has_ball));
            let mut t = sample.encode();
            self.traj_norm.normalize(&mut t);
            past_traj.extend_from_slice(&t);
            let mut m = encode(f, &reference, has_ball);
            self.motion_norm.normalize(&mut m);
            past_motion.extend_from_slice(&m[..NET_FRAME_DIM]);
        }
        let mut goal = command_goal(command).encode();
        self.traj_norm.normalize(&mut goal);
        let mut rng = Rng::new(req.seed);
        let steps = self.sampling.len();
        let mut normals = |n: usize| (0..n).map(|_| rng.normal()).collect::<Vec<f32>>();
        let mut traj_noise = normals(FUTURE_FRAMES * TRAJ_DIM);
        traj_noise
            .iter_mut()
            .for_each(|z| *z *= self.options.tgm_noise_scale);
        let motion_noise = normals((steps + 1) * FUTURE_FRAMES * NET_FRAME_DIM);
        let skill_host = one_hot(&[req.skill.index()], Skill::COUNT);
        let skill = || self.upload(skill_host.clone(), [1, Skill::COUNT]);
        timings.upload_ms = ms(t0);

        // Stage 1: trajectory.
        let t1 = Instant::now();
        let raw = match &self.packed {
            _ if !self.options.use_tgm => Vec::new(),
            Some(p) => p.tgm.forward(&skill_host, &past_traj, &goal, &traj_noise)?,
            None => {
                let out = self.tgm.forward(TgmInput {
                    skill: skill(),
                    past: self.upload(past_traj, [1, PAST_FRAMES, TRAJ_DIM]),
                    goal: self.upload(goal.to_vec(), [1, TRAJ_DIM]),
                    noise: self.upload(traj_noise, [1, FUTURE_FRAMES, TRAJ_DIM]),
                });
                Self::read(out).await?
            }
        };
        let predicted: Vec<TrajSample> = raw
            .chunks_exact(TRAJ_DIM)
            .map(|c| {
                let mut v = [0.0f32; TRAJ_DIM];
                v.copy_from_slice(c);
                self.traj_norm.denormalize(&mut v);
                TrajSample::decode(&v)
            })
            .collect();
        timings.tgm_ms = ms(t1);
        let t2 = Instant::now();
        let hfte =
            &self
                .options
                .hfte
                .for_request(req.skill, req.shot_in_flight, req.arrows_changed);
        let trajectory = match (self.options.use_tgm, self.options.continuity) {
            (false, _) => straight_line(&velocities, FUTURE_FRAMES),
            (true, false) => blend(&predicted, &velocities, hfte),
            (true, true) => {
                let continued = continue_from_past(&predicted, past_samples[PAST_FRAMES - 2]);
                blend(&continued, &velocities, hfte)
            }
        };
        let mut traj_rows = Vec::with_capacity(FUTURE_FRAMES * TRAJ_DIM);
        for s in &trajectory {
            let finite = s.position.is_finite() && s.yaw.is_finite();
            let mut v = if finite { *s } else { TrajSample::default() }.encode();
            self.traj_norm.normalize(&mut v);
            traj_rows.extend_from_slice(&v);
        }
        timings.hfte_ms = ms(t2);

        // Stage 2: guided denoising, on the packed engine or on burn's device.
        let guidance = &self.options.guidance;
        // burn's network with this replan's condition, built only where burn runs it.
        let contrast = self.options.skill_guidance;
        let burn_prepared = |skill: Tensor<2>| {
            self.mdm.prepare(&MdmCondition {
                skill,
                trajectory: self.upload(traj_rows.clone(), [1, FUTURE_FRAMES, TRAJ_DIM]),
                past: self.upload(past_motion.clone(), [1, PAST_FRAMES, NET_FRAME_DIM]),
            })
        };
        let network = |noise| {
            let prepared = burn_prepared(skill());
            let skill_contrast = contrast.is_on().then(|| {
                let unconditioned = burn_prepared(Tensor::zeros([1, Skill::COUNT], &self.device));
                StackedContrast {
                    both: MdmPrepared::stack(&[&prepared, &unconditioned]),
                    guidance: contrast,
                }
            });
            BurnNetwork {
                mdm: &self.mdm,
                time: &self.time,
                loss: &self.loss,
                params: guidance.loss,
                prepared,
                skill_contrast,
                noise,
            }
        };
        let raw = match &self.packed {
            Some(p) => {
                let prepare = |skill: &[f32]| p.mdm.prepare(skill, &traj_rows, &past_motion);
                let denoiser = PackedDenoiser {
                    mdm: &p.mdm,
                    time: &p.time,
                    prepared: prepare(&skill_host)?,
                    skill_contrast: contrast
                        .is_on()
                        .then(|| prepare(&[0.0; Skill::COUNT]))
                        .transpose()?
                        .map(|unconditioned| SkillContrast {
                            unconditioned,
                            guidance: contrast,
                        }),
                    loss: &p.loss,
                    params: guidance.loss,
                    noise: &motion_noise,
                    through_network: (guidance.variant == GradientVariant::ThroughNetwork)
                        .then(|| network(None)),
                };
                denoise(&denoiser, &self.sampling, guidance, &mut timings, pause).await?
            }
            None => {
                let shape = [steps + 1, FUTURE_FRAMES, NET_FRAME_DIM];
                let denoiser = network(Some(self.upload(motion_noise, shape)));
                let x = denoise(&denoiser, &self.sampling, guidance, &mut timings, pause).await?;
                Self::read(x).await?
            }
        };

        // Decode.
        let t3 = Instant::now();
        let mut rows: Vec<[f32; FRAME_DIM]> = raw
            .chunks_exact(NET_FRAME_DIM)
            .map(|c| {
                let mut v = [0.0f32; FRAME_DIM];
                v[..NET_FRAME_DIM].copy_from_slice(c);
                self.motion_norm.denormalize(&mut v);
                v[NET_FRAME_DIM..].fill(0.0);
                v
            })
            .collect();
        if self.options.smoothing {
            smooth_motion(&mut rows, &past_rows[PAST_FRAMES - 2..]);
        }
        if has_ball && self.options.settle_ball {
            // The ball from |b'| and w_b together, continuing the played ball.
            let last_played = encoded_distance_m(&past_rows[PAST_FRAMES - 1]);
            settle_plan(&mut rows, last_played);
        }
        let frames = rows
            .iter()
            .map(|v| {
                let d = decode(v, &reference);
                PlannedFrame {
                    pose: d.pose,
                    ball: if has_ball { d.ball } else { BallEstimate::Free },
                    ball_velocity: d.ball_velocity,
                    ball_rotation: d.ball_rotation,
                    control_weight: if has_ball { d.control_weight } else { 0.0 },
                }
            })
            .collect();
        timings.read_ms = ms(t3);
        timings.total_ms = ms(t0);
        let trajectory = trajectory
            .iter()
            .map(|s| TrajSample::from_frame(&reference.to_world_frame(&s.frame())))
            .collect();
        Ok(Plan {
            first_frame: req.first_frame,
            frames,
            trajectory,
            timings,
        })
    }

    /// [`Planner::plan`] on the current thread (native backends).
    pub fn plan_blocking(&self, req: &PlanRequest) -> Result<Plan, PlannerError> {
        futures_lite::future::block_on(self.plan(req))
    }
}

/// Temporal smoothing of planned frames (denormalised): the binomial kernel
/// [1, 4, 6, 4, 1] / 16 over the 168 network numbers, padded by the last two
/// played frames on the left and by reflection on the right.
pub fn smooth_motion(rows: &mut [[f32; FRAME_DIM]], past: &[[f32; FRAME_DIM]]) {
    const K: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
    let n = rows.len();
    if n < 3 || past.len() < 2 {
        return;
    }
    let padded = [&past[past.len() - 2..], rows, &[rows[n - 2], rows[n - 3]]].concat();
    for (i, row) in rows.iter_mut().enumerate() {
        for c in 0..NET_FRAME_DIM {
            row[c] = (0..5).map(|k| K[k] * padded[i + k][c]).sum();
        }
    }
}

pub(crate) fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1000.0
}
