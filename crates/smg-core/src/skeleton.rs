//! The SMPL 24-joint topology with bone lengths from anthropometric
//! proportions of body height (the SMPL model file is licensed and unused).
//!
//! Rest pose: a T-pose facing +Z with the arms along ±X, left = +X. Joint
//! heights follow Drillis & Contini / Winter's segment proportions: hip joint
//! ≈ 0.52 H, knee 0.285 H, ankle 0.039 H, shoulder 0.815 H, upper arm 0.186 H,
//! forearm 0.146 H.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Number of SMPL joints.
pub const JOINT_COUNT: usize = 24;

/// SMPL joint names in index order.
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "pelvis",
    "l_hip",
    "r_hip",
    "spine1",
    "l_knee",
    "r_knee",
    "spine2",
    "l_ankle",
    "r_ankle",
    "spine3",
    "l_foot",
    "r_foot",
    "neck",
    "l_collar",
    "r_collar",
    "head",
    "l_shoulder",
    "r_shoulder",
    "l_elbow",
    "r_elbow",
    "l_wrist",
    "r_wrist",
    "l_hand",
    "r_hand",
];

/// Parent of each joint (−1 for the root).
pub const PARENTS: [i32; JOINT_COUNT] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21,
];

/// The joints on the chains from the root to `wanted`: which need a position
/// (the wanted joints and their ancestors) and which a global rotation (the
/// ancestors only). Forward kinematics of a few joints (the feet of the
/// contact loss) visits only these.
pub fn chains_to(wanted: &[usize]) -> ([bool; JOINT_COUNT], [bool; JOINT_COUNT]) {
    let mut positioned = [false; JOINT_COUNT];
    let mut rotated = [false; JOINT_COUNT];
    for &j in wanted {
        positioned[j] = true;
        let mut a = PARENTS[j];
        while a >= 0 {
            positioned[a as usize] = true;
            rotated[a as usize] = true;
            a = PARENTS[a as usize];
        }
    }
    (positioned, rotated)
}

/// Named joint indices.
pub mod joint {
    #![allow(missing_docs)]
    pub const PELVIS: usize = 0;
    pub const L_HIP: usize = 1;
    pub const R_HIP: usize = 2;
    pub const SPINE1: usize = 3;
    pub const L_KNEE: usize = 4;
    pub const R_KNEE: usize = 5;
    pub const SPINE2: usize = 6;
    pub const L_ANKLE: usize = 7;
    pub const R_ANKLE: usize = 8;
    pub const SPINE3: usize = 9;
    pub const L_FOOT: usize = 10;
    pub const R_FOOT: usize = 11;
    pub const NECK: usize = 12;
    pub const L_COLLAR: usize = 13;
    pub const R_COLLAR: usize = 14;
    pub const HEAD: usize = 15;
    pub const L_SHOULDER: usize = 16;
    pub const R_SHOULDER: usize = 17;
    pub const L_ELBOW: usize = 18;
    pub const R_ELBOW: usize = 19;
    pub const L_WRIST: usize = 20;
    pub const R_WRIST: usize = 21;
    pub const L_HAND: usize = 22;
    pub const R_HAND: usize = 23;
}

/// Per-player body proportions, as multipliers of the reference proportions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyProportions {
    /// Multiplier of thigh and shank length.
    pub leg: f32,
    /// Multiplier of upper-arm and forearm length.
    pub arm: f32,
    /// Multiplier of the spine segments.
    pub torso: f32,
    /// Multiplier of hip and shoulder widths.
    pub width: f32,
}

impl Default for BodyProportions {
    fn default() -> Self {
        BodyProportions {
            leg: 1.0,
            arm: 1.0,
            torso: 1.0,
            width: 1.0,
        }
    }
}

/// A skeleton: the rest offset of each joint from its parent, in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// Rest offset of each joint from its parent (the root's is its rest position).
    pub offsets: [Vec3; JOINT_COUNT],
}

/// Rest joint positions for a 1 m tall reference body (fractions of height).
const REST_FRACTIONS: [[f32; 3]; JOINT_COUNT] = [
    [0.0, 0.565, 0.0],       // pelvis
    [0.052, 0.520, 0.0],     // l_hip
    [-0.052, 0.520, 0.0],    // r_hip
    [0.0, 0.620, -0.010],    // spine1
    [0.054, 0.285, 0.004],   // l_knee
    [-0.054, 0.285, 0.004],  // r_knee
    [0.0, 0.690, -0.002],    // spine2
    [0.050, 0.039, -0.016],  // l_ankle
    [-0.050, 0.039, -0.016], // r_ankle
    [0.0, 0.725, 0.004],     // spine3
    [0.058, 0.012, 0.062],   // l_foot (ball of the foot)
    [-0.058, 0.012, 0.062],  // r_foot
    [0.0, 0.845, -0.006],    // neck
    [0.034, 0.800, 0.000],   // l_collar
    [-0.034, 0.800, 0.000],  // r_collar
    [0.0, 0.905, 0.018],     // head
    [0.105, 0.815, -0.006],  // l_shoulder
    [-0.105, 0.815, -0.006], // r_shoulder
    [0.291, 0.815, -0.010],  // l_elbow
    [-0.291, 0.815, -0.010], // r_elbow
    [0.437, 0.815, -0.004],  // l_wrist
    [-0.437, 0.815, -0.004], // r_wrist
    [0.487, 0.815, -0.004],  // l_hand
    [-0.487, 0.815, -0.004], // r_hand
];

impl Skeleton {
    /// Reference body height in metres for [`Skeleton::reference`].
    pub const REFERENCE_HEIGHT: f32 = 1.78;

    /// A skeleton of the given height and proportions.
    pub fn from_height(height: f32, p: &BodyProportions) -> Self {
        use joint::*;
        let rest: Vec<Vec3> = REST_FRACTIONS
            .iter()
            .map(|f| Vec3::from_array(*f) * height)
            .collect();
        let mut offsets = [Vec3::ZERO; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            offsets[j] = if PARENTS[j] < 0 {
                rest[j]
            } else {
                rest[j] - rest[PARENTS[j] as usize]
            };
        }
        let scale = |o: &mut Vec3, s: f32| *o *= s;
        for j in [L_KNEE, R_KNEE, L_ANKLE, R_ANKLE] {
            scale(&mut offsets[j], p.leg);
        }
        for j in [L_ELBOW, R_ELBOW, L_WRIST, R_WRIST] {
            scale(&mut offsets[j], p.arm);
        }
        for j in [SPINE1, SPINE2, SPINE3, NECK] {
            scale(&mut offsets[j], p.torso);
        }
        for j in [L_HIP, R_HIP, L_COLLAR, R_COLLAR, L_SHOULDER, R_SHOULDER] {
            offsets[j].x *= p.width;
        }
        // Keep the pelvis at the height the (scaled) legs reach in the rest pose.
        let leg_chain =
            offsets[L_HIP].y + offsets[L_KNEE].y + offsets[L_ANKLE].y + offsets[L_FOOT].y;
        offsets[PELVIS] = Vec3::new(0.0, -leg_chain + rest[L_FOOT].y, 0.0);
        Skeleton { offsets }
    }

    /// The reference skeleton (1.78 m, default proportions).
    pub fn reference() -> Self {
        Skeleton::from_height(Self::REFERENCE_HEIGHT, &BodyProportions::default())
    }

    /// Rest-pose global joint positions (root at its rest height above the origin).
    pub fn rest_positions(&self) -> [Vec3; JOINT_COUNT] {
        let mut p = [Vec3::ZERO; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            p[j] = if PARENTS[j] < 0 {
                self.offsets[j]
            } else {
                p[PARENTS[j] as usize] + self.offsets[j]
            };
        }
        p
    }

    /// Length of the bone from joint `j`'s parent to `j`.
    pub fn bone_length(&self, j: usize) -> f32 {
        self.offsets[j].length()
    }

    /// Thigh length (hip → knee) of the left leg.
    pub fn thigh(&self) -> f32 {
        self.bone_length(joint::L_KNEE)
    }

    /// Shank length (knee → ankle) of the left leg.
    pub fn shank(&self) -> f32 {
        self.bone_length(joint::L_ANKLE)
    }

    /// Height of the ankle joint above the ground in the rest pose.
    pub fn ankle_height(&self) -> f32 {
        self.rest_positions()[joint::L_ANKLE].y
    }

    /// Height of the ball-of-foot joint above the ground in the rest pose.
    pub fn foot_height(&self) -> f32 {
        self.rest_positions()[joint::L_FOOT].y
    }

    /// Rest height of the pelvis above the ground.
    pub fn pelvis_height(&self) -> f32 {
        self.offsets[joint::PELVIS].y
    }

    /// Approximate standing height (top of the head).
    pub fn stature(&self) -> f32 {
        self.rest_positions()[joint::HEAD].y + 0.095 * self.pelvis_height() / 0.565
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_come_first() {
        for j in 1..JOINT_COUNT {
            assert!((PARENTS[j] as usize) < j);
        }
    }

    #[test]
    fn chains_reach_the_root_and_rotate_only_ancestors() {
        let (positioned, rotated) = chains_to(&[joint::L_FOOT]);
        let mut chain = vec![];
        let mut j = joint::L_FOOT as i32;
        while j >= 0 {
            chain.push(j as usize);
            j = PARENTS[j as usize];
        }
        for k in 0..JOINT_COUNT {
            assert_eq!(positioned[k], chain.contains(&k), "joint {k}");
            assert_eq!(
                rotated[k],
                chain.contains(&k) && k != joint::L_FOOT,
                "joint {k}"
            );
        }
    }

    #[test]
    fn proportions_are_plausible() {
        let s = Skeleton::from_height(1.80, &BodyProportions::default());
        let p = s.rest_positions();
        assert!((p[joint::L_KNEE].y - 0.513).abs() < 0.01);
        assert!((p[joint::L_ANKLE].y - 0.070).abs() < 0.005);
        assert!(
            (p[joint::L_FOOT].y - 0.0216).abs() < 0.002,
            "{}",
            p[joint::L_FOOT].y
        );
        assert!((s.stature() - 1.80).abs() < 0.03, "{}", s.stature());
        // Left is +X.
        assert!(p[joint::L_SHOULDER].x > 0.0 && p[joint::R_SHOULDER].x < 0.0);
        // Leg lengths scale.
        let long = Skeleton::from_height(
            1.80,
            &BodyProportions {
                leg: 1.05,
                ..Default::default()
            },
        );
        assert!(long.thigh() > s.thigh() && long.pelvis_height() > s.pelvis_height());
        assert!((long.foot_height() - s.foot_height()).abs() < 1e-5);
    }
}
