//! A motion clip: one player performing one skill.

use serde::{Deserialize, Serialize};
use smg_core::fk::{forward_kinematics, GlobalPose};
use smg_core::{FrameState, Skeleton, Skill, Trick};

/// A clip of world-space frames at 30 Hz.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    /// A readable name ("synth/000123_dribble", or the imported file's name).
    pub name: String,
    /// Player id (0.. for synthetic players; imported clips number their files' players).
    pub player: u32,
    /// The skill label.
    pub skill: Skill,
    /// The trick, for trick clips whose move is known.
    pub trick: Option<Trick>,
    /// The player's skeleton.
    pub skeleton: Skeleton,
    /// The frames.
    pub frames: Vec<FrameState>,
}

impl Clip {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether the clip has no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Global joint positions and rotations of every frame.
    pub fn global_poses(&self) -> Vec<GlobalPose> {
        self.frames
            .iter()
            .map(|f| forward_kinematics(&self.skeleton, &f.pose))
            .collect()
    }
}
