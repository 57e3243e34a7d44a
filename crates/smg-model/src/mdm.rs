//! The motion diffusion model (x0-prediction transformer encoder with
//! CAMDM's separate condition tokens).
//!
//! Tokens: timestep (1, sinusoid → MLP), skill (1), future trajectory
//! (45 × Linear 8→d), past motion (10 × Linear 168→d), noisy future motion
//! (45 × Linear 168→d): 102 in all, plus a positional encoding; the output
//! is the last 45 tokens × Linear d→168.

use crate::config::MdmConfig;
use crate::tokens::{sinusoid, tensor2};
use burn::module::Module;
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Linear, LinearConfig, PositionalEncoding, PositionalEncodingConfig};
use burn::tensor::activation::silu;
use burn::tensor::{Device, Tensor};
use smg_core::frame::NET_FRAME_DIM;
use smg_core::trajectory::TRAJ_DIM;
use smg_core::{Skill, FUTURE_FRAMES, PAST_FRAMES};

/// The motion diffusion model.
#[derive(Module, Debug)]
pub struct Mdm {
    pub(crate) time_in: Linear,
    pub(crate) time_out: Linear,
    pub(crate) skill: Linear,
    pub(crate) trajectory: Linear,
    pub(crate) past: Linear,
    pub(crate) noisy: Linear,
    pub(crate) position: PositionalEncoding,
    pub(crate) encoder: TransformerEncoder,
    pub(crate) out: Linear,
}

/// Conditions of the motion model (normalised), fixed over the denoising steps.
#[derive(Clone, Debug)]
pub struct MdmCondition {
    /// One-hot skills, `[b, 6]`.
    pub skill: Tensor<2>,
    /// Future trajectory, `[b, 45, 8]`.
    pub trajectory: Tensor<3>,
    /// Past motion, `[b, 10, 168]` (zeros when dropped).
    pub past: Tensor<3>,
}

impl MdmConfig {
    /// Builds the model with fresh weights.
    pub fn init(&self, device: &Device) -> Mdm {
        let d = self.d_model;
        Mdm {
            time_in: LinearConfig::new(d, d).init(device),
            time_out: LinearConfig::new(d, d).init(device),
            skill: LinearConfig::new(Skill::COUNT, d).init(device),
            trajectory: LinearConfig::new(TRAJ_DIM, d).init(device),
            past: LinearConfig::new(NET_FRAME_DIM, d).init(device),
            noisy: LinearConfig::new(NET_FRAME_DIM, d).init(device),
            position: PositionalEncodingConfig::new(d).init(device),
            encoder: TransformerEncoderConfig::new(d, self.d_ff, self.heads, self.layers)
                .with_dropout(self.dropout)
                .init(device),
            out: LinearConfig::new(d, NET_FRAME_DIM).init(device),
        }
    }
}

impl Mdm {
    /// Tokens in a sequence: 1 + 1 + 45 + 10 + 45 = 102.
    pub const TOKENS: usize = 2 + FUTURE_FRAMES + PAST_FRAMES + FUTURE_FRAMES;

    /// Timestep embeddings `[b, d]` for the given integer steps.
    pub fn time_features(&self, steps: &[usize], device: &Device) -> Tensor<2> {
        let d = self.time_in.weight.val().dims()[0];
        let data: Vec<f32> = steps.iter().flat_map(|t| sinusoid(*t as f32, d)).collect();
        tensor2(data, steps.len(), d, device)
    }

    /// Predicts x̂_0, `[b, 45, 168]`, from x_t and the timestep features.
    pub fn forward(&self, x_t: Tensor<3>, time: Tensor<2>, c: &MdmCondition) -> Tensor<3> {
        let [b, _, _] = x_t.dims();
        let t = self
            .time_out
            .forward(silu(self.time_in.forward(time)))
            .unsqueeze_dim::<3>(1);
        let skill = self.skill.forward(c.skill.clone()).unsqueeze_dim::<3>(1);
        let tokens = Tensor::cat(
            vec![
                t,
                skill,
                self.trajectory.forward(c.trajectory.clone()),
                self.past.forward(c.past.clone()),
                self.noisy.forward(x_t),
            ],
            1,
        );
        let h = self
            .encoder
            .forward(TransformerEncoderInput::new(self.position.forward(tokens)));
        let d = h.dims()[2];
        self.out
            .forward(h.slice([0..b, Self::TOKENS - FUTURE_FRAMES..Self::TOKENS, 0..d]))
    }
}
