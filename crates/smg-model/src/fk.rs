//! Differentiable forward kinematics in burn, on the skeleton of `smg-core`.

use burn::tensor::{Device, Tensor, TensorData};
use smg_core::frame::ROOT_POS;
use smg_core::skeleton::{chains_to, Skeleton, JOINT_COUNT, PARENTS};

/// Rotation matrices (rows b1, b2, b3) from 6D, `[n, 6] → [n, 3, 3]`.
pub fn rot6d_to_matrix(d: Tensor<2>) -> Tensor<3> {
    let n = d.dims()[0];
    let a1 = d.clone().slice([0..n, 0..3]);
    let a2 = d.slice([0..n, 3..6]);
    let normalize = |v: Tensor<2>| {
        let len = (v.clone().powf_scalar(2.0).sum_dim(1) + 1e-8).sqrt();
        v / len
    };
    let b1 = normalize(a1);
    let dot = (b1.clone() * a2.clone()).sum_dim(1);
    let b2 = normalize(a2 - b1.clone() * dot);
    let b3 = cross(b1.clone(), b2.clone());
    Tensor::stack(vec![b1, b2, b3], 1)
}

/// Row-wise cross product of `[n, 3]` tensors.
pub fn cross(a: Tensor<2>, b: Tensor<2>) -> Tensor<2> {
    let n = a.dims()[0];
    let c = |t: &Tensor<2>, k: usize| t.clone().slice([0..n, k..k + 1]);
    let x = c(&a, 1) * c(&b, 2) - c(&a, 2) * c(&b, 1);
    let y = c(&a, 2) * c(&b, 0) - c(&a, 0) * c(&b, 2);
    let z = c(&a, 0) * c(&b, 1) - c(&a, 1) * c(&b, 0);
    Tensor::cat(vec![x, y, z], 1)
}

/// The skeleton's bone offsets as one device tensor `[24, 3]`, uploaded once.
#[derive(Clone, Debug)]
pub struct SkeletonOffsets {
    offsets: Tensor<2>,
}

impl SkeletonOffsets {
    /// Uploads the offsets of `skeleton` to `device`.
    pub fn new(skeleton: &Skeleton, device: &Device) -> Self {
        let data = skeleton.offsets.map(|o| o.to_array()).concat();
        SkeletonOffsets {
            offsets: Tensor::<2>::from_data(TensorData::new(data, [JOINT_COUNT, 3]), device),
        }
    }
}

/// Joint positions `[b, f, 24, 3]` of denormalised frames `[b, f, ≥147]` (6D
/// rotations in slots 0–23, the root position in slot 24).
pub fn forward_kinematics(frames: Tensor<3>, skeleton: &Skeleton, device: &Device) -> Tensor<4> {
    let all: Vec<usize> = (0..JOINT_COUNT).collect();
    joint_positions(frames, &SkeletonOffsets::new(skeleton, device), &all)
}

/// Positions of the `wanted` joints, `[b, f, wanted.len(), 3]`, from denormalised
/// frames `[b, f, ≥ 147]`, computing only the chains from the root to them.
pub fn joint_positions(
    frames: Tensor<3>,
    offsets: &SkeletonOffsets,
    wanted: &[usize],
) -> Tensor<4> {
    let [b, f, w] = frames.dims();
    let n = b * f;
    let (needs_position, needs_rotation) = chains_to(wanted);
    let rotated: Vec<usize> = (0..JOINT_COUNT).filter(|&j| needs_rotation[j]).collect();
    let flat = frames.reshape([n, w]);
    let sixd = rotated
        .iter()
        .map(|&j| flat.clone().slice([0..n, j * 6..j * 6 + 6]));
    let sixd = Tensor::cat(sixd.collect(), 1);
    let rots =
        rot6d_to_matrix(sixd.reshape([n * rotated.len(), 6])).reshape([n, rotated.len(), 3, 3]);
    let root = flat.slice([0..n, ROOT_POS..ROOT_POS + 3]);
    let mut globals: Vec<Option<Tensor<3>>> = vec![None; JOINT_COUNT];
    let mut positions: Vec<Option<Tensor<2>>> = vec![None; JOINT_COUNT];
    let bones = &offsets.offsets;
    for j in 0..JOINT_COUNT {
        if !needs_position[j] {
            continue;
        }
        let local = rotated.iter().position(|&r| r == j).map(|i| {
            rots.clone()
                .slice([0..n, i..i + 1, 0..3, 0..3])
                .reshape([n, 3, 3])
        });
        if PARENTS[j] < 0 {
            positions[j] = Some(root.clone());
            globals[j] = local;
            continue;
        }
        let p = PARENTS[j] as usize;
        let parent_rot = globals[p].clone().expect("parents come first");
        let offset = bones.clone().slice([j..j + 1, 0..3]).reshape([1, 1, 3]);
        let offset = (parent_rot.clone() * offset).sum_dim(2).reshape([n, 3]);
        positions[j] = Some(positions[p].clone().expect("parents come first") + offset);
        globals[j] = local.map(|l| parent_rot.matmul(l));
    }
    let out = wanted
        .iter()
        .map(|&j| positions[j].clone().expect("wanted joints are computed"));
    Tensor::stack::<3>(out.collect(), 1).reshape([b, f, wanted.len(), 3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};
    use smg_core::fk::{forward_kinematics as fk_ref, Pose};
    use smg_core::frame::{encode, FRAME_DIM};
    use smg_core::{FrameState, GroundFrame, Rng};

    #[test]
    fn matches_the_reference_fk() {
        let device = Device::flex();
        let skel = Skeleton::reference();
        let mut rng = Rng::new(3);
        let mut rows = Vec::new();
        let mut want = Vec::new();
        for _ in 0..4 {
            let mut pose = Pose::rest(Vec3::new(rng.normal(), 0.9, rng.normal()));
            for r in pose.rotations.iter_mut() {
                let axis = Vec3::new(rng.normal(), rng.normal(), rng.normal());
                *r = Quat::from_scaled_axis(axis * 0.5);
            }
            let f = FrameState {
                pose: pose.clone(),
                ball_position: Vec3::ZERO,
                ball_velocity: Vec3::ZERO,
                ball_rotation: Quat::IDENTITY,
                contacts: Default::default(),
            };
            rows.extend(encode(&f, &GroundFrame::WORLD, true));
            want.push(fk_ref(&skel, &pose).positions);
        }
        let t =
            || Tensor::<3>::from_data(TensorData::new(rows.clone(), [2, 2, FRAME_DIM]), &device);
        let all: Vec<usize> = (0..JOINT_COUNT).collect();
        let feet = [7, 8, 10, 11];
        let offsets = SkeletonOffsets::new(&skel, &device);
        for (got, joints) in [
            (forward_kinematics(t(), &skel, &device), &all[..]),
            (joint_positions(t(), &offsets, &feet), &feet[..]),
        ] {
            let got = got.into_data().try_to_vec::<f32>().unwrap();
            for (i, w) in want.iter().enumerate() {
                for (k, &j) in joints.iter().enumerate() {
                    let at = (i * joints.len() + k) * 3;
                    let (g, w) = (Vec3::from_slice(&got[at..at + 3]), w[j]);
                    assert!(g.distance(w) < 1e-4, "frame {i} joint {j}: {g} vs {w}");
                }
            }
        }
    }
}
