//! The motion the controller starts from: ten frames of a player standing
//! with the ball at their feet (made by `smg data start-motion` from the
//! generator, committed as `weights/start.json` and built into the crate).

use serde::{Deserialize, Serialize};
use smg_core::{FrameState, PAST_FRAMES};

/// Frames to start from (at least ten), in play coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartMotion {
    /// Where it came from.
    pub source: String,
    /// The frames, oldest first.
    pub frames: Vec<FrameState>,
}

/// A start motion that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StartMotionError {
    /// Not valid JSON of the right shape.
    #[error("start motion: {0}")]
    Json(#[from] serde_json::Error),
    /// Too few frames or non-finite numbers.
    #[error("start motion: {0}")]
    Invalid(String),
}

impl StartMotion {
    /// Parses and checks a start motion.
    pub fn from_json(text: &str) -> Result<Self, StartMotionError> {
        let m: StartMotion = serde_json::from_str(text)?;
        if m.frames.len() < PAST_FRAMES {
            return Err(StartMotionError::Invalid(format!(
                "{} frames, {PAST_FRAMES} needed",
                m.frames.len()
            )));
        }
        for (i, f) in m.frames.iter().enumerate() {
            if !(f.pose.root.is_finite()
                && f.pose.rotations.iter().all(|q| q.is_finite())
                && f.ball_position.is_finite()
                && f.ball_velocity.is_finite())
            {
                return Err(StartMotionError::Invalid(format!(
                    "frame {i} has a non-finite number"
                )));
            }
        }
        Ok(m)
    }

    /// The standing start built into the crate.
    pub fn standing() -> Self {
        StartMotion::from_json(include_str!("../../../weights/start.json"))
            .expect("the committed start motion is valid")
    }
}
