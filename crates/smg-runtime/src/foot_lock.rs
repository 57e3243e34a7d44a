//! Foot locking: a toe that comes down slowly near the ground stays where it
//! touched down until the motion lifts it or pulls it too far away, and the
//! leg reaches it by two-bone IK ([`smg_core::ik`]); on letting go, the offset
//! fades out instead of snapping. Games put this after their animation
//! (Holden's motion-matching demo does); here it runs on the played frames,
//! after inertialization, on what is played: the next plan's past keeps the
//! model's own pose ([`crate::Controller`]).
//!
//! Only the horizontal position is held: heights stay the model's, so a foot
//! lifts when the motion lifts it.

use crate::inertialize::Decay3;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use smg_core::fk::{forward_kinematics, GlobalPose, Pose};
use smg_core::ik::{reach_with_leg, LEGS};
use smg_core::Skeleton;

/// When a toe plants and when it lets go. Each field's default is given in
/// its doc comment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FootLockOptions {
    /// Lock feet at all. Default on.
    pub enabled: bool,
    /// A toe less than this above its standing height
    /// ([`Skeleton::foot_height`], the T-pose's; a flat-footed stance is about 3.5 cm above
    /// it) may plant, m. Default 0.035.
    pub plant_clearance_m: f32,
    /// ... when it moves slower than this horizontally, m/s. Default 3
    /// (the data labels contact under 0.3 m/s; the model's planted feet drift
    /// faster: at 1.5 the shipped (v3) model with skill guidance slid 0.365 on
    /// `smg eval`, at 3 0.276; docs/results.md, "Skill guidance and the foot
    /// lock's plant speed").
    pub plant_speed_mps: f32,
    /// A planted toe lets go when the motion lifts it this far above its
    /// standing height, m. Default 0.055.
    pub lift_clearance_m: f32,
    /// ... or when the motion's toe is this far (horizontally) from where it
    /// planted, m. Default 0.2.
    pub max_stretch_m: f32,
    /// Seconds over which a released toe's offset fades out. Default 0.15.
    pub release_s: f32,
}

impl Default for FootLockOptions {
    fn default() -> Self {
        FootLockOptions {
            enabled: true,
            plant_clearance_m: 0.035,
            plant_speed_mps: 3.0,
            lift_clearance_m: 0.055,
            max_stretch_m: 0.2,
            release_s: 0.15,
        }
    }
}

/// One foot's lock.
#[derive(Clone, Debug, Default, PartialEq)]
struct FootState {
    /// Where the toe is held (x, z), while planted.
    planted: Option<Vec2>,
    /// The fading offset after letting go, and the seconds since.
    release: Option<(Decay3, f32)>,
    /// The motion's toe on the previous frame.
    last_toe: Option<Vec3>,
}

/// Foot locking's state for both feet.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FootLock {
    feet: [FootState; 2],
}

fn ground(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.z)
}

impl FootLock {
    /// Locks the feet of one played frame: `pose` is changed in place (hip,
    /// knee and ankle rotations of a held leg) and its forward kinematics
    /// returned. `dt` is the frame time, s.
    pub fn apply(
        &mut self,
        options: &FootLockOptions,
        skeleton: &Skeleton,
        pose: &mut Pose,
        dt: f32,
    ) -> GlobalPose {
        let mut global = forward_kinematics(skeleton, pose);
        if !options.enabled {
            *self = FootLock::default();
            return global;
        }
        let standing_toe_m = skeleton.foot_height();
        for (foot, leg) in self.feet.iter_mut().zip(LEGS) {
            let toe = global.positions[leg.toe];
            let clearance_m = toe.y - standing_toe_m;
            let speed_mps = foot
                .last_toe
                .map(|last| (ground(toe) - ground(last)).length() / dt)
                .unwrap_or(f32::INFINITY);
            foot.last_toe = Some(toe);
            let fading = match &mut foot.release {
                Some((decay, t)) => {
                    *t += dt;
                    if *t >= options.release_s {
                        foot.release = None;
                        Vec2::ZERO
                    } else {
                        ground(decay.at(*t))
                    }
                }
                None => Vec2::ZERO,
            };
            if let Some(at) = foot.planted {
                let stretch = (at - ground(toe)).length();
                if clearance_m > options.lift_clearance_m || stretch > options.max_stretch_m {
                    let offset = at - ground(toe);
                    foot.release = Some((
                        Decay3::new(
                            Vec3::new(offset.x, 0.0, offset.y),
                            Vec3::ZERO,
                            options.release_s,
                        ),
                        0.0,
                    ));
                    foot.planted = None;
                }
            } else if clearance_m < options.plant_clearance_m && speed_mps < options.plant_speed_mps
            {
                // Plant where the toe is drawn now, so planting never jumps.
                foot.planted = Some(ground(toe) + fading);
            }
            let wanted = match (foot.planted, &foot.release) {
                (Some(at), _) => at,
                (None, Some((decay, t))) => ground(toe) + ground(decay.at(*t)),
                (None, None) => continue,
            } - ground(toe);
            if wanted.length() < 1e-5 {
                continue;
            }
            let target = global.positions[leg.ankle] + Vec3::new(wanted.x, 0.0, wanted.y);
            global = reach_with_leg(skeleton, pose, &global, leg, target);
        }
        global
    }

    /// Moves every held position by `-shift` (the controller's recentre).
    pub fn shift(&mut self, shift: Vec3) {
        for foot in self.feet.iter_mut() {
            if let Some(at) = &mut foot.planted {
                *at -= ground(shift);
            }
            if let Some(toe) = &mut foot.last_toe {
                *toe -= shift;
            }
        }
    }

    /// Whether each foot (left, right) is held this frame.
    pub fn planted(&self) -> [bool; 2] {
        [
            self.feet[0].planted.is_some(),
            self.feet[1].planted.is_some(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use smg_core::skeleton::joint;

    const DT: f32 = 1.0 / 30.0;

    /// A body with slightly bent knees gliding along +Z at `speed_mps`, toes
    /// 5 mm above their standing height, for `frames` frames: every frame of it is a
    /// sliding foot.
    fn glide(speed_mps: f32, frames: usize) -> Vec<Pose> {
        let s = Skeleton::reference();
        let mut pose = Pose::rest(Vec3::ZERO);
        for leg in LEGS {
            pose.rotations[leg.hip] = glam::Quat::from_rotation_x(-0.3);
            pose.rotations[leg.knee] = glam::Quat::from_rotation_x(0.6);
            pose.rotations[leg.ankle] = glam::Quat::from_rotation_x(-0.3);
        }
        let toe = forward_kinematics(&s, &pose).positions[joint::L_FOOT];
        (0..frames)
            .map(|i| {
                let mut p = pose.clone();
                p.root = Vec3::new(
                    0.0,
                    s.foot_height() + 0.005 - toe.y,
                    speed_mps * DT * i as f32,
                );
                p
            })
            .collect()
    }

    #[test]
    fn a_slowly_sliding_planted_foot_stays_put_and_lets_go_when_stretched() {
        let s = Skeleton::reference();
        let mut lock = FootLock::default();
        let o = FootLockOptions::default();
        let mut toes = Vec::new();
        for mut pose in glide(1.0, 30) {
            let g = lock.apply(&o, &s, &mut pose, DT);
            toes.push(g.positions[joint::L_FOOT]);
        }
        // Plants on the second frame (the first has no speed), holds until
        // the body has moved max_stretch_m away, then fades to the motion.
        let held = toes[1];
        let held_frames = toes
            .iter()
            .filter(|t| (ground(**t) - ground(held)).length() < 1e-3)
            .count();
        let expected = (o.max_stretch_m / (1.0 * DT)) as usize;
        assert!(
            held_frames + 1 >= expected && held_frames <= expected + 2,
            "held {held_frames} frames, expected about {expected}"
        );
        assert!(lock.feet[0].release.is_some() || lock.feet[0].planted.is_some());
        // No frame jumps more than the motion's own step plus the fade.
        for w in toes.windows(2) {
            assert!((w[1] - w[0]).length() < 0.2 * DT * 30.0);
        }
    }

    #[test]
    fn a_fast_or_lifted_foot_is_left_alone() {
        let s = Skeleton::reference();
        let mut lock = FootLock::default();
        let o = FootLockOptions::default();
        for mut pose in glide(o.plant_speed_mps * 1.5, 10) {
            let before = forward_kinematics(&s, &pose);
            let g = lock.apply(&o, &s, &mut pose, DT);
            assert_eq!(g.positions, before.positions);
        }
        let mut lifted = glide(0.5, 10);
        for pose in lifted.iter_mut() {
            pose.root.y += 0.1;
        }
        let mut lock = FootLock::default();
        for mut pose in lifted {
            let before = forward_kinematics(&s, &pose);
            let g = lock.apply(&o, &s, &mut pose, DT);
            assert_eq!(g.positions, before.positions);
            assert_eq!(lock.planted(), [false, false]);
        }
    }

    #[test]
    fn switched_off_it_changes_nothing() {
        let s = Skeleton::reference();
        let mut lock = FootLock::default();
        let o = FootLockOptions {
            enabled: false,
            ..Default::default()
        };
        for mut pose in glide(1.0, 10) {
            let copy = pose.clone();
            lock.apply(&o, &s, &mut pose, DT);
            assert_eq!(pose, copy);
        }
    }
}
