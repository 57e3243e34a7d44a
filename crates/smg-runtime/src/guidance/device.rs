//! The contact loss and the DSG step as burn tensor operations (differentiable,
//! no read back to the host inside a replan).

use burn::tensor::{Device, Tensor, TensorData};
use smg_core::ball_decode::NEAR_SIDE_MIN_WEIGHT;
use smg_core::contact::ContactThresholds;
use smg_core::frame::{BALL_REL, NET_FRAME_DIM, ROOT_POS};
use smg_core::{CONTROL_RADIUS, FPS};
use smg_model::fk::{joint_positions, SkeletonOffsets};

use super::{
    foot_ground_limits_m, guided_number, ContactLossParams, LastStepRadius, FOOT_JOINTS,
    MIN_GUIDED_OFFSET_M,
};

/// Constant tensors the loss needs, built once per device.
#[derive(Clone, Debug)]
pub struct LossTensors {
    /// Motion mean `[1, 1, 168]`.
    pub mean: Tensor<3>,
    /// Motion std `[1, 1, 168]`.
    pub std: Tensor<3>,
    /// Skeleton offsets.
    pub offsets: SkeletonOffsets,
    /// Ground-height limits of the foot joints `[1, 1, 4]`.
    heights: Tensor<3>,
    /// 1 where guidance moves a number, 0 where it holds it (`guided_number`), `[1, 1, 168]`.
    guided: Tensor<3>,
}

impl LossTensors {
    /// Uploads the normalisation statistics (first 168 of the 174 numbers) and the skeleton.
    pub fn new(mean: &[f32], std: &[f32], skeleton: &smg_core::Skeleton, device: &Device) -> Self {
        let up = |v: &[f32], shape: [usize; 3]| {
            Tensor::<3>::from_data(TensorData::new(v.to_vec(), shape), device)
        };
        LossTensors {
            mean: up(&mean[..NET_FRAME_DIM], [1, 1, NET_FRAME_DIM]),
            std: up(&std[..NET_FRAME_DIM], [1, 1, NET_FRAME_DIM]),
            offsets: SkeletonOffsets::new(skeleton, device),
            heights: up(&foot_ground_limits_m(), [1, 1, 4]),
            guided: up(
                &(0..NET_FRAME_DIM)
                    .map(|c| if guided_number(c) { 1.0 } else { 0.0 })
                    .collect::<Vec<f32>>(),
                [1, 1, NET_FRAME_DIM],
            ),
        }
    }
}

fn slice3(t: &Tensor<3>, from: usize, to: usize) -> Tensor<3> {
    let [b, f, _] = t.dims();
    t.clone().slice([0..b, 0..f, from..to])
}

/// Per-sample contact loss `[b]` of normalised predictions `[b, 45, 168]`
/// (differentiable; the indicators are computed on detached values).
pub fn contact_loss(x0_normalised: Tensor<3>, k: &LossTensors, p: &ContactLossParams) -> Tensor<1> {
    let [b, f, _] = x0_normalised.dims();
    let x = x0_normalised * k.std.clone() + k.mean.clone();
    // The held numbers pass no gradient.
    let held = k.guided.clone().neg().add_scalar(1.0);
    let x = x.clone() * k.guided.clone() + x.detach() * held;
    let feet = joint_positions(x.clone(), &k.offsets, &FOOT_JOINTS); // [b, f, 4, 3]
    let root = slice3(&x, ROOT_POS, ROOT_POS + 3);
    let rel = slice3(&x, BALL_REL, BALL_REL + 3);
    // The ball over the w_b that agrees with b' on the near side
    // (`smg_core::ball_decode::near_side_weight`), not over the predicted w_b.
    let rd = rel.clone().detach();
    let offset = (slice3(&rd, 0, 1).powf_scalar(2.0) + slice3(&rd, 2, 3).powf_scalar(2.0)).sqrt();
    let reliable = offset
        .clone()
        .greater_equal_elem(MIN_GUIDED_OFFSET_M)
        .float();
    let w = (offset
        .mul_scalar(-4.0 / CONTROL_RADIUS)
        .add_scalar(1.0)
        .clamp_min(0.0)
        .sqrt())
    .add_scalar(1.0)
    .mul_scalar(0.5)
    .clamp_min(NEAR_SIDE_MIN_WEIGHT);
    let ball = root + rel / w; // [b, f, 3]

    // ĉ_b from the ball's second difference (frames 1..f−1), zero at the ends.
    let bd = ball.clone().detach();
    let frames = |r: std::ops::Range<usize>| bd.clone().slice([0..b, r, 0..3]);
    let acc = (frames(2..f) - frames(1..f - 1) * 2.0 + frames(0..f - 2)) * (FPS * FPS);
    let acc_norm = acc.powf_scalar(2.0).sum_dim(2).sqrt(); // [b, f−2, 1]
    let edge = Tensor::<3>::zeros([b, 1, 1], &x.device());
    let turns = acc_norm.greater_elem(p.accel_threshold_mps2).float();
    let hit = Tensor::cat(vec![edge.clone(), turns, edge], 1);
    let ball_contact = hit * reliable; // [b, f, 1]

    // Foot joints and their ground contact (official rule) on detached values.
    let fd = feet.clone().detach();
    let feet_at = |frames: std::ops::Range<usize>, axes: std::ops::Range<usize>| {
        fd.clone().slice([0..b, frames, 0..4, axes])
    };
    let height = feet_at(0..f, 1..2).reshape([b, f, 4]);
    let step = feet_at(1..f, 0..3) - feet_at(0..f - 1, 0..3);
    let squared_norm = |t: Tensor<4>| t.powf_scalar(2.0).sum_dim(3);
    let speed = squared_norm(step).sqrt().reshape([b, f - 1, 4]);
    let speed = Tensor::cat(vec![speed.clone().slice([0..b, 0..1, 0..4]), speed], 1);
    let speed_limit = ContactThresholds::default().speed_m_per_frame;
    let grounded = height.lower(k.heights.clone()).float() * speed.lower_elem(speed_limit).float();

    let diff = feet - ball.unsqueeze_dim::<4>(2);
    let dist = (squared_norm(diff) + 1e-8).sqrt().reshape([b, f, 4]);
    let weighted = dist * (grounded * (p.lifted_preference - 1.0)).add_scalar(1.0);
    let d = weighted.min_dim(2); // [b, f, 1]
    let contact_distance = p.contact_distance_m;
    let far = d.clone().detach().greater_elem(contact_distance).float();
    (d * far * ball_contact).sum_dim(2).sum_dim(1).reshape([b])
}

/// The DSG step: with r = √n·σ, d* = −r·g/‖g‖, d_sample = σ·z,
/// d = d_sample + w_r·(d* − d_sample): x_{t−1} = mean + r·d/‖d‖ (norms per
/// sample); mean + σ·z for a zero gradient. Without `noise` (the last step,
/// which adds none) the step is mean − radius·g/‖g‖ with the radius
/// `last_step` picks ([`LastStepRadius`]; docs/results.md, "Contact
/// guidance's last step").
pub fn dsg_step(
    mean: Tensor<3>,
    grad: Tensor<3>,
    noise: Option<Tensor<3>>,
    sigma: f32,
    rate: f32,
    last_step: LastStepRadius,
) -> Tensor<3> {
    let [_, f, c] = mean.dims();
    let n = (f * c) as f32;
    let r = n.sqrt() * sigma;
    let norm = |t: Tensor<3>| t.powf_scalar(2.0).sum_dim(2).sum_dim(1); // [b, 1, 1] of squared norms
    let g_norm = norm(grad.clone()).sqrt();
    let has_grad = g_norm.clone().greater_elem(1e-12).float();
    let Some(z) = noise else {
        let unit = grad.clone() / g_norm.clamp_min(1e-12) * has_grad;
        return match last_step {
            LastStepRadius::Noise => mean,
            // √n_g·σ over the n_g numbers the loss depends on.
            LastStepRadius::GuidedDims => {
                let n_g = grad.abs().greater_elem(0.0).float().sum_dim(2).sum_dim(1);
                mean - unit * (n_g.sqrt() * sigma)
            }
            LastStepRadius::Sphere => mean - unit * r,
        };
    };
    let d_star = grad / g_norm.clamp_min(1e-12) * (-r);
    let d_sample = z * sigma;
    let d = d_sample.clone() + (d_star - d_sample.clone()) * rate;
    let d_norm = norm(d.clone()).sqrt().clamp_min(1e-12);
    let guided = mean.clone() + d / d_norm * r;
    let plain = mean + d_sample;
    guided * has_grad.clone() + plain * (has_grad.neg().add_scalar(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Distribution, TensorData};

    fn vec(t: Tensor<3>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    fn normal(dev: &Device) -> Tensor<3> {
        Tensor::random([1, 45, 168], Distribution::Normal(0.0, 1.0), dev)
    }

    #[test]
    fn dsg_keeps_the_step_on_the_sphere() {
        let dev = Device::flex();
        let (mean, grad, z) = (normal(&dev), normal(&dev), normal(&dev));
        for (sigma, noise) in [(0.3f32, &z), (0.05, &z)] {
            let x = dsg_step(
                mean.clone(),
                grad.clone(),
                Some(noise.clone()),
                sigma,
                0.5,
                LastStepRadius::Noise,
            );
            let d: f32 = vec(x - mean.clone())
                .iter()
                .map(|v| v * v)
                .sum::<f32>()
                .sqrt();
            let want = (45.0f32 * 168.0).sqrt() * sigma;
            assert!((d - want).abs() < 1e-3 * want, "‖x − mean‖ {d} vs {want}");
        }
    }

    #[test]
    fn dsg_moves_against_the_gradient() {
        let dev = Device::flex();
        let mean = Tensor::<3>::zeros([1, 45, 168], &dev);
        let (grad, z) = (normal(&dev), normal(&dev));
        let x = dsg_step(
            mean.clone(),
            grad.clone(),
            Some(z.clone()),
            0.1,
            0.5,
            LastStepRadius::Noise,
        );
        let dot = |a: Tensor<3>| -> f32 {
            vec(a)
                .iter()
                .zip(vec(grad.clone()))
                .map(|(a, b)| a * b)
                .sum()
        };
        // Against the gradient, further than the noise alone goes.
        assert!(dot(x) < dot(z * 0.1) - 1.0);
    }

    #[test]
    fn the_last_step_moves_by_a_noise_norm_over_the_guided_dimensions_only() {
        let dev = Device::flex();
        let mean = normal(&dev);
        // A gradient on 100 of the 7 560 numbers, as the contact loss's is sparse.
        let mut g = vec![0.0f32; 45 * 168];
        for (k, v) in g.iter_mut().step_by(75).enumerate() {
            *v = if k % 2 == 0 { 1.0 } else { -2.0 };
        }
        let count = g.iter().filter(|v| **v != 0.0).count() as f32;
        let grad = Tensor::<3>::from_data(TensorData::new(g.clone(), [1, 45, 168]), &dev);
        let last = LastStepRadius::GuidedDims;
        let unmoved = vec(dsg_step(
            mean.clone(),
            grad.clone(),
            None,
            0.18,
            0.5,
            LastStepRadius::Noise,
        ) - mean.clone());
        assert!(
            unmoved.iter().all(|v| *v == 0.0),
            "the official radius: the mean"
        );
        let step = vec(dsg_step(mean.clone(), grad, None, 0.18, 0.5, last) - mean);
        let norm = step.iter().map(|v| v * v).sum::<f32>().sqrt();
        let want = count.sqrt() * 0.18;
        assert!(
            (norm - want).abs() < 1e-3 * want,
            "‖step‖ {norm} vs √n_g·σ {want}"
        );
        let mut off_support = step.iter().zip(&g).filter(|(_, g)| **g == 0.0);
        assert!(
            off_support.all(|(s, _)| *s == 0.0),
            "only the guided numbers move"
        );
        assert!(step.iter().zip(&g).map(|(s, g)| s * g).sum::<f32>() < 0.0);
    }

    #[test]
    fn zero_gradient_is_the_plain_step() {
        let dev = Device::flex();
        let (mean, z) = (normal(&dev), normal(&dev));
        let zero = || Tensor::zeros([1, 45, 168], &dev);
        for (noise, want, tol) in [
            (Some(z.clone()), mean.clone() + z * 0.3, 1e-5),
            (None, mean.clone(), 1e-6),
        ] {
            let x = dsg_step(
                mean.clone(),
                zero(),
                noise,
                0.3,
                0.5,
                LastStepRadius::Sphere,
            );
            let e = vec(x - want).iter().fold(0.0f32, |m, v| m.max(v.abs()));
            assert!(e < tol, "no gradient: the plain step");
        }
    }
}
