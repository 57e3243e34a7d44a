//! The trajectory generation model: a single-step "diffusion" transformer.
//!
//! Tokens: skill (1), past trajectory (10 × Linear 8→d), target point G
//! (1 × Linear 8→d), Gaussian noise (45 × Linear 8→d), plus a sinusoidal
//! positional encoding; output: the last 45 tokens × Linear d→8. No timestep
//! token: one forward pass from pure noise gives the future trajectory.

use crate::config::TgmConfig;
use burn::module::Module;
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Linear, LinearConfig, PositionalEncoding, PositionalEncodingConfig};
use burn::tensor::{Device, Tensor};
use smg_core::trajectory::TRAJ_DIM;
use smg_core::{Skill, FUTURE_FRAMES, PAST_FRAMES};

/// The trajectory model.
#[derive(Module, Debug)]
pub struct Tgm {
    pub(crate) skill: Linear,
    pub(crate) past: Linear,
    pub(crate) goal: Linear,
    pub(crate) noise: Linear,
    pub(crate) position: PositionalEncoding,
    pub(crate) encoder: TransformerEncoder,
    pub(crate) out: Linear,
}

/// Inputs of one TGM call (normalised trajectories).
pub struct TgmInput {
    /// One-hot skills, `[b, 6]`.
    pub skill: Tensor<2>,
    /// Past trajectory, `[b, 10, 8]`.
    pub past: Tensor<3>,
    /// Target point G, `[b, 8]`.
    pub goal: Tensor<2>,
    /// Gaussian noise, `[b, 45, 8]`.
    pub noise: Tensor<3>,
}

impl TgmConfig {
    /// Builds the model with fresh weights.
    pub fn init(&self, device: &Device) -> Tgm {
        let d = self.d_model;
        Tgm {
            skill: LinearConfig::new(Skill::COUNT, d).init(device),
            past: LinearConfig::new(TRAJ_DIM, d).init(device),
            goal: LinearConfig::new(TRAJ_DIM, d).init(device),
            noise: LinearConfig::new(TRAJ_DIM, d).init(device),
            position: PositionalEncodingConfig::new(d).init(device),
            encoder: TransformerEncoderConfig::new(d, self.d_ff, self.heads, self.layers)
                .with_dropout(self.dropout)
                .init(device),
            out: LinearConfig::new(d, TRAJ_DIM).init(device),
        }
    }
}

impl Tgm {
    /// Tokens in a sequence: 1 + 10 + 1 + 45 = 57.
    pub const TOKENS: usize = 1 + PAST_FRAMES + 1 + FUTURE_FRAMES;

    /// The future trajectory, `[b, 45, 8]` (normalised).
    pub fn forward(&self, x: TgmInput) -> Tensor<3> {
        let [b, _] = x.skill.dims();
        let skill = self.skill.forward(x.skill).unsqueeze_dim::<3>(1);
        let goal = self.goal.forward(x.goal).unsqueeze_dim::<3>(1);
        let tokens = Tensor::cat(
            vec![
                skill,
                self.past.forward(x.past),
                goal,
                self.noise.forward(x.noise),
            ],
            1,
        );
        let h = self
            .encoder
            .forward(TransformerEncoderInput::new(self.position.forward(tokens)));
        let d = h.dims()[2];
        let future = h.slice([0..b, Self::TOKENS - FUTURE_FRAMES..Self::TOKENS, 0..d]);
        self.out.forward(future)
    }
}
