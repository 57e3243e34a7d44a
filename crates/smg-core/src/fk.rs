//! Forward kinematics.

use crate::skeleton::{Skeleton, JOINT_COUNT, PARENTS};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// A body pose: root (pelvis) world position and the local rotation of every
/// joint relative to its parent (joint 0's is its world rotation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// World position of the pelvis joint.
    pub root: Vec3,
    /// Local joint rotations.
    pub rotations: [Quat; JOINT_COUNT],
}

impl Pose {
    /// The rest pose with the pelvis at `root`.
    pub fn rest(root: Vec3) -> Self {
        Pose {
            root,
            rotations: [Quat::IDENTITY; JOINT_COUNT],
        }
    }
}

/// Global positions and rotations of every joint.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalPose {
    /// Joint world positions.
    pub positions: [Vec3; JOINT_COUNT],
    /// Joint world rotations.
    pub rotations: [Quat; JOINT_COUNT],
}

/// Forward kinematics: p_j = p_parent + R_parent · offset_j, R_j = R_parent · r_j.
pub fn forward_kinematics(skeleton: &Skeleton, pose: &Pose) -> GlobalPose {
    let mut g = GlobalPose {
        positions: [pose.root; JOINT_COUNT],
        rotations: pose.rotations,
    };
    for j in 0..JOINT_COUNT {
        if let Ok(p) = usize::try_from(PARENTS[j]) {
            g.positions[j] = g.positions[p] + g.rotations[p] * skeleton.offsets[j];
            g.rotations[j] = g.rotations[p] * pose.rotations[j];
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::joint::*;
    use std::f32::consts::FRAC_PI_2;

    #[test]
    fn rest_pose_matches_rest_positions() {
        let s = Skeleton::reference();
        let g = forward_kinematics(&s, &Pose::rest(s.offsets[0]));
        let r = s.rest_positions();
        assert!(g.positions.iter().zip(r).all(|(p, r)| p.distance(r) < 1e-6));
    }

    #[test]
    fn hand_computed_pose() {
        // The real skeleton, pelvis yawed 90°, left hip flexed 90° (leg forward).
        let s = Skeleton::reference();
        let mut pose = Pose::rest(Vec3::new(1.0, 1.0, 2.0));
        pose.rotations[PELVIS] = Quat::from_rotation_y(FRAC_PI_2);
        pose.rotations[L_HIP] = Quat::from_rotation_x(-FRAC_PI_2);
        let g = forward_kinematics(&s, &pose);
        // Hip offset (x, y, z) rotated by yaw 90°: (z, y, −x).
        let o = s.offsets[L_HIP];
        let hip = Vec3::new(1.0, 1.0, 2.0) + Vec3::new(o.z, o.y, -o.x);
        assert!((g.positions[L_HIP] - hip).length() < 1e-5);
        // Knee offset is mostly −Y; flexing −90° about X maps −Y to +Z, then the yaw maps +Z to +X.
        let k = s.offsets[L_KNEE];
        // R_x(−90°)·(x, y, z) = (x, z, −y).
        let rx = Quat::from_rotation_x(-FRAC_PI_2) * k;
        assert!((rx - Vec3::new(k.x, k.z, -k.y)).length() < 1e-5);
        let expected_knee = hip + Quat::from_rotation_y(FRAC_PI_2) * rx;
        assert!((g.positions[L_KNEE] - expected_knee).length() < 1e-5);
        // The thigh now points along +X in the world (forward after the yaw), roughly horizontal.
        let thigh = g.positions[L_KNEE] - g.positions[L_HIP];
        assert!(thigh.x > 0.9 * s.thigh() && thigh.y.abs() < 0.05);
        // The right leg is untouched: its ankle is (nearly) straight below its hip.
        let d = g.positions[R_ANKLE] - g.positions[R_HIP];
        assert!(glam::Vec2::new(d.x, d.z).length() < 0.04 && d.y < -0.8);
    }
}
