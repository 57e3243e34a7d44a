//! The two engines behind [`crate::sampler::Denoiser`]: burn's motion model
//! on any device, and the packed CPU engine of `smg-packed`.

use crate::guidance::device::{self, contact_loss, LossTensors};
use crate::guidance::host::{self, HostLoss};
use crate::guidance::{ContactLossParams, GradientVariant};
use crate::planner::PlannerError;
use crate::sampler::{Denoiser, Step};
use burn::tensor::{Tensor, TensorData};
use smg_core::frame::NET_FRAME_DIM;
use smg_core::FUTURE_FRAMES;
use smg_model::{Mdm, MdmPrepared};
use smg_packed::PackedMdm;

/// Host f32 values of data read from the device.
pub(super) fn host_values(data: TensorData) -> Result<Vec<f32>, PlannerError> {
    data.convert::<f32>()
        .try_to_vec::<f32>()
        .map_err(|e| PlannerError::Read(format!("{e:?}")))
}

/// A replan's condition tokens without the skill, and the skill guidance that
/// mixes their prediction with the conditioned one.
pub(super) struct SkillContrast<P> {
    /// The condition with no skill.
    pub unconditioned: P,
    /// Scale and the steps it applies to.
    pub guidance: crate::planner::SkillGuidance,
}

/// Skill guidance on burn's device: both conditions stacked along the batch,
/// `[conditioned, unconditioned]` ([`MdmPrepared::stack`]), so a guided step is
/// one network pass of batch 2 (on a GPU about the time of batch 1) rather than two.
pub(super) struct StackedContrast {
    /// The conditioned and the unconditioned tokens, `[2, …]`.
    pub both: MdmPrepared,
    /// Scale and the steps it applies to.
    pub guidance: crate::planner::SkillGuidance,
}

/// The sampler on burn's device with one replan's condition (gradients by autodiff).
pub(super) struct BurnNetwork<'a> {
    /// The motion model.
    pub mdm: &'a Mdm,
    /// Timestep features `[1, d]`, by training timestep.
    pub time: &'a [Tensor<2>],
    /// The loss's constant tensors.
    pub loss: &'a LossTensors,
    /// The loss's constants.
    pub params: ContactLossParams,
    /// The replan's condition tokens, embedded once ([`Mdm::prepare`]).
    pub prepared: MdmPrepared,
    /// Skill guidance, when it is on.
    pub skill_contrast: Option<StackedContrast>,
    /// All of the replan's noise, `[steps + 1, 45, 168]` (`None` beside the packed engine).
    pub noise: Option<Tensor<3>>,
}

impl BurnNetwork<'_> {
    fn predict_x0(&self, x_t: &Tensor<3>, t: usize) -> Tensor<3> {
        let time = || self.time[t].clone();
        match &self.skill_contrast {
            Some(c) if t >= c.guidance.min_timestep => {
                let both = self.mdm.step(
                    Tensor::cat(vec![x_t.clone(), x_t.clone()], 0),
                    Tensor::cat(vec![time(), time()], 0),
                    &c.both,
                );
                let [_, frames, dims] = both.dims();
                let x0 = both.clone().slice([0..1, 0..frames, 0..dims]);
                let u = both.slice([1..2, 0..frames, 0..dims]);
                u.clone() + (x0 - u) * c.guidance.scale
            }
            _ => self.mdm.step(x_t.clone(), time(), &self.prepared),
        }
    }
}

impl Denoiser for BurnNetwork<'_> {
    type Motion = Tensor<3>;

    fn noise(&self, k: usize) -> Tensor<3> {
        let noise = self.noise.clone().expect("burn's sampler has its noise");
        noise.slice([k..k + 1, 0..FUTURE_FRAMES, 0..NET_FRAME_DIM])
    }

    fn predict(
        &self,
        x_t: &Tensor<3>,
        t: usize,
        variant: Option<GradientVariant>,
    ) -> Result<(Tensor<3>, Option<Tensor<3>>), PlannerError> {
        Ok(match variant {
            None => (self.predict_x0(x_t, t), None),
            Some(GradientVariant::PredictedX0) => {
                let x0 = self.predict_x0(x_t, t);
                let leaf = x0.clone().autodiff().require_grad();
                let grads = contact_loss(leaf.clone(), self.loss, &self.params)
                    .sum()
                    .backward();
                let grad = leaf.grad(&grads).unwrap_or_else(|| x0.zeros_like());
                (x0, Some(grad))
            }
            Some(GradientVariant::ThroughNetwork) => {
                let leaf = x_t.clone().autodiff().require_grad();
                let time = self.time[t].clone();
                let x0 = self.mdm.step(leaf.clone(), time, &self.prepared);
                let grads = contact_loss(x0.clone(), self.loss, &self.params)
                    .sum()
                    .backward();
                let grad = leaf.grad(&grads).unwrap_or_else(|| x_t.zeros_like());
                (x0.inner(), Some(grad))
            }
        })
    }

    fn step(
        &self,
        x0: Tensor<3>,
        x_t: &Tensor<3>,
        gradient: Option<Tensor<3>>,
        z: Option<Tensor<3>>,
        step: &Step,
    ) -> Tensor<3> {
        let mean = x0 * step.c1 + x_t.clone() * step.c2;
        match (gradient, z) {
            (Some(g), z) => device::dsg_step(mean, g, z, step.sigma, step.rate, step.last_step),
            (None, Some(z)) => mean + z * step.sigma,
            (None, None) => mean,
        }
    }
}

/// The sampler on the packed CPU engine, guided by [`HostLoss`]'s hand-written backward.
pub(super) struct PackedDenoiser<'a> {
    /// The motion model on the engine.
    pub mdm: &'a PackedMdm,
    /// Sinusoidal timestep features, by training timestep.
    pub time: &'a [Vec<f32>],
    /// The replan's condition tokens, embedded once.
    pub prepared: smg_packed::MdmPrepared,
    /// Skill guidance, when it is on.
    pub skill_contrast: Option<SkillContrast<smg_packed::MdmPrepared>>,
    /// The contact loss on the host.
    pub loss: &'a HostLoss,
    /// The loss's constants.
    pub params: ContactLossParams,
    /// All of the replan's noise, `(steps + 1) × 45 × 168` values.
    pub noise: &'a [f32],
    /// burn's network, for the gradient through the network (the x_t variant).
    pub through_network: Option<BurnNetwork<'a>>,
}

impl PackedDenoiser<'_> {
    fn predict_x0(&self, x_t: &[f32], t: usize) -> Result<Vec<f32>, PlannerError> {
        let mut x0 = self.mdm.forward(x_t, &self.time[t], &self.prepared)?;
        let contrast = self.skill_contrast.as_ref();
        if let Some(c) = contrast.filter(|c| t >= c.guidance.min_timestep) {
            let u = self.mdm.forward(x_t, &self.time[t], &c.unconditioned)?;
            for (x, u) in x0.iter_mut().zip(&u) {
                *x = u + (*x - u) * c.guidance.scale;
            }
        }
        Ok(x0)
    }
}

impl Denoiser for PackedDenoiser<'_> {
    type Motion = Vec<f32>;

    fn noise(&self, k: usize) -> Vec<f32> {
        let n = FUTURE_FRAMES * NET_FRAME_DIM;
        self.noise[k * n..(k + 1) * n].to_vec()
    }

    fn predict(
        &self,
        x_t: &Vec<f32>,
        t: usize,
        variant: Option<GradientVariant>,
    ) -> Result<(Vec<f32>, Option<Vec<f32>>), PlannerError> {
        match (variant, &self.through_network) {
            (Some(GradientVariant::ThroughNetwork), Some(network)) => {
                let shape = [1, FUTURE_FRAMES, NET_FRAME_DIM];
                let x = Tensor::from_data(
                    TensorData::new(x_t.clone(), shape),
                    &network.loss.mean.device(),
                );
                let (x0, grad) = network.predict(&x, t, variant)?;
                let grad = grad.map(|g| host_values(g.into_data())).transpose()?;
                Ok((host_values(x0.into_data())?, grad))
            }
            (Some(GradientVariant::ThroughNetwork), None) => Err(PlannerError::Request(
                "the x_t gradient variant needs burn's network beside the packed engine".into(),
            )),
            (Some(GradientVariant::PredictedX0), _) => {
                let x0 = self.predict_x0(x_t, t)?;
                let (_, grad) = self.loss.loss_and_gradient(&x0, &self.params);
                Ok((x0, Some(grad)))
            }
            (None, _) => Ok((self.predict_x0(x_t, t)?, None)),
        }
    }

    fn step(
        &self,
        x0: Vec<f32>,
        x_t: &Vec<f32>,
        gradient: Option<Vec<f32>>,
        z: Option<Vec<f32>>,
        step: &Step,
    ) -> Vec<f32> {
        let (c1, c2) = (step.c1, step.c2);
        let mut mean: Vec<f32> = x0.iter().zip(x_t).map(|(a, b)| a * c1 + b * c2).collect();
        if let Some(g) = gradient {
            return host::dsg_step(
                &mean,
                &g,
                z.as_deref(),
                step.sigma,
                step.rate,
                step.last_step,
            );
        }
        for (v, e) in mean.iter_mut().zip(z.iter().flatten()) {
            *v += e * step.sigma;
        }
        mean
    }
}
