//! Network configurations: the paper's values are the defaults.

use crate::weights::{ModelKind, StoredConfig};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

/// The trajectory generation model (paper §3.1, supplementary §A.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TgmConfig {
    /// Encoder layers (paper: 8).
    pub layers: usize,
    /// Attention heads (paper: 4).
    pub heads: usize,
    /// Model width (paper: 256).
    pub d_model: usize,
    /// Feed-forward width (paper: 1024).
    pub d_ff: usize,
    /// Dropout (paper: 0.1).
    pub dropout: f64,
}

impl Default for TgmConfig {
    fn default() -> Self {
        TgmConfig {
            layers: 8,
            heads: 4,
            d_model: 256,
            d_ff: 1024,
            dropout: 0.1,
        }
    }
}

/// The motion diffusion model (paper §3.2, supplementary §A.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MdmConfig {
    /// Encoder layers (paper: 4).
    pub layers: usize,
    /// Attention heads (paper: 4).
    pub heads: usize,
    /// Model width (paper: 256).
    pub d_model: usize,
    /// Feed-forward width (paper: 1024).
    pub d_ff: usize,
    /// Dropout (CAMDM: 0.1).
    pub dropout: f64,
    /// Denoising steps T (paper: 8; the official code: 4). 2–32 are supported.
    pub steps: usize,
    /// Probability of zeroing the past motion in training (official code: 0.15).
    pub past_dropout: f32,
    /// Largest standard deviation of the Gaussian noise added to the
    /// normalised past motion in training (per window, uniform in [0, this];
    /// 0: none, as in the paper). Files without it load with 0.
    #[serde(default)]
    pub past_noise: f32,
    /// Share of the training windows whose past is the model's own motion
    /// (scheduled sampling, `own_past.rs`; 0: none, as in the paper; the CPU
    /// trainer only). Files without it load with 0.
    #[serde(default)]
    pub own_past: f32,
    /// Denoising steps of those pasts' sampling (respaced). Files without it load with 2.
    #[serde(default = "two")]
    pub own_past_steps: usize,
    /// Probability of hiding the skill from the model in training (the null
    /// skill: an all-zero one-hot), so that sampling can contrast the skill
    /// with no skill (classifier-free guidance). 0: never, as in the paper;
    /// files without it load with 0.
    #[serde(default)]
    pub skill_dropout: f32,
}

fn two() -> usize {
    2
}

impl Default for MdmConfig {
    fn default() -> Self {
        MdmConfig {
            layers: 4,
            heads: 4,
            d_model: 256,
            d_ff: 1024,
            dropout: 0.1,
            steps: 8,
            past_dropout: 0.15,
            past_noise: 0.0,
            own_past: 0.0,
            own_past_steps: 2,
            skill_dropout: 0.0,
        }
    }
}

/// Why a transformer's sizes cannot be built: heads that do not divide the
/// width, zero sizes, or sizes far beyond any model of this project (a
/// damaged weights file must not make the loader allocate gigabytes or
/// stop on an assertion).
fn transformer_shape_error(
    layers: usize,
    heads: usize,
    d_model: usize,
    d_ff: usize,
) -> Option<String> {
    if !(1..=64).contains(&layers) {
        return Some(format!("{layers} layers (1–64 supported)"));
    }
    if !(1..=64).contains(&heads) || d_model == 0 || !d_model.is_multiple_of(heads) {
        return Some(format!(
            "{heads} heads for width {d_model} (the heads must divide the width)"
        ));
    }
    if d_model > 4096 || !(1..=16384).contains(&d_ff) {
        return Some(format!(
            "width {d_model}, feed-forward {d_ff} (at most 4096 and 16384)"
        ));
    }
    None
}

impl StoredConfig for TgmConfig {
    type Model = crate::Tgm;
    const KIND: ModelKind = ModelKind::Tgm;
    fn build(&self, device: &Device) -> crate::Tgm {
        self.init(device)
    }
    fn shape_error(&self) -> Option<String> {
        transformer_shape_error(self.layers, self.heads, self.d_model, self.d_ff).or_else(|| {
            (!(0.0..1.0).contains(&self.dropout)).then(|| format!("dropout {}", self.dropout))
        })
    }
}

impl StoredConfig for MdmConfig {
    type Model = crate::Mdm;
    const KIND: ModelKind = ModelKind::Mdm;
    fn build(&self, device: &Device) -> crate::Mdm {
        self.init(device)
    }
    fn shape_error(&self) -> Option<String> {
        transformer_shape_error(self.layers, self.heads, self.d_model, self.d_ff)
            .or_else(|| {
                (!(2..=32).contains(&self.steps))
                    .then(|| format!("{} denoising steps (2–32 supported)", self.steps))
            })
            .or_else(|| {
                (!(0.0..1.0).contains(&self.dropout)).then(|| format!("dropout {}", self.dropout))
            })
            .or_else(|| {
                (!(0.0..=1.0).contains(&self.past_dropout))
                    .then(|| format!("past dropout {}", self.past_dropout))
            })
            .or_else(|| {
                (!(0.0..=1.0).contains(&self.own_past) || !(1..=32).contains(&self.own_past_steps))
                    .then(|| {
                        format!(
                            "own past {} with {} steps (a share in [0, 1], 1–32 steps)",
                            self.own_past, self.own_past_steps
                        )
                    })
            })
            .or_else(|| {
                (!(0.0..=1.0).contains(&self.skill_dropout))
                    .then(|| format!("skill dropout {}", self.skill_dropout))
            })
            .or_else(|| {
                (!(0.0..=4.0).contains(&self.past_noise))
                    .then(|| format!("past noise {} (0–4 supported)", self.past_noise))
            })
    }
}

#[cfg(test)]
mod shape_tests {
    use super::*;

    #[test]
    fn the_paper_sizes_build_and_damaged_ones_are_named() {
        assert_eq!(TgmConfig::default().shape_error(), None);
        assert_eq!(MdmConfig::default().shape_error(), None);
        let bad_heads = TgmConfig {
            heads: 3,
            ..TgmConfig::default()
        };
        assert!(bad_heads.shape_error().is_some_and(|e| e.contains("heads")));
        let huge = MdmConfig {
            layers: 100_000,
            ..MdmConfig::default()
        };
        assert!(huge.shape_error().is_some_and(|e| e.contains("layers")));
        let steps = MdmConfig {
            steps: 1_000_000,
            ..MdmConfig::default()
        };
        assert!(steps.shape_error().is_some_and(|e| e.contains("steps")));
    }
}
