//! Two-bone inverse kinematics for the legs: move an ankle to a target by
//! turning the hip and bending the knee in the leg's own plane, and keep the
//! foot's world orientation (Holden, "Simple Two Joint IK", 2017).

use crate::fk::{forward_kinematics, GlobalPose, Pose};
use crate::skeleton::{joint, Skeleton, PARENTS};
use glam::{Quat, Vec3};

/// The joints of one leg, hip to toe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Leg {
    /// Hip joint (the chain's root).
    pub hip: usize,
    /// Knee joint.
    pub knee: usize,
    /// Ankle joint (the IK's end effector).
    pub ankle: usize,
    /// Foot (toe) joint, carried by the ankle.
    pub toe: usize,
}

/// The left and the right leg.
pub const LEGS: [Leg; 2] = [
    Leg {
        hip: joint::L_HIP,
        knee: joint::L_KNEE,
        ankle: joint::L_ANKLE,
        toe: joint::L_FOOT,
    },
    Leg {
        hip: joint::R_HIP,
        knee: joint::R_KNEE,
        ankle: joint::R_ANKLE,
        toe: joint::R_FOOT,
    },
];

/// A straight leg is shortened by this much before it is asked to reach, m,
/// so the knee never locks fully straight (where its bending plane is lost).
const REACH_MARGIN_M: f32 = 1e-3;

fn angle_between(u: Vec3, v: Vec3) -> f32 {
    u.normalize_or_zero()
        .dot(v.normalize_or_zero())
        .clamp(-1.0, 1.0)
        .acos()
}

/// Moves `leg`'s ankle to `target` (world) as far as the leg reaches: the
/// hip turns and the knee bends in the plane the leg already bends in, and
/// the ankle's local rotation is set so the foot keeps its world
/// orientation. `global` must be `pose`'s forward kinematics; the pose's
/// other joints are left as they are. Returns the pose's new forward
/// kinematics.
pub fn reach_with_leg(
    skeleton: &Skeleton,
    pose: &mut Pose,
    global: &GlobalPose,
    leg: Leg,
    target: Vec3,
) -> GlobalPose {
    let (a, b, c) = (
        global.positions[leg.hip],
        global.positions[leg.knee],
        global.positions[leg.ankle],
    );
    let (a_gr, b_gr, c_gr) = (
        global.rotations[leg.hip],
        global.rotations[leg.knee],
        global.rotations[leg.ankle],
    );
    let lab = (b - a).length();
    let lcb = (c - b).length();
    let lat = (target - a)
        .length()
        .clamp(REACH_MARGIN_M, lab + lcb - REACH_MARGIN_M);

    // Angles now and wanted: at the hip between thigh and hip→ankle, at the knee.
    let ac_ab_0 = angle_between(c - a, b - a);
    let ba_bc_0 = angle_between(a - b, c - b);
    let ac_at_0 = angle_between(c - a, target - a);
    let ac_ab_1 = ((lcb * lcb - lab * lab - lat * lat) / (-2.0 * lab * lat))
        .clamp(-1.0, 1.0)
        .acos();
    let ba_bc_1 = ((lat * lat - lab * lab - lcb * lcb) / (-2.0 * lab * lcb))
        .clamp(-1.0, 1.0)
        .acos();

    // The plane the leg bends in; a straight leg bends about the hip's own x
    // axis, as a knee does in the rest pose.
    let bend_axis = (c - a)
        .cross(b - a)
        .try_normalize()
        .unwrap_or_else(|| a_gr * Vec3::X);
    let swing_axis = (c - a)
        .cross(target - a)
        .try_normalize()
        .unwrap_or(bend_axis);

    let hip_bend = Quat::from_axis_angle(a_gr.inverse() * bend_axis, ac_ab_1 - ac_ab_0);
    let hip_swing = Quat::from_axis_angle(a_gr.inverse() * swing_axis, ac_at_0);
    let knee_bend = Quat::from_axis_angle(b_gr.inverse() * bend_axis, ba_bc_1 - ba_bc_0);

    // Hip: bend in the leg's plane (which keeps hip→ankle's direction), then
    // swing hip→ankle onto hip→target; both axes are world axes.
    let parent_gr = a_gr * pose.rotations[leg.hip].inverse();
    let hip_gr = (a_gr * hip_swing * a_gr.inverse()) * (a_gr * hip_bend * a_gr.inverse()) * a_gr;
    pose.rotations[leg.hip] = (parent_gr.inverse() * hip_gr).normalize();
    pose.rotations[leg.knee] = (pose.rotations[leg.knee] * knee_bend).normalize();
    let knee_gr = hip_gr * pose.rotations[leg.knee];
    pose.rotations[leg.ankle] = (knee_gr.inverse() * c_gr).normalize();
    debug_assert_eq!(PARENTS[leg.knee] as usize, leg.hip);
    forward_kinematics(skeleton, pose)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn bent_pose(rng: &mut Rng) -> Pose {
        let mut pose = Pose::rest(Vec3::new(0.0, 0.9, 0.0));
        fn turn(rng: &mut Rng, scale: f32) -> Quat {
            Quat::from_scaled_axis(Vec3::new(rng.normal(), rng.normal(), rng.normal()) * scale)
        }
        pose.rotations[0] = turn(rng, 0.3);
        for leg in LEGS {
            pose.rotations[leg.hip] = turn(rng, 0.4);
            pose.rotations[leg.knee] = Quat::from_rotation_x(0.3 + 0.5 * rng.uniform());
            pose.rotations[leg.ankle] = turn(rng, 0.2);
        }
        pose
    }

    #[test]
    fn the_ankle_reaches_a_reachable_target_and_the_foot_keeps_its_orientation() {
        let s = Skeleton::reference();
        let mut rng = Rng::new(3);
        let mut reached = 0;
        for _ in 0..200 {
            let mut pose = bent_pose(&mut rng);
            let g = forward_kinematics(&s, &pose);
            let leg = LEGS[rng.below(2)];
            let shift = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.06;
            let target = g.positions[leg.ankle] + shift;
            if (target - g.positions[leg.hip]).length() > s.thigh() + s.shank() - 0.01 {
                continue;
            }
            let after = reach_with_leg(&s, &mut pose, &g, leg, target);
            let miss = (after.positions[leg.ankle] - target).length();
            assert!(miss < 2e-3, "ankle misses its target by {miss} m");
            let turn = (after.rotations[leg.ankle] * g.rotations[leg.ankle].inverse())
                .xyz()
                .length()
                * 2.0;
            assert!(turn < 1e-3, "the foot turned by {turn} rad");
            // The toe follows the ankle rigidly.
            let toe_shift = after.positions[leg.toe] - g.positions[leg.toe];
            assert!((toe_shift - shift).length() < 3e-3);
            // Nothing above the hip moves.
            for j in [0, 3, 6, 9, 12, 15, 20, 21] {
                assert!((after.positions[j] - g.positions[j]).length() < 1e-6);
            }
            reached += 1;
        }
        assert!(reached > 100, "only {reached} of 200 targets were in reach");
    }

    #[test]
    fn an_unreachable_target_straightens_the_leg_towards_it_without_nans() {
        let s = Skeleton::reference();
        let mut rng = Rng::new(4);
        let mut pose = bent_pose(&mut rng);
        let g = forward_kinematics(&s, &pose);
        let leg = LEGS[0];
        let target = g.positions[leg.hip] + Vec3::new(0.0, -5.0, 0.0);
        let after = reach_with_leg(&s, &mut pose, &g, leg, target);
        let reach = (after.positions[leg.ankle] - after.positions[leg.hip]).length();
        assert!(reach > s.thigh() + s.shank() - 0.01);
        let dir = (after.positions[leg.ankle] - after.positions[leg.hip]).normalize();
        assert!(dir.dot(Vec3::NEG_Y) > 0.999);
        assert!(pose.rotations.iter().all(|q| q.is_finite()));
    }
}
