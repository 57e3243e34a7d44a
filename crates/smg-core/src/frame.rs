//! The per-frame vector in the official SMGDiff code's 29 × 6 = 174 layout.
//!
//! | slot  | numbers | content |
//! |-------|---------|---------|
//! | 0–23  | 0..144  | joint rotations, 6D each (joint 0 relative to the reference frame) |
//! | 24    | 144..150| root position (x, y, z) in the reference frame + 3 zeros |
//! | 25    | 150..156| ball position relative to the root × w_b (3) + ball velocity, m/s (3) |
//! | 26    | 156..162| ball rotation, 6D |
//! | 27    | 162..168| control weight w_b + 5 zeros |
//! | 28    | 168..174| contacts: l/r ankle–ground, l/r foot–ground, l/r foot–ball |
//!
//! The first 28 slots (168 numbers) are what the paper's network reads and
//! writes; the official code keeps the contacts as slot 28. Everything is
//! expressed in a reference [`GroundFrame`] (the last past frame of a window).

use crate::contact::ContactLabels;
use crate::fk::Pose;
use crate::rotation::{quat_from_6d, quat_to_6d};
use crate::skeleton::JOINT_COUNT;
use crate::trajectory::GroundFrame;
use crate::{BALL_RADIUS, CONTROL_RADIUS};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Numbers per frame.
pub const FRAME_DIM: usize = 174;
/// Numbers the network predicts per frame (slots 0–27).
pub const NET_FRAME_DIM: usize = 168;
/// Offset of the root position slot.
pub const ROOT_POS: usize = 144;
/// Offset of the relative ball position (× w_b).
pub const BALL_REL: usize = 150;
/// Offset of the ball velocity.
pub const BALL_VEL: usize = 153;
/// Offset of the ball rotation 6D.
pub const BALL_ROT: usize = 156;
/// Offset of the control weight.
pub const CONTROL_WEIGHT: usize = 162;
/// Offset of the six contact labels.
pub const CONTACTS: usize = 168;
/// Control weights below this are inverted from the weight itself rather than
/// by dividing by it (see [`decode`]).
pub const RELIABLE_WEIGHT: f32 = 0.05;

/// Full state of one frame in world coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameState {
    /// The body pose.
    pub pose: Pose,
    /// Ball centre, world.
    pub ball_position: Vec3,
    /// Ball velocity, world, m/s.
    pub ball_velocity: Vec3,
    /// Ball orientation, world.
    pub ball_rotation: Quat,
    /// Contact labels.
    pub contacts: ContactLabels,
}

/// The control weight w_b = clip(1 − |ball_xz − root_xz| / 2 m, 0, 1).
pub fn control_weight(root: Vec3, ball: Vec3) -> f32 {
    let d = glam::Vec2::new(ball.x - root.x, ball.z - root.z).length();
    (1.0 - d / CONTROL_RADIUS).clamp(0.0, 1.0)
}

/// Encodes a frame relative to `reference`. With `has_ball == false` (the
/// off-the-ball skill) every ball number is zero, as in the official code.
pub fn encode(frame: &FrameState, reference: &GroundFrame, has_ball: bool) -> [f32; FRAME_DIM] {
    let mut v = [0.0f32; FRAME_DIM];
    for j in 0..JOINT_COUNT {
        let q = if j == 0 {
            reference.to_local_rotation(frame.pose.rotations[0])
        } else {
            frame.pose.rotations[j]
        };
        v[j * 6..j * 6 + 6].copy_from_slice(&quat_to_6d(q));
    }
    let root = reference.to_local_point(frame.pose.root);
    v[ROOT_POS..ROOT_POS + 3].copy_from_slice(&root.to_array());
    if has_ball {
        let w = control_weight(frame.pose.root, frame.ball_position);
        let rel = reference.to_local_vector(frame.ball_position - frame.pose.root) * w;
        v[BALL_REL..BALL_REL + 3].copy_from_slice(&rel.to_array());
        v[BALL_VEL..BALL_VEL + 3]
            .copy_from_slice(&reference.to_local_vector(frame.ball_velocity).to_array());
        v[BALL_ROT..BALL_ROT + 6].copy_from_slice(&quat_to_6d(
            reference.to_local_rotation(frame.ball_rotation),
        ));
        v[CONTROL_WEIGHT] = w;
    }
    v[CONTACTS..CONTACTS + 6].copy_from_slice(&frame.contacts.to_array());
    v
}

/// What the frame vector says about the ball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BallEstimate {
    /// The ball is within the control radius and its world position is recovered.
    Controlled {
        /// World position.
        position: Vec3,
    },
    /// The ball is outside the control radius (w_b = 0): its position is not
    /// encoded and must come from elsewhere (the ball simulator).
    Free,
}

/// A decoded frame.
#[derive(Clone, Debug, PartialEq)]
pub struct DecodedFrame {
    /// The body pose, world.
    pub pose: Pose,
    /// Ball position, if encoded.
    pub ball: BallEstimate,
    /// Ball velocity, world, m/s.
    pub ball_velocity: Vec3,
    /// Ball orientation, world.
    pub ball_rotation: Quat,
    /// Control weight as encoded (clamped to [0, 1]).
    pub control_weight: f32,
    /// Contact labels (thresholded at 0.5).
    pub contacts: ContactLabels,
}

/// Decodes a frame vector relative to `reference`.
///
/// The ball inverse is guarded: with d = |ball_xz − root_xz| and
/// b' = w_b · (ball − root), dividing by w_b amplifies errors by 1/w_b. So
/// * w_b ≥ [`RELIABLE_WEIGHT`]: ball − root = b' / w_b;
/// * 0 < w_b < [`RELIABLE_WEIGHT`] (ball 1.9–2 m away): the horizontal
///   distance comes from the weight itself, d = 2 m · (1 − w_b), the direction
///   from b', and the height is clamped to [radius, 3 m];
/// * w_b ≈ 0, or b' too small to give a direction: [`BallEstimate::Free`].
///
/// The recovered horizontal distance never exceeds the 2 m control radius, so
/// the ball's world position cannot blow up.
pub fn decode(v: &[f32; FRAME_DIM], reference: &GroundFrame) -> DecodedFrame {
    let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
    for (j, r) in rotations.iter_mut().enumerate() {
        let mut d = [0.0; 6];
        d.copy_from_slice(&v[j * 6..j * 6 + 6]);
        let q = quat_from_6d(&d);
        *r = if j == 0 {
            reference.to_world_rotation(q)
        } else {
            q
        };
    }
    let root = reference.to_world_point(Vec3::new(v[ROOT_POS], v[ROOT_POS + 1], v[ROOT_POS + 2]));
    let w = v[CONTROL_WEIGHT].clamp(0.0, 1.0);
    let rel = Vec3::new(v[BALL_REL], v[BALL_REL + 1], v[BALL_REL + 2]);
    let ball = invert_ball(rel, w).map(|local| root + reference.to_world_vector(local));
    let mut rot6 = [0.0; 6];
    rot6.copy_from_slice(&v[BALL_ROT..BALL_ROT + 6]);
    let mut c = [0.0; 6];
    c.copy_from_slice(&v[CONTACTS..CONTACTS + 6]);
    DecodedFrame {
        pose: Pose { root, rotations },
        ball: match ball {
            Some(position) => BallEstimate::Controlled { position },
            None => BallEstimate::Free,
        },
        ball_velocity: reference.to_world_vector(Vec3::new(
            v[BALL_VEL],
            v[BALL_VEL + 1],
            v[BALL_VEL + 2],
        )),
        ball_rotation: reference.to_world_rotation(quat_from_6d(&rot6)),
        control_weight: w,
        contacts: ContactLabels::from_array(&c),
    }
}

/// Ball − root (reference axes) from b' and w_b, or `None` when not encoded.
fn invert_ball(rel: Vec3, w: f32) -> Option<Vec3> {
    let rel_xz = glam::Vec2::new(rel.x, rel.z);
    if w <= 1e-4 {
        return None;
    }
    let max_d = CONTROL_RADIUS * (1.0 - w);
    if w >= RELIABLE_WEIGHT {
        let mut local = rel / w;
        let d = glam::Vec2::new(local.x, local.z).length();
        if d > CONTROL_RADIUS {
            let s = CONTROL_RADIUS / d;
            local.x *= s;
            local.z *= s;
        }
        return Some(local);
    }
    let dir = rel_xz.try_normalize()?;
    let y = (rel.y / RELIABLE_WEIGHT).clamp(BALL_RADIUS, 3.0);
    Some(Vec3::new(dir.x * max_d, y, dir.y * max_d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use glam::Vec2;

    fn random_frame(rng: &mut Rng, ball_distance: f32) -> FrameState {
        let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
        for r in rotations.iter_mut() {
            *r =
                Quat::from_xyzw(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalize();
        }
        let root = Vec3::new(
            rng.range(-20.0, 20.0),
            rng.range(0.7, 1.0),
            rng.range(-20.0, 20.0),
        );
        let a = rng.range(0.0, std::f32::consts::TAU);
        FrameState {
            pose: Pose { root, rotations },
            ball_position: root
                + Vec3::new(
                    a.sin() * ball_distance,
                    BALL_RADIUS - root.y + 0.2,
                    a.cos() * ball_distance,
                ),
            ball_velocity: Vec3::new(rng.normal(), rng.normal(), rng.normal()),
            ball_rotation: Quat::from_rotation_x(rng.normal()),
            contacts: ContactLabels::from_array(&[1.0, 0.0, 1.0, 0.0, 0.0, 1.0]),
        }
    }

    #[test]
    fn encode_decode_round_trip() {
        let mut rng = Rng::new(11);
        for i in 0..100 {
            let f = random_frame(&mut rng, 0.05 + 1.8 * (i as f32 / 100.0));
            let reference = GroundFrame {
                origin: Vec2::new(rng.normal(), rng.normal()),
                yaw: rng.range(-3.0, 3.0),
            };
            let v = encode(&f, &reference, true);
            let d = decode(&v, &reference);
            assert!((d.pose.root - f.pose.root).length() < 1e-4);
            for j in 0..JOINT_COUNT {
                assert!(
                    d.pose.rotations[j].dot(f.pose.rotations[j]).abs() > 1.0 - 1e-5,
                    "joint {j}"
                );
            }
            match d.ball {
                BallEstimate::Controlled { position } => {
                    assert!((position - f.ball_position).length() < 1e-3)
                }
                BallEstimate::Free => panic!("ball within the radius must decode"),
            }
            assert!((d.ball_velocity - f.ball_velocity).length() < 1e-5);
            assert!(d.ball_rotation.dot(f.ball_rotation).abs() > 1.0 - 1e-5);
            assert_eq!(d.contacts, f.contacts);
            // The vector is stable under a second round trip.
            let again = encode(
                &FrameState {
                    pose: d.pose.clone(),
                    ball_position: f.ball_position,
                    ball_velocity: d.ball_velocity,
                    ball_rotation: d.ball_rotation,
                    contacts: d.contacts,
                },
                &reference,
                true,
            );
            for k in 0..FRAME_DIM {
                assert!(
                    (again[k].abs() - v[k].abs()).abs() < 1e-4 || (again[k] - v[k]).abs() < 1e-4
                );
            }
        }
    }

    #[test]
    fn control_weight_formula() {
        let root = Vec3::new(0.0, 0.9, 0.0);
        assert_eq!(control_weight(root, Vec3::new(0.0, 0.1, 0.0)), 1.0);
        assert!((control_weight(root, Vec3::new(1.0, 0.1, 0.0)) - 0.5).abs() < 1e-6);
        assert_eq!(control_weight(root, Vec3::new(0.0, 0.1, 5.0)), 0.0);
    }

    #[test]
    fn guarded_inverse_never_blows_up() {
        // A ball 1.99 m away (w = 0.005) with a noisy relative position: dividing
        // by w would put it 20× too far; the guard keeps it at ≤ 2 m.
        let rel = Vec3::new(0.01, 0.0007, 0.0);
        let local = invert_ball(rel + Vec3::new(0.002, 0.003, 0.0), 0.005).unwrap();
        let d = Vec2::new(local.x, local.z).length();
        assert!((d - 1.99).abs() < 1e-4, "{d}");
        assert!(local.y <= 3.0 && local.y >= BALL_RADIUS);
        // Nonsense weights and relative positions are bounded too.
        let wild = invert_ball(Vec3::new(50.0, -9.0, 80.0), 0.3).unwrap();
        assert!(Vec2::new(wild.x, wild.z).length() <= CONTROL_RADIUS + 1e-5);
        assert_eq!(invert_ball(Vec3::new(0.3, 0.1, 0.0), 0.0), None);
        assert_eq!(invert_ball(Vec3::ZERO, 0.01), None);
    }

    #[test]
    fn off_the_ball_zeroes_the_ball() {
        let mut rng = Rng::new(5);
        let f = random_frame(&mut rng, 0.5);
        let v = encode(&f, &GroundFrame::WORLD, false);
        assert!(v[BALL_REL..CONTACTS].iter().all(|x| *x == 0.0));
        assert_eq!(decode(&v, &GroundFrame::WORLD).ball, BallEstimate::Free);
    }
}
