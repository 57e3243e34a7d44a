//! Training losses with the paper's and the official code's weights.
//!
//! | term | paper | official code (default here) |
//! |---|---|---|
//! | MDM simple (x̂_0 MSE) | 1 | 5 |
//! | MDM data velocity | – | 10 |
//! | FK position | 1 | 1 |
//! | FK velocity | 1 | 2 |
//! | foot contact | 1 | 1 |
//! | ball acceleration without a touch (mean \|a\| in m/s², scaled by 0.1) | – | 0.1 |
//! | ball slots x̂_0 MSE (this project's fine-tune, `configs/mdm_finetune.json`) | – | 0 (20 in the fine-tune) |
//! | TGM reconstruction, velocity | 1, 1 | 1, 1 |

use crate::fk::forward_kinematics;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};
use smg_core::frame::{BALL_REL, CONTROL_WEIGHT, ROOT_POS};
use smg_core::{NormStats, Skeleton};

/// Loss weights of the motion model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MdmLossWeights {
    /// x̂_0 reconstruction.
    pub simple: f32,
    /// Frame-to-frame differences of x̂_0.
    pub data_velocity: f32,
    /// FK joint positions.
    pub position: f32,
    /// FK joint velocities.
    pub velocity: f32,
    /// Foot joints still while labelled in ground contact.
    pub foot: f32,
    /// Horizontal ball acceleration in frames no foot touches it.
    pub ball_acceleration: f32,
    /// Extra x̂_0 MSE on the ball slots (position relative to the root, and
    /// the control weight), which the other terms barely see: 4 of 168 numbers.
    #[serde(default)]
    pub ball: f32,
}

impl MdmLossWeights {
    /// The official code's weights.
    pub fn official() -> Self {
        MdmLossWeights {
            simple: 5.0,
            data_velocity: 10.0,
            position: 1.0,
            velocity: 2.0,
            foot: 1.0,
            ball_acceleration: 0.1,
            ball: 0.0,
        }
    }
    /// The paper's weights.
    pub fn paper() -> Self {
        MdmLossWeights {
            simple: 1.0,
            data_velocity: 0.0,
            position: 1.0,
            velocity: 1.0,
            foot: 1.0,
            ball_acceleration: 0.0,
            ball: 0.0,
        }
    }
}

impl Default for MdmLossWeights {
    fn default() -> Self {
        MdmLossWeights::official()
    }
}

/// The terms of one loss evaluation (host values) and the weighted total.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LossParts {
    /// Weighted sum.
    pub total: f32,
    /// Named unweighted terms.
    pub terms: Vec<(String, f32)>,
}

fn mse<const D: usize>(a: Tensor<D>, b: Tensor<D>) -> Tensor<1> {
    (a - b).powf_scalar(2.0).mean()
}

fn diff_time<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let dims = x.dims();
    let f = dims[1];
    let mut lo = dims.map(|d| 0..d);
    let mut hi = lo.clone();
    lo[1] = 0..f - 1;
    hi[1] = 1..f;
    x.clone().slice(hi) - x.slice(lo)
}

/// Normalisation constants as `[1, 1, n]` tensors for the first `n` features.
pub fn norm_tensors(stats: &NormStats, n: usize, device: &Device) -> (Tensor<3>, Tensor<3>) {
    let m = Tensor::from_data(TensorData::new(stats.mean[..n].to_vec(), [1, 1, n]), device);
    let s = Tensor::from_data(TensorData::new(stats.std[..n].to_vec(), [1, 1, n]), device);
    (m, s)
}

/// TGM loss: reconstruction + velocity (weights 1, 1) on normalised trajectories.
pub fn tgm_loss(pred: Tensor<3>, target: Tensor<3>) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let recon = mse(pred.clone(), target.clone());
    let vel = mse(diff_time(pred), diff_time(target));
    (recon.clone() + vel.clone(), recon, vel)
}

/// The MDM loss of normalised predictions and targets `[b, 45, 168]`, with
/// ground-truth contacts `[b, 45, 6]`. Returns the weighted total and its terms
/// (as tensors, to read back only when logging).
pub fn mdm_loss(
    pred: Tensor<3>,
    target: Tensor<3>,
    contacts: Tensor<3>,
    norm: &(Tensor<3>, Tensor<3>),
    skeleton: &Skeleton,
    w: &MdmLossWeights,
    device: &Device,
) -> (Tensor<1>, Vec<(&'static str, Tensor<1>)>) {
    let [b, f, _] = pred.dims();
    let simple = mse(pred.clone(), target.clone());
    let ball_slots = |x: &Tensor<3>| {
        Tensor::cat(
            vec![
                x.clone().slice([0..b, 0..f, BALL_REL..BALL_REL + 3]),
                x.clone()
                    .slice([0..b, 0..f, CONTROL_WEIGHT..CONTROL_WEIGHT + 1]),
            ],
            2,
        )
    };
    let ball_data = mse(ball_slots(&pred), ball_slots(&target));
    let data_vel = mse(diff_time(pred.clone()), diff_time(target.clone()));
    let den_p = pred * norm.1.clone() + norm.0.clone();
    let den_t = target * norm.1.clone() + norm.0.clone();
    let fk_p = forward_kinematics(den_p.clone(), skeleton, device);
    let fk_t = forward_kinematics(den_t.clone(), skeleton, device);
    let pos = mse(fk_p.clone(), fk_t.clone());
    let vel = mse(diff_time(fk_p.clone()), diff_time(fk_t));
    // Foot joints (ankles 7, 8; feet 10, 11) still where labelled in ground contact.
    let feet = Tensor::cat(
        vec![7usize, 8, 10, 11]
            .into_iter()
            .map(|j| fk_p.clone().slice([0..b, 0..f, j..j + 1, 0..3]))
            .collect(),
        2,
    );
    let foot_vel = diff_time(feet)
        .powf_scalar(2.0)
        .sum_dim(3)
        .reshape([b, f - 1, 4]);
    let mask = contacts.clone().slice([0..b, 0..f - 1, 0..4]);
    let foot = (foot_vel * mask).mean();
    // Ball: reference-frame position from the predicted b' over the data's
    // w_b; penalise horizontal acceleration (m/s²) where no foot touches it and
    // the ball is controlled. (Over the *predicted* w_b, clamped at 0.2, the
    // loss taught the shipped MDM to park its w_b just under the clamp, where
    // the division stops passing gradient: w_b ≈ 0.19 whatever the ball did.)
    let root = den_p.clone().slice([0..b, 0..f, ROOT_POS..ROOT_POS + 3]);
    let rel = den_p.clone().slice([0..b, 0..f, BALL_REL..BALL_REL + 3]);
    let wb = den_t
        .clone()
        .slice([0..b, 0..f, CONTROL_WEIGHT..CONTROL_WEIGHT + 1])
        .clamp(0.2, 1.0);
    let ball = root + rel / wb;
    let acc = diff_time(diff_time(ball)).mul_scalar(900.0);
    let acc_h = Tensor::cat(
        vec![
            acc.clone().slice([0..b, 0..f - 2, 0..1]),
            acc.slice([0..b, 0..f - 2, 2..3]),
        ],
        2,
    )
    .powf_scalar(2.0)
    .sum_dim(2);
    let no_touch = contacts
        .slice([0..b, 1..f - 1, 4..6])
        .sum_dim(2)
        .neg()
        .add_scalar(1.0)
        .clamp(0.0, 1.0);
    let controlled = den_t
        .slice([0..b, 1..f - 1, CONTROL_WEIGHT..CONTROL_WEIGHT + 1])
        .greater_elem(0.05)
        .float();
    // |a| (m/s²) rather than a²: early predictions make a² explode through 1/w_b.
    let ball_acc = (acc_h.add_scalar(1e-6).sqrt() * no_touch * controlled)
        .mean()
        .mul_scalar(0.1);
    let total = simple.clone().mul_scalar(w.simple)
        + data_vel.clone().mul_scalar(w.data_velocity)
        + pos.clone().mul_scalar(w.position)
        + vel.clone().mul_scalar(w.velocity)
        + foot.clone().mul_scalar(w.foot)
        + ball_acc.clone().mul_scalar(w.ball_acceleration)
        + ball_data.clone().mul_scalar(w.ball);
    (
        total,
        vec![
            ("simple", simple),
            ("data_vel", data_vel),
            ("fk_pos", pos),
            ("fk_vel", vel),
            ("foot", foot),
            ("ball_acc", ball_acc),
            ("ball", ball_data),
        ],
    )
}
