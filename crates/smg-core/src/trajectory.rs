//! Ground trajectories: the 8-number sample (x, z, 6D facing) and
//! canonicalisation relative to a reference ground frame.

use crate::rotation::{mat_from_6d, mat_to_6d, wrap_angle, yaw_of};
use crate::{FPS, FUTURE_FRAMES};
use glam::{Mat3, Quat, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Numbers per trajectory sample.
pub const TRAJ_DIM: usize = 8;

/// A position and facing on the ground plane; the frame that windows are made
/// relative to ("the last past frame").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundFrame {
    /// Ground position (world x, z).
    pub origin: Vec2,
    /// Facing yaw in radians (0 faces +Z).
    pub yaw: f32,
}

impl GroundFrame {
    /// The world frame.
    pub const WORLD: GroundFrame = GroundFrame {
        origin: Vec2::ZERO,
        yaw: 0.0,
    };

    /// The ground frame under a root with the given position and rotation.
    pub fn from_root(position: Vec3, rotation: Quat) -> Self {
        GroundFrame {
            origin: Vec2::new(position.x, position.z),
            yaw: yaw_of(rotation),
        }
    }

    /// The rotation of this frame (yaw about +Y).
    pub fn rotation(&self) -> Quat {
        Quat::from_rotation_y(self.yaw)
    }

    /// World point → frame coordinates (height unchanged).
    pub fn to_local_point(&self, p: Vec3) -> Vec3 {
        self.rotation().inverse() * (p - Vec3::new(self.origin.x, 0.0, self.origin.y))
    }

    /// Frame coordinates → world point.
    pub fn to_world_point(&self, p: Vec3) -> Vec3 {
        self.rotation() * p + Vec3::new(self.origin.x, 0.0, self.origin.y)
    }

    /// World direction → frame direction.
    pub fn to_local_vector(&self, v: Vec3) -> Vec3 {
        self.rotation().inverse() * v
    }

    /// Frame direction → world direction.
    pub fn to_world_vector(&self, v: Vec3) -> Vec3 {
        self.rotation() * v
    }

    /// World rotation → frame rotation.
    pub fn to_local_rotation(&self, q: Quat) -> Quat {
        self.rotation().inverse() * q
    }

    /// Frame rotation → world rotation.
    pub fn to_world_rotation(&self, q: Quat) -> Quat {
        self.rotation() * q
    }

    /// A world ground frame expressed in this frame.
    pub fn to_local_frame(&self, f: &GroundFrame) -> GroundFrame {
        let p = self.to_local_point(Vec3::new(f.origin.x, 0.0, f.origin.y));
        GroundFrame {
            origin: Vec2::new(p.x, p.z),
            yaw: wrap_angle(f.yaw - self.yaw),
        }
    }

    /// A ground frame in this frame's coordinates expressed in the world.
    pub fn to_world_frame(&self, f: &GroundFrame) -> GroundFrame {
        let p = self.to_world_point(Vec3::new(f.origin.x, 0.0, f.origin.y));
        GroundFrame {
            origin: Vec2::new(p.x, p.z),
            yaw: wrap_angle(f.yaw + self.yaw),
        }
    }
}

/// One trajectory sample: ground position and facing, as 8 numbers
/// `[x, z, r00, r01, r02, r10, r11, r12]` (6D of the yaw rotation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrajSample {
    /// Ground position.
    pub position: Vec2,
    /// Facing yaw in radians.
    pub yaw: f32,
}

impl TrajSample {
    /// The sample of a ground frame.
    pub fn from_frame(f: &GroundFrame) -> Self {
        TrajSample {
            position: f.origin,
            yaw: f.yaw,
        }
    }

    /// As a ground frame.
    pub fn frame(&self) -> GroundFrame {
        GroundFrame {
            origin: self.position,
            yaw: self.yaw,
        }
    }

    /// Encodes as 8 numbers.
    pub fn encode(&self) -> [f32; TRAJ_DIM] {
        let d = mat_to_6d(Mat3::from_rotation_y(self.yaw));
        [
            self.position.x,
            self.position.y,
            d[0],
            d[1],
            d[2],
            d[3],
            d[4],
            d[5],
        ]
    }

    /// Decodes 8 numbers; the facing is the yaw of the Gram–Schmidt rotation,
    /// so a slightly off-manifold prediction still gives a valid facing.
    pub fn decode(v: &[f32; TRAJ_DIM]) -> Self {
        let m = mat_from_6d(&[v[2], v[3], v[4], v[5], v[6], v[7]]);
        let f = m * Vec3::Z;
        // A facing that points straight up or down has no yaw; keep zero.
        let yaw = if f.x.abs() + f.z.abs() < 1e-6 {
            0.0
        } else {
            f.x.atan2(f.z)
        };
        TrajSample {
            position: Vec2::new(v[0], v[1]),
            yaw,
        }
    }
}

/// Frames over which a command's velocity is read off a path: the evaluation
/// commands each frame with the root's displacement over the next 15 frames
/// (half a second), and a trajectory model trained on command goals
/// ([`command_goal`]) is given the same reading of its window.
pub const COMMAND_LOOKAHEAD_FRAMES: usize = 15;

/// How far ahead target point G lies: the plan's length, 1.5 s.
pub const GOAL_HORIZON_S: f32 = FUTURE_FRAMES as f32 / FPS;

/// The facing a target velocity (m/s, in a ground frame) asks for: its
/// direction when moving faster than 0.3 m/s, else `current`.
pub fn target_yaw(velocity: Vec2, current: f32) -> f32 {
    if velocity.length() > 0.3 {
        velocity.x.atan2(velocity.y)
    } else {
        current
    }
}

/// Target point G for a command velocity (m/s) in the plan's ground frame,
/// as the paper builds it from the arrows: the position the command reaches
/// in [`GOAL_HORIZON_S`], facing the command's direction (the current facing,
/// yaw 0, when the command stands still).
pub fn command_goal(command_mps: Vec2) -> TrajSample {
    TrajSample {
        position: command_mps * GOAL_HORIZON_S,
        yaw: target_yaw(command_mps, 0.0),
    }
}

/// The command velocity (m/s) a path expresses at `origin`: its displacement
/// over the next [`COMMAND_LOOKAHEAD_FRAMES`] samples (the last one if the
/// path ends sooner), per second.
pub fn command_velocity_at(path: &[TrajSample], origin: usize) -> Vec2 {
    let Some(from) = path.get(origin) else {
        return Vec2::ZERO;
    };
    let ahead = (origin + COMMAND_LOOKAHEAD_FRAMES).min(path.len() - 1);
    if ahead == origin {
        return Vec2::ZERO;
    }
    (path[ahead].position - from.position) * FPS / (ahead - origin) as f32
}

/// Expresses a world trajectory relative to `reference` (canonicalisation).
pub fn canonicalize(traj: &[TrajSample], reference: &GroundFrame) -> Vec<TrajSample> {
    traj.iter()
        .map(|s| TrajSample::from_frame(&reference.to_local_frame(&s.frame())))
        .collect()
}

/// Inverse of [`canonicalize`].
pub fn decanonicalize(traj: &[TrajSample], reference: &GroundFrame) -> Vec<TrajSample> {
    traj.iter()
        .map(|s| TrajSample::from_frame(&reference.to_world_frame(&s.frame())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_goal_reaches_the_horizon_facing_the_command() {
        let g = command_goal(Vec2::new(0.0, 2.0));
        assert!((g.position - Vec2::new(0.0, 3.0)).length() < 1e-6);
        assert!(g.yaw.abs() < 1e-6);
        let side = command_goal(Vec2::new(1.0, 0.0));
        assert!((side.yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        // Standing still keeps the current facing and asks for no travel.
        let still = command_goal(Vec2::new(0.1, 0.0));
        assert_eq!(still.yaw, 0.0);
        assert!((still.position - Vec2::new(0.15, 0.0)).length() < 1e-6);
    }

    #[test]
    fn command_velocity_reads_half_a_second_ahead() {
        let path: Vec<TrajSample> = (0..40)
            .map(|i| TrajSample {
                position: Vec2::new(0.0, 0.05 * i as f32),
                yaw: 0.0,
            })
            .collect();
        // 0.05 m a frame is 1.5 m/s.
        let v = command_velocity_at(&path, 9);
        assert!((v - Vec2::new(0.0, 1.5)).length() < 1e-5);
        // Near the end it reads what is left; at the end, nothing.
        assert!((command_velocity_at(&path, 35) - Vec2::new(0.0, 1.5)).length() < 1e-5);
        assert_eq!(command_velocity_at(&path, 39), Vec2::ZERO);
        assert_eq!(command_velocity_at(&path, 40), Vec2::ZERO);
    }

    #[test]
    fn encode_decode_round_trip() {
        for i in 0..50 {
            let yaw = -3.1 + i as f32 * 0.125;
            let s = TrajSample {
                position: Vec2::new(i as f32 * 0.3, -2.0),
                yaw,
            };
            let back = TrajSample::decode(&s.encode());
            assert!((back.position - s.position).length() < 1e-6);
            assert!(wrap_angle(back.yaw - yaw).abs() < 1e-5);
        }
    }

    #[test]
    fn canonicalisation_round_trip_and_reference_is_origin() {
        let traj: Vec<TrajSample> = (0..20)
            .map(|i| TrajSample {
                position: Vec2::new(3.0 + i as f32 * 0.1, 1.0 - i as f32 * 0.05),
                yaw: 0.8 + i as f32 * 0.02,
            })
            .collect();
        let reference = traj[9].frame();
        let local = canonicalize(&traj, &reference);
        assert!(local[9].position.length() < 1e-5 && local[9].yaw.abs() < 1e-6);
        // The next sample is ahead (+Z) of the reference when moving along the facing.
        let back = decanonicalize(&local, &reference);
        for (a, b) in traj.iter().zip(&back) {
            assert!((a.position - b.position).length() < 1e-5);
            assert!(wrap_angle(a.yaw - b.yaw).abs() < 1e-5);
        }
    }

    #[test]
    fn local_frame_axes() {
        let f = GroundFrame {
            origin: Vec2::new(1.0, 1.0),
            yaw: std::f32::consts::FRAC_PI_2,
        };
        // Facing +X: a point 1 m further along +X is 1 m ahead (+Z) locally.
        let p = f.to_local_point(Vec3::new(2.0, 0.5, 1.0));
        assert!((p - Vec3::new(0.0, 0.5, 1.0)).length() < 1e-6);
        assert!((f.to_world_point(p) - Vec3::new(2.0, 0.5, 1.0)).length() < 1e-6);
    }
}
