//! AdamW with per-tensor gradient-norm clipping and an exponential moving
//! average of the weights, on plain f32 tensors (burn's `AdamW` and
//! `GradientClipping::Norm` arithmetic: decoupled decay `θ ← θ(1 − lr·λ)`,
//! bias-corrected moments, ε added to `√v̂`).

/// AdamW's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamWSettings {
    /// First-moment decay.
    pub beta_1: f32,
    /// Second-moment decay.
    pub beta_2: f32,
    /// Added to `√v̂`.
    pub epsilon: f32,
    /// Decoupled weight decay λ.
    pub weight_decay: f32,
    /// Each tensor's gradient is scaled to at most this L2 norm (none if ∞).
    pub clip_norm: f32,
}

impl Default for AdamWSettings {
    /// burn's defaults: β = (0.9, 0.999), ε = 1e-5, λ = 1e-4, no clipping.
    fn default() -> Self {
        AdamWSettings {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-5,
            weight_decay: 1e-4,
            clip_norm: f32::INFINITY,
        }
    }
}

/// The optimizer's state: both moments of every tensor and the step count.
#[derive(Clone, Debug, PartialEq)]
pub struct AdamW {
    /// Settings.
    pub settings: AdamWSettings,
    /// First moments, one per tensor.
    pub moment_1: Vec<Vec<f32>>,
    /// Second moments, one per tensor.
    pub moment_2: Vec<Vec<f32>>,
    /// Steps taken.
    pub time: u32,
}

impl AdamW {
    /// Zero moments for tensors of these lengths.
    pub fn new(settings: AdamWSettings, lengths: &[usize]) -> AdamW {
        AdamW {
            settings,
            moment_1: lengths.iter().map(|n| vec![0.0; *n]).collect(),
            moment_2: lengths.iter().map(|n| vec![0.0; *n]).collect(),
            time: 0,
        }
    }

    /// One step at learning rate `lr` (gradients are clipped in place).
    ///
    /// Panics if the tensors do not match the state's.
    pub fn step(&mut self, lr: f64, params: Vec<&mut Vec<f32>>, grads: Vec<&mut Vec<f32>>) {
        assert_eq!(params.len(), self.moment_1.len(), "tensor count");
        let s = self.settings;
        self.time += 1;
        let t = self.time as i32;
        let c1 = 1.0 - s.beta_1.powi(t);
        let c2 = 1.0 - s.beta_2.powi(t);
        let decay = (1.0 - lr * s.weight_decay as f64) as f32;
        let lr = lr as f32;
        for (i, (p, g)) in params.into_iter().zip(grads).enumerate() {
            if s.clip_norm.is_finite() {
                let norm = g.iter().map(|v| v * v).sum::<f32>().sqrt();
                let coef = (s.clip_norm / (norm + f32::MIN_POSITIVE)).min(1.0);
                g.iter_mut().for_each(|v| *v *= coef);
            }
            let (m, v) = (&mut self.moment_1[i], &mut self.moment_2[i]);
            adamw_update(p, g, m, v, s, [c1, c2, decay, lr]);
        }
    }
}

crate::ops::multiversion! {
/// One tensor's AdamW update; `k = [1 − β₁ᵗ, 1 − β₂ᵗ, 1 − lr·λ, lr]`.
pub fn adamw_update(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], s: AdamWSettings, k: [f32; 4]) {
    let [c1, c2, decay, lr] = k;
    for (((pk, gk), mk), vk) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *mk = s.beta_1 * *mk + (1.0 - s.beta_1) * gk;
        *vk = s.beta_2 * *vk + (1.0 - s.beta_2) * gk * gk;
        let update = (*mk / c1) / ((*vk / c2).sqrt() + s.epsilon);
        *pk = *pk * decay - lr * update;
    }
}
}

/// Folds `current` into `average` as `every` steps of decay `decay`.
pub fn ema_update(average: Vec<&mut Vec<f32>>, current: Vec<&Vec<f32>>, decay: f32, every: usize) {
    let d = decay.powi(every as i32);
    for (a, c) in average.into_iter().zip(current) {
        for (x, y) in a.iter_mut().zip(c) {
            *x = d * *x + (1.0 - d) * y;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adamw_first_step_moves_each_weight_by_about_lr_against_the_gradient() {
        let mut opt = AdamW::new(
            AdamWSettings {
                weight_decay: 0.0,
                ..Default::default()
            },
            &[3],
        );
        let mut p = [vec![1.0f32, -2.0, 0.5]];
        let mut g = [vec![0.3f32, -4.0, 0.0]];
        opt.step(0.01, p.iter_mut().collect(), g.iter_mut().collect());
        assert!((p[0][0] - 0.99).abs() < 1e-4);
        assert!((p[0][1] + 1.99).abs() < 1e-4);
        assert_eq!(p[0][2], 0.5);
    }

    #[test]
    fn clipping_scales_a_tensor_to_the_norm() {
        let mut opt = AdamW::new(
            AdamWSettings {
                clip_norm: 1.0,
                weight_decay: 0.0,
                ..Default::default()
            },
            &[2],
        );
        let mut p = [vec![0.0f32; 2]];
        let mut g = [vec![3.0f32, 4.0]];
        opt.step(0.0, p.iter_mut().collect(), g.iter_mut().collect());
        assert!((g[0][0] - 0.6).abs() < 1e-6 && (g[0][1] - 0.8).abs() < 1e-6);
    }
}
