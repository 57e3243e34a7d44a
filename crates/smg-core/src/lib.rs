//! Motion representation for the SMGDiff playground.
//!
//! This crate has no machine-learning dependency: it is the shared vocabulary
//! of every later stage (data, models, runtime, web). Conventions:
//!
//! * Y is up, the ground is the XZ plane, lengths are metres, 30 frames per second.
//! * A character at zero yaw faces +Z; its left is +X (SMPL's convention).
//! * Quaternions are glam's (x, y, z, w); rotation matrices act on column vectors.
//! * "6D" is the first two **rows** of a rotation matrix (Zhou et al., as CAMDM uses it).

pub mod ball_decode;
pub mod contact;
pub mod fk;
pub mod frame;
pub mod ik;
pub mod mutate;
pub mod normalize;
pub mod rng;
pub mod rotation;
pub mod skeleton;
pub mod skill;
pub mod trajectory;

pub use contact::{ContactLabels, ContactThresholds};
pub use fk::{forward_kinematics, Pose};
pub use frame::{FrameState, FRAME_DIM};
pub use normalize::NormStats;
pub use rng::Rng;
pub use skeleton::{BodyProportions, Skeleton, JOINT_COUNT};
pub use skill::{Skill, Trick};
pub use trajectory::{GroundFrame, TrajSample, TRAJ_DIM};

/// Frames per second of every clip, window and generated motion.
pub const FPS: f32 = 30.0;
/// Past frames the models condition on (paper: P = 10).
pub const PAST_FRAMES: usize = 10;
/// Future frames the models predict (paper: F = 45).
pub const FUTURE_FRAMES: usize = 45;
/// Ball radius in metres: the paper's Unity ball (FIFA size 5, 0.11 m); the
/// official code's preprocessing uses 0.1075 m, a difference below capture noise.
pub const BALL_RADIUS: f32 = 0.11;
/// Radius around the root inside which the ball counts as controlled (paper: r = 2 m).
pub const CONTROL_RADIUS: f32 = 2.0;
