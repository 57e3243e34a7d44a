//! The skill classifier behind FID and skill accuracy (CAMDM's evaluator
//! architecture): two Conv1d blocks over 60-frame windows of joint
//! positions (relative to the window's first ground frame: root-relative and
//! facing-aligned) → 1024 → 512 features → 6 skills.

use burn::module::Module;
use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::pool::{MaxPool1d, MaxPool1dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig1d};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use glam::Vec3;
use smg_core::{GroundFrame, Skill, JOINT_COUNT};

/// Frames per classified window.
pub const WINDOW: usize = 60;
/// Input channels: 24 joints × xyz.
pub const CHANNELS: usize = JOINT_COUNT * 3;
/// Feature dimension used for FID.
pub const FEATURES: usize = 512;

/// The classifier.
#[derive(Module, Debug)]
pub struct SkillClassifier {
    conv1: Conv1d,
    conv2: Conv1d,
    pool: MaxPool1d,
    fc1: Linear,
    fc2: Linear,
    out: Linear,
}

/// Builds a fresh classifier.
pub fn init(device: &Device) -> SkillClassifier {
    SkillClassifier {
        conv1: Conv1dConfig::new(CHANNELS, 128, 5)
            .with_padding(PaddingConfig1d::Explicit(2, 2))
            .init(device),
        conv2: Conv1dConfig::new(128, 128, 5)
            .with_padding(PaddingConfig1d::Explicit(2, 2))
            .init(device),
        pool: MaxPool1dConfig::new(2).with_stride(2).init(),
        fc1: LinearConfig::new(128 * (WINDOW / 4), 1024).init(device),
        fc2: LinearConfig::new(1024, FEATURES).init(device),
        out: LinearConfig::new(FEATURES, Skill::COUNT).init(device),
    }
}

impl SkillClassifier {
    /// Features `[b, 512]` of windows `[b, 72, 60]`.
    pub fn features(&self, x: Tensor<3>) -> Tensor<2> {
        let h = self.pool.forward(relu(self.conv1.forward(x)));
        let h = self.pool.forward(relu(self.conv2.forward(h)));
        let [b, c, l] = h.dims();
        let h = relu(self.fc1.forward(h.reshape([b, c * l])));
        relu(self.fc2.forward(h))
    }

    /// Skill logits `[b, 6]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<2> {
        self.out.forward(self.features(x))
    }
}

/// One window as the classifier's input (channel-major, 72 × 60), from 60
/// frames of joint positions and the roots' ground frames.
pub fn window_input(joints: &[[Vec3; JOINT_COUNT]], first: &GroundFrame) -> Vec<f32> {
    let mut out = vec![0.0f32; CHANNELS * WINDOW];
    for (t, frame) in joints.iter().take(WINDOW).enumerate() {
        for (j, p) in frame.iter().enumerate() {
            let l = first.to_local_point(*p);
            for (k, v) in [l.x, l.y, l.z].into_iter().enumerate() {
                out[(j * 3 + k) * WINDOW + t] = v;
            }
        }
    }
    out
}

/// Inputs to a batch tensor `[b, 72, 60]`.
pub fn batch(inputs: &[Vec<f32>], device: &Device) -> Tensor<3> {
    let data: Vec<f32> = inputs.iter().flatten().copied().collect();
    Tensor::from_data(
        TensorData::new(data, [inputs.len(), CHANNELS, WINDOW]),
        device,
    )
}
