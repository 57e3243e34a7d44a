//! The pinned session the browser tests compare against: the committed
//! weights, seed 3, dribbling right for 10 frames with 2 denoising steps and
//! the last one guided (so the guidance path runs on the device too).

use crate::session::{FrameOut, SessionOptions};
use serde::{Deserialize, Serialize};

/// Options of the golden session.
pub fn options() -> SessionOptions {
    SessionOptions {
        seed: 3,
        steps: Some(2),
        guidance: Some("end1".into()),
        ..Default::default()
    }
}

/// Frames played in the golden session.
pub const FRAMES: usize = 10;

/// What is pinned: joint positions and ball of every frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Golden {
    /// How it was made.
    pub about: String,
    /// Joint positions per frame (24 × 3).
    pub joints: Vec<Vec<f32>>,
    /// Ball centre per frame.
    pub balls: Vec<[f32; 3]>,
}

impl Golden {
    /// From played frames.
    pub fn from_frames(frames: &[FrameOut]) -> Self {
        Golden {
            about: "native CPU (flex) session: committed weights, seed 3, steps 2, guidance end1, input right + dribble, 10 frames; regenerate with SMG_UPDATE_GOLDEN=1 cargo test -p smg-wasm".into(),
            joints: frames.iter().map(|f| f.joints.clone()).collect(),
            balls: frames.iter().map(|f| f.ball).collect(),
        }
    }

    /// Largest joint or ball distance to another run, metres.
    pub fn max_difference(&self, other: &Golden) -> f32 {
        let mut worst = 0.0f32;
        for (a, b) in self.joints.iter().zip(&other.joints) {
            for (x, y) in a.chunks_exact(3).zip(b.chunks_exact(3)) {
                worst = worst.max(
                    ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt(),
                );
            }
        }
        for (a, b) in self.balls.iter().zip(&other.balls) {
            worst = worst.max(
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt(),
            );
        }
        if self.joints.len() != other.joints.len() {
            return f32::INFINITY;
        }
        worst
    }
}
