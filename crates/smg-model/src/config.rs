//! Network configurations: the paper's values are the defaults.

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
        }
    }
}
