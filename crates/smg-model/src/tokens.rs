//! Shared token helpers: sinusoidal embeddings and tensors from host data.

use burn::tensor::{Device, Tensor, TensorData};

/// A `[b, n]` float tensor from row-major host data.
pub fn tensor2(data: Vec<f32>, b: usize, n: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, [b, n]), device)
}

/// A `[b, s, n]` float tensor from row-major host data.
pub fn tensor3(data: Vec<f32>, b: usize, s: usize, n: usize, device: &Device) -> Tensor<3> {
    Tensor::from_data(TensorData::new(data, [b, s, n]), device)
}

/// Sinusoidal embedding of a scalar position (CAMDM/MDM timestep encoding):
/// `[sin(p·ω_0), cos(p·ω_0), sin(p·ω_1), …]` with ω_k = 10000^(−2k/d).
pub fn sinusoid(position: f32, d: usize) -> Vec<f32> {
    let mut out = vec![0.0; d];
    for k in 0..d / 2 {
        let w = (-(2.0 * k as f32 / d as f32) * 10000f32.ln()).exp();
        out[2 * k] = (position * w).sin();
        out[2 * k + 1] = (position * w).cos();
    }
    out
}

/// One-hot rows for skill indices.
pub fn one_hot(indices: &[usize], classes: usize) -> Vec<f32> {
    let mut out = vec![0.0; indices.len() * classes];
    for (i, &k) in indices.iter().enumerate() {
        if k < classes {
            out[i * classes + k] = 1.0;
        }
    }
    out
}
