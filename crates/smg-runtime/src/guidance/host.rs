//! The contact loss with a hand-written backward pass (≈ 0.1 ms a guided step,
//! burn's autodiff ≈ 2 ms), the DSG step on host vectors, and the loss of planned
//! frames; the tests pin it to [`super::device`].

use super::{
    foot_ground_limits_m, guided_number, ContactLossParams, LastStepRadius, FOOT_JOINTS,
    MIN_GUIDED_OFFSET_M,
};
use crate::plan::PlannedFrame;
use glam::{Mat3, Vec3};
use smg_core::ball_decode::near_side_weight;
use smg_core::contact::ContactThresholds;
use smg_core::frame::{BallEstimate, BALL_REL, NET_FRAME_DIM, RELIABLE_WEIGHT, ROOT_POS};
use smg_core::skeleton::{chains_to, Skeleton, JOINT_COUNT, PARENTS};
use smg_core::FPS;

/// What the loss needs besides x̂₀: the normalisation and the skeleton.
#[derive(Clone, Debug)]
pub struct HostLoss {
    mean: Vec<f32>,
    std: Vec<f32>,
    offsets: [Vec3; JOINT_COUNT],
    /// Joints whose global rotation a foot position depends on.
    rotated: Vec<usize>,
    /// Joints whose position is needed: the feet and their ancestors.
    positioned: [bool; JOINT_COUNT],
}

/// A 6D rotation's matrix (rows b₁, b₂, b₃) with what its backward pass needs.
#[derive(Clone, Copy)]
struct Rot6 {
    a1: Vec3,
    a2: Vec3,
    l1: f32,
    u: Vec3,
    l2: f32,
    b1: Vec3,
    b2: Vec3,
    b3: Vec3,
}

impl Rot6 {
    fn new(d: &[f32]) -> Rot6 {
        let (a1, a2) = (Vec3::from_slice(&d[..3]), Vec3::from_slice(&d[3..6]));
        let l1 = (a1.length_squared() + 1e-8).sqrt();
        let b1 = a1 / l1;
        let u = a2 - b1 * b1.dot(a2);
        let l2 = (u.length_squared() + 1e-8).sqrt();
        let b2 = u / l2;
        Rot6 {
            a1,
            a2,
            l1,
            u,
            l2,
            b1,
            b2,
            b3: b1.cross(b2),
        }
    }

    /// The matrix with rows b₁, b₂, b₃.
    fn matrix(&self) -> Mat3 {
        Mat3::from_cols(self.b1, self.b2, self.b3).transpose()
    }

    /// ∂L/∂(a₁, a₂) from ∂L/∂R (R's rows b₁, b₂, b₃).
    fn backward(&self, d_r: Mat3) -> [Vec3; 2] {
        let d_rows = d_r.transpose(); // columns of the transpose = rows of dR
        let (mut db1, mut db2, db3) = (d_rows.x_axis, d_rows.y_axis, d_rows.z_axis);
        // b₃ = b₁ × b₂
        db1 += self.b2.cross(db3);
        db2 += db3.cross(self.b1);
        // b₂ = u / l₂
        let du = db2 / self.l2 - self.u * (self.u.dot(db2) / (self.l2 * self.l2 * self.l2));
        // u = a₂ − b₁ (b₁·a₂)
        let dot = self.b1.dot(self.a2);
        let da2 = du - self.b1 * self.b1.dot(du);
        db1 += -du * dot - self.a2 * self.b1.dot(du);
        // b₁ = a₁ / l₁
        let da1 = db1 / self.l1 - self.a1 * (self.a1.dot(db1) / (self.l1 * self.l1 * self.l1));
        [da1, da2]
    }
}

/// One frame's leg chains: rotations, global rotations and positions.
struct LegFk {
    local: [Option<Rot6>; JOINT_COUNT],
    global: [Mat3; JOINT_COUNT],
    position: [Vec3; JOINT_COUNT],
}

impl HostLoss {
    /// From the motion normalisation (≥ 168 values each) and the skeleton.
    pub fn new(mean: &[f32], std: &[f32], skeleton: &Skeleton) -> HostLoss {
        let (positioned, rotated) = chains_to(&FOOT_JOINTS);
        HostLoss {
            mean: mean[..NET_FRAME_DIM].to_vec(),
            std: std[..NET_FRAME_DIM].to_vec(),
            offsets: skeleton.offsets,
            rotated: (0..JOINT_COUNT).filter(|&j| rotated[j]).collect(),
            positioned,
        }
    }

    fn fk(&self, x: &[f32]) -> LegFk {
        let mut fk = LegFk {
            local: [None; JOINT_COUNT],
            global: [Mat3::IDENTITY; JOINT_COUNT],
            position: [Vec3::ZERO; JOINT_COUNT],
        };
        for &j in &self.rotated {
            fk.local[j] = Some(Rot6::new(&x[j * 6..j * 6 + 6]));
        }
        let root = Vec3::from_slice(&x[ROOT_POS..]);
        for j in (0..JOINT_COUNT).filter(|&j| self.positioned[j]) {
            let p = PARENTS[j];
            let local = fk.local[j].map_or(Mat3::IDENTITY, |r| r.matrix());
            if p < 0 {
                fk.position[j] = root;
                fk.global[j] = local;
            } else {
                let p = p as usize;
                fk.position[j] = fk.position[p] + fk.global[p] * self.offsets[j];
                fk.global[j] = fk.global[p] * local;
            }
        }
        fk
    }

    /// The loss (as the device version computes it) and ∂L/∂x̂₀ for a
    /// normalised prediction of `frames × 168` values.
    pub fn loss_and_gradient(
        &self,
        x0_normalised: &[f32],
        p: &ContactLossParams,
    ) -> (f32, Vec<f32>) {
        let n = NET_FRAME_DIM;
        let frames = x0_normalised.len() / n;
        let x: Vec<f32> = (0..frames * n)
            .map(|i| x0_normalised[i] * self.std[i % n] + self.mean[i % n])
            .collect();
        let fks: Vec<LegFk> = x.chunks_exact(n).map(|row| self.fk(row)).collect();
        let balls: Vec<(Vec3, f32, f32)> = x
            .chunks_exact(n)
            .map(|row| {
                let root = Vec3::from_slice(&row[ROOT_POS..]);
                let rel = Vec3::from_slice(&row[BALL_REL..]);
                let offset_m = rel.x.hypot(rel.z);
                let w = near_side_weight(offset_m);
                (root + rel / w, offset_m, w)
            })
            .collect();
        let mut loss = 0.0;
        let mut grad = vec![0.0f32; x.len()];
        for i in 1..frames.saturating_sub(1) {
            let (ball, offset_m, w) = balls[i];
            let reliable = offset_m >= MIN_GUIDED_OFFSET_M;
            if !reliable || !ball_turns([balls[i - 1].0, ball, balls[i + 1].0], p) {
                continue;
            }
            let (distance, index, weight) =
                nearest_foot(&fks[i].position, &fks[i - 1].position, ball, p);
            if distance <= p.contact_distance_m {
                continue;
            }
            loss += distance;
            let joint = FOOT_JOINTS[index];
            let diff = fks[i].position[joint] - ball;
            let d_pos = diff / (diff.length_squared() + 1e-8).sqrt() * weight;
            let row = &mut grad[i * n..(i + 1) * n];
            self.backward_foot(&fks[i], joint, d_pos, row);
            // ball = root + rel / ŵ, ŵ held constant (as the device detaches it)
            let d_ball = -d_pos;
            for a in 0..3 {
                row[ROOT_POS + a] += d_ball[a];
                row[BALL_REL + a] += d_ball[a] / w;
            }
        }
        for (i, g) in grad.iter_mut().enumerate() {
            *g *= if guided_number(i % n) {
                self.std[i % n]
            } else {
                0.0
            };
        }
        (loss, grad)
    }

    /// Adds ∂L/∂(6D rotations, root) of one frame, given ∂L/∂p for one foot joint.
    fn backward_foot(&self, fk: &LegFk, joint: usize, d_pos: Vec3, row: &mut [f32]) {
        let mut d_global = [Mat3::ZERO; JOINT_COUNT];
        // p_j = root + Σ_k G_parent(k) · o_k along the chain.
        let mut k = joint;
        while PARENTS[k] >= 0 {
            let parent = PARENTS[k] as usize;
            let o = self.offsets[k];
            d_global[parent] += Mat3::from_cols(d_pos * o.x, d_pos * o.y, d_pos * o.z);
            k = parent;
        }
        for a in 0..3 {
            row[ROOT_POS + a] += d_pos[a];
        }
        // G_m = G_parent(m) · R_m, from the leaves up.
        for m in (0..JOINT_COUNT).rev() {
            let Some(rot) = fk.local[m] else { continue };
            let dg = d_global[m];
            if dg == Mat3::ZERO {
                continue;
            }
            let r = rot.matrix();
            let d_local = if PARENTS[m] < 0 {
                dg
            } else {
                let parent = PARENTS[m] as usize;
                d_global[parent] += dg * r.transpose();
                fk.global[parent].transpose() * dg
            };
            let [da1, da2] = rot.backward(d_local);
            for a in 0..3 {
                row[m * 6 + a] += da1[a];
                row[m * 6 + 3 + a] += da2[a];
            }
        }
    }
}

/// Whether the ball's acceleration over three consecutive frames exceeds
/// τ_a (the loss's ĉ_b: the ball is being played).
fn ball_turns([before, now, after]: [Vec3; 3], p: &ContactLossParams) -> bool {
    ((after - now * 2.0 + before) * (FPS * FPS)).length() > p.accel_threshold_mps2
}

/// The nearest foot joint to `ball` (grounded ones count w_d times) as the device
/// loss picks it: weighted distance, index in [`FOOT_JOINTS`] and weight.
fn nearest_foot(
    now: &[Vec3; JOINT_COUNT],
    before: &[Vec3; JOINT_COUNT],
    ball: Vec3,
    p: &ContactLossParams,
) -> (f32, usize, f32) {
    let speed_limit = ContactThresholds::default().speed_m_per_frame;
    let mut best = (f32::INFINITY, 0, 1.0);
    for (index, (&j, &height)) in FOOT_JOINTS.iter().zip(&foot_ground_limits_m()).enumerate() {
        let grounded = now[j].y < height && (now[j] - before[j]).length() < speed_limit;
        let weight = if grounded { p.lifted_preference } else { 1.0 };
        let distance = ((now[j] - ball).length_squared() + 1e-8).sqrt() * weight;
        if index == 0 || distance < best.0 {
            best = (distance, index, weight);
        }
    }
    best
}

/// The contact loss of decoded planned frames (play coordinates), on frames
/// whose ball, and both neighbours', is controlled with a reliable weight.
pub fn planned_contact_loss(
    frames: &[PlannedFrame],
    skeleton: &Skeleton,
    p: &ContactLossParams,
) -> f32 {
    let joints: Vec<[Vec3; JOINT_COUNT]> = frames
        .iter()
        .map(|f| smg_core::forward_kinematics(skeleton, &f.pose).positions)
        .collect();
    let balls: Vec<Option<Vec3>> = frames
        .iter()
        .map(|f| match f.ball {
            BallEstimate::Controlled { position } if f.control_weight >= RELIABLE_WEIGHT => {
                Some(position)
            }
            _ => None,
        })
        .collect();
    (1..frames.len().saturating_sub(1))
        .filter_map(|i| {
            let three = [balls[i - 1]?, balls[i]?, balls[i + 1]?];
            if !ball_turns(three, p) {
                return None;
            }
            let d = nearest_foot(&joints[i], &joints[i - 1], three[1], p).0;
            (d > p.contact_distance_m).then_some(d)
        })
        .sum()
}

/// The DSG step of [`super::device::dsg_step`] on host vectors (one sample).
pub fn dsg_step(
    mean: &[f32],
    grad: &[f32],
    noise: Option<&[f32]>,
    sigma: f32,
    rate: f32,
    last_step: LastStepRadius,
) -> Vec<f32> {
    let n = mean.len() as f32;
    let r = n.sqrt() * sigma;
    let g_norm = grad.iter().map(|g| g * g).sum::<f32>().sqrt();
    let Some(z) = noise else {
        let radius = match last_step {
            LastStepRadius::Noise => 0.0,
            LastStepRadius::GuidedDims => {
                (grad.iter().filter(|g| **g != 0.0).count() as f32).sqrt() * sigma
            }
            LastStepRadius::Sphere => r,
        };
        if g_norm <= 1e-12 || radius == 0.0 {
            return mean.to_vec();
        }
        return (0..mean.len())
            .map(|i| mean[i] - grad[i] / g_norm * radius)
            .collect();
    };
    let sample = |i: usize| z[i] * sigma;
    if g_norm <= 1e-12 {
        return (0..mean.len()).map(|i| mean[i] + sample(i)).collect();
    }
    let d: Vec<f32> = (0..mean.len())
        .map(|i| sample(i) + (-grad[i] / g_norm * r - sample(i)) * rate)
        .collect();
    let d_norm = d.iter().map(|v| v * v).sum::<f32>().sqrt().max(1e-12);
    (0..d.len()).map(|i| mean[i] + d[i] / d_norm * r).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::device::{self, contact_loss, LossTensors};
    use burn::tensor::{Device, Tensor, TensorData};
    use smg_core::frame::CONTROL_WEIGHT;
    use smg_core::Rng;

    fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
    }

    fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max)
    }

    /// A prediction with plausible scales: unit-ish 6D rotations, a root at
    /// pelvis height, a ball near the feet that jumps around.
    fn prediction(rng: &mut Rng, frames: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let n = NET_FRAME_DIM;
        let mean: Vec<f32> = (0..n)
            .map(|c| match c {
                _ if c == ROOT_POS + 1 => 0.9,
                _ if c == CONTROL_WEIGHT => 0.6,
                0..144 if c % 6 == 0 || c % 6 == 4 => 1.0,
                _ => 0.0,
            })
            .collect();
        let std: Vec<f32> = (0..n)
            .map(|c| match c {
                0..144 => 0.3,
                _ if (BALL_REL..BALL_REL + 3).contains(&c) => 0.4,
                _ => 0.2,
            })
            .collect();
        let x: Vec<f32> = (0..frames * n).map(|_| rng.normal()).collect();
        (x, mean, std)
    }

    #[test]
    fn host_loss_and_gradient_match_burn_autodiff() {
        let dev = Device::flex();
        let skeleton = Skeleton::reference();
        let params = ContactLossParams::default();
        let mut rng = Rng::new(21);
        let (x, mean, std) = prediction(&mut rng, 45);
        let host = HostLoss::new(&mean, &std, &skeleton);
        let (loss, grad) = host.loss_and_gradient(&x, &params);
        let tensors = LossTensors::new(&mean, &std, &skeleton, &dev);
        let leaf = Tensor::<3>::from_data(TensorData::new(x.clone(), [1, 45, NET_FRAME_DIM]), &dev)
            .autodiff()
            .require_grad();
        let device_loss = contact_loss(leaf.clone(), &tensors, &params);
        let want_loss = to_vec(device_loss.clone())[0];
        let grads = device_loss.sum().backward();
        let want = to_vec(leaf.grad(&grads).unwrap());
        assert!(loss > 1.0, "no contact frames (loss {loss})");
        assert!(
            (loss - want_loss).abs() < 1e-3 * want_loss.max(1.0),
            "loss {loss} vs burn {want_loss}"
        );
        let scale = want.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        let worst = max_abs_diff(&grad, &want);
        assert!(worst < 1e-3 * scale, "gradient off by {worst} of {scale}");
    }

    #[test]
    fn host_dsg_matches_the_device_step() {
        let dev = Device::flex();
        let mut rng = Rng::new(5);
        let n = 45 * NET_FRAME_DIM;
        let v = |rng: &mut Rng| (0..n).map(|_| rng.normal()).collect::<Vec<f32>>();
        let (mean, grad, noise) = (v(&mut rng), v(&mut rng), v(&mut rng));
        let t = |d: &[f32]| {
            Tensor::<3>::from_data(TensorData::new(d.to_vec(), [1, 45, NET_FRAME_DIM]), &dev)
        };
        for noise in [Some(&noise[..]), None] {
            for last in [
                LastStepRadius::Noise,
                LastStepRadius::GuidedDims,
                LastStepRadius::Sphere,
            ] {
                let host = dsg_step(&mean, &grad, noise, 0.3, 0.5, last);
                let device = device::dsg_step(t(&mean), t(&grad), noise.map(t), 0.3, 0.5, last);
                let worst = max_abs_diff(&host, &to_vec(device));
                assert!(worst < 1e-4, "DSG ({last:?}) differs by {worst}");
            }
        }
        let zero = vec![0.0; mean.len()];
        let plain = dsg_step(&mean, &zero, None, 0.3, 0.5, LastStepRadius::Sphere);
        assert_eq!(plain, mean, "no gradient: the plain step");
    }
}
