//! The body solver: from per-frame intents (root, lean, feet, arms, gaze) to
//! SMPL local joint rotations. Legs by two-bone IK onto the foot tracks, arms
//! by shoulder and elbow angles in the chest frame, a spine that distributes
//! lean and counter-twist, and a head that stays level and looks where told.

use super::feet::{FootKey, Side};
use super::ik::{bone_rotation, two_bone};
use glam::{Quat, Vec3};
use smg_core::fk::Pose;
use smg_core::rotation::canonical;
use smg_core::skeleton::{joint::*, Skeleton, JOINT_COUNT, PARENTS};

/// Shoulder and elbow angles of one arm in the chest frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmPose {
    /// Shoulder flexion (forward swing), radians; negative swings back.
    pub swing: f32,
    /// Abduction away from the body, radians (π/2: horizontal, π: straight up).
    pub raise: f32,
    /// Elbow flexion, radians.
    pub elbow: f32,
}

/// Everything the solver needs for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyFrame {
    /// Pelvis joint world position.
    pub pelvis: Vec3,
    /// Facing yaw.
    pub yaw: f32,
    /// Pelvis yaw relative to the facing (twists with the legs).
    pub pelvis_twist: f32,
    /// Pelvis forward tilt.
    pub pelvis_tilt: f32,
    /// Pelvis roll (hip drop), positive lowers the right hip.
    pub pelvis_roll: f32,
    /// Trunk forward lean above the pelvis, spread over the spine.
    pub lean: f32,
    /// Trunk side lean (positive towards +X, the left).
    pub side_lean: f32,
    /// Chest counter-twist relative to the pelvis.
    pub chest_twist: f32,
    /// Head yaw relative to the facing.
    pub look_yaw: f32,
    /// Head pitch (positive looks down).
    pub look_pitch: f32,
    /// Feet.
    pub feet: [FootKey; 2],
    /// Arms (left, right).
    pub arms: [ArmPose; 2],
    /// Small per-joint rotation noise (local axis-angle), added last.
    pub noise: [Vec3; JOINT_COUNT],
}

/// Solves one frame into a pose.
pub fn solve(skel: &Skeleton, f: &BodyFrame) -> Pose {
    let mut g = [Quat::IDENTITY; JOINT_COUNT];
    let mut p = [Vec3::ZERO; JOINT_COUNT];
    let noise = |j: usize| Quat::from_scaled_axis(f.noise[j]);
    let yaw_q = Quat::from_rotation_y(f.yaw);
    g[PELVIS] = yaw_q
        * Quat::from_rotation_y(f.pelvis_twist)
        * Quat::from_rotation_x(f.pelvis_tilt)
        * Quat::from_rotation_z(f.pelvis_roll);
    p[PELVIS] = f.pelvis;
    let place = |j: usize, g: &[Quat; JOINT_COUNT], p: &mut [Vec3; JOINT_COUNT]| {
        let par = PARENTS[j] as usize;
        p[j] = p[par] + g[par] * skel.offsets[j];
    };
    // Spine: lean and side lean spread 30/35/35, twist undone towards the chest.
    let spine_share = [(SPINE1, 0.3), (SPINE2, 0.35), (SPINE3, 0.35)];
    for (j, share) in spine_share {
        let par = PARENTS[j] as usize;
        let local = Quat::from_rotation_y((f.chest_twist - f.pelvis_twist) * share)
            * Quat::from_rotation_x((f.lean - f.pelvis_tilt * 0.5) * share)
            * Quat::from_rotation_z(-f.side_lean * share);
        g[j] = g[par] * local * noise(j);
        place(j, &g, &mut p);
    }
    // Neck and head: level the head, look where asked (limited).
    let look = yaw_q
        * Quat::from_rotation_y(f.look_yaw.clamp(-1.3, 1.3))
        * Quat::from_rotation_x(f.look_pitch.clamp(-0.6, 0.9));
    g[NECK] = g[SPINE3].slerp(look, 0.5) * noise(NECK);
    place(NECK, &g, &mut p);
    g[HEAD] = look * noise(HEAD);
    place(HEAD, &g, &mut p);
    // Legs.
    let chain = [
        (Side::Left, L_HIP, L_KNEE, L_ANKLE, L_FOOT),
        (Side::Right, R_HIP, R_KNEE, R_ANKLE, R_FOOT),
    ];
    for (side, hip, knee, ankle, foot) in chain {
        place(hip, &g, &mut p);
        let key = &f.feet[side.index()];
        let foot_rot = key.rotation();
        // Knees point along the foot, a little outwards.
        let pole = foot_rot * Vec3::new(side.sign() * 0.15, 0.0, 1.0) + g[PELVIS] * Vec3::Z * 0.5;
        let (kp, _) = two_bone(
            p[hip],
            key.ankle,
            skel.bone_length(knee),
            skel.bone_length(ankle),
            pole,
        );
        g[hip] = bone_rotation(skel.offsets[knee], Vec3::Z, kp - p[hip], pole);
        place(knee, &g, &mut p);
        g[knee] = bone_rotation(skel.offsets[ankle], Vec3::Z, key.ankle - p[knee], pole);
        place(ankle, &g, &mut p);
        g[ankle] = foot_rot;
        place(foot, &g, &mut p);
        g[foot] = foot_rot * Quat::from_rotation_x(key.toe_flex);
    }
    // Arms.
    let arms = [
        (Side::Left, L_COLLAR, L_SHOULDER, L_ELBOW, L_WRIST, L_HAND),
        (Side::Right, R_COLLAR, R_SHOULDER, R_ELBOW, R_WRIST, R_HAND),
    ];
    for (side, collar, shoulder, elbow, wrist, hand) in arms {
        let a = &f.arms[side.index()];
        let s = side.sign();
        let shrug = 0.18 * (a.raise - 1.3).max(0.0);
        g[collar] = g[SPINE3] * Quat::from_rotation_z(s * shrug) * noise(collar);
        place(collar, &g, &mut p);
        place(shoulder, &g, &mut p);
        let chest = g[SPINE3];
        let d1_local =
            Quat::from_rotation_z(s * a.raise) * (Quat::from_rotation_x(-a.swing) * Vec3::NEG_Y);
        let d1 = chest * d1_local;
        let fwd = chest * Vec3::Z;
        let hinge = d1
            .cross(fwd)
            .try_normalize()
            .unwrap_or_else(|| d1.cross(chest * Vec3::Y).normalize());
        // Upper arm: rest offset along ±X, rest hint +Z turned towards the bend.
        let bend_dir = Quat::from_axis_angle(hinge, std::f32::consts::FRAC_PI_2) * d1;
        g[shoulder] = bone_rotation(skel.offsets[elbow], Vec3::Z, d1, bend_dir) * noise(shoulder);
        place(elbow, &g, &mut p);
        g[elbow] = Quat::from_axis_angle(hinge, a.elbow.clamp(0.0, 2.4)) * g[shoulder];
        place(wrist, &g, &mut p);
        g[wrist] = g[elbow] * noise(wrist);
        place(hand, &g, &mut p);
        g[hand] = g[wrist];
    }
    let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        rotations[j] = if PARENTS[j] < 0 {
            canonical(g[j])
        } else {
            canonical(g[PARENTS[j] as usize].inverse() * g[j])
        };
    }
    Pose {
        root: f.pelvis,
        rotations,
    }
}

/// The highest pelvis that lets each planted foot be reached with the leg at
/// `reach` of its full length, given the pelvis ground position and facing.
pub fn max_pelvis_height(
    skel: &Skeleton,
    pelvis_xz: Vec3,
    yaw: f32,
    feet: &[FootKey; 2],
    planted: [bool; 2],
    reach: f32,
) -> f32 {
    let leg = (skel.thigh() + skel.shank()) * reach;
    let q = Quat::from_rotation_y(yaw);
    let mut best = f32::INFINITY;
    for (k, hip) in [L_HIP, R_HIP].into_iter().enumerate() {
        if !planted[k] {
            continue;
        }
        let off = q * skel.offsets[hip];
        let hip_xz = Vec3::new(pelvis_xz.x + off.x, 0.0, pelvis_xz.z + off.z);
        let a = feet[k].ankle;
        let dh = Vec3::new(a.x - hip_xz.x, 0.0, a.z - hip_xz.z).length();
        let h = if dh < leg {
            (leg * leg - dh * dh).sqrt()
        } else {
            0.0
        };
        best = best.min(a.y + h - off.y);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use smg_core::fk::forward_kinematics;

    #[test]
    fn feet_land_where_asked() {
        let skel = Skeleton::reference();
        let ah = skel.ankle_height();
        let foot = |x: f32, z: f32| FootKey {
            ankle: Vec3::new(x, ah, z),
            yaw: 0.0,
            pitch: 0.0,
            toe_flex: 0.0,
            ankle_contact: true,
            toe_contact: true,
        };
        let f = BodyFrame {
            pelvis: Vec3::new(0.0, skel.pelvis_height() - 0.05, 0.0),
            yaw: 0.0,
            pelvis_twist: 0.1,
            pelvis_tilt: 0.05,
            pelvis_roll: 0.0,
            lean: 0.2,
            side_lean: 0.0,
            chest_twist: -0.1,
            look_yaw: 0.3,
            look_pitch: 0.2,
            feet: [foot(0.1, 0.2), foot(-0.1, -0.2)],
            arms: [
                ArmPose {
                    swing: 0.3,
                    raise: 0.2,
                    elbow: 0.5,
                },
                ArmPose {
                    swing: -0.3,
                    raise: 0.2,
                    elbow: 0.5,
                },
            ],
            noise: [Vec3::ZERO; JOINT_COUNT],
        };
        let pose = solve(&skel, &f);
        let g = forward_kinematics(&skel, &pose);
        assert!((g.positions[L_ANKLE] - f.feet[0].ankle).length() < 1e-4);
        assert!((g.positions[R_ANKLE] - f.feet[1].ankle).length() < 1e-4);
        // Knees in front of the line hip–ankle, hands below the shoulders and in front for the forward arm.
        assert!(g.positions[L_KNEE].z > 0.5 * (g.positions[L_HIP].z + g.positions[L_ANKLE].z));
        assert!(
            g.positions[L_WRIST].y < g.positions[L_SHOULDER].y
                && g.positions[L_WRIST].z > g.positions[R_WRIST].z
        );
        assert!(g.positions[L_WRIST].x > 0.0 && g.positions[R_WRIST].x < 0.0);
    }
}
