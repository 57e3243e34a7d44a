//! Training windows: 10 past + 45 future frames, canonicalised relative to
//! the last past frame, as 174-number frames and 8-number trajectory samples.

use crate::clip::Clip;
use smg_core::frame::{encode, FRAME_DIM};
use smg_core::trajectory::{TrajSample, TRAJ_DIM};
use smg_core::{GroundFrame, FUTURE_FRAMES, PAST_FRAMES};

/// Frames in a window.
pub const WINDOW: usize = PAST_FRAMES + FUTURE_FRAMES;

/// One training window.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// Skill index.
    pub skill: usize,
    /// The reference (last past frame) in world coordinates.
    pub reference: GroundFrame,
    /// 55 frames × 174 numbers, relative to the reference.
    pub motion: Vec<[f32; FRAME_DIM]>,
    /// 55 trajectory samples × 8 numbers, relative to the reference.
    pub trajectory: Vec<[f32; TRAJ_DIM]>,
}

/// The ground frame under frame `i` of a clip (root position, facing yaw).
pub fn ground_frame(clip: &Clip, i: usize) -> GroundFrame {
    let p = &clip.frames[i].pose;
    GroundFrame::from_root(p.root, p.rotations[0])
}

/// The window of `clip` starting at frame `start` (needs `start + 55 ≤ len`).
pub fn window(clip: &Clip, start: usize) -> Option<Window> {
    if start + WINDOW > clip.len() {
        return None;
    }
    let reference = ground_frame(clip, start + PAST_FRAMES - 1);
    let has_ball = clip.skill.has_ball();
    let motion = (start..start + WINDOW)
        .map(|i| encode(&clip.frames[i], &reference, has_ball))
        .collect();
    let trajectory = (start..start + WINDOW)
        .map(|i| TrajSample::from_frame(&reference.to_local_frame(&ground_frame(clip, i))).encode())
        .collect();
    Some(Window {
        skill: clip.skill.index(),
        reference,
        motion,
        trajectory,
    })
}

/// Start frames of the windows of a clip with `stride`.
pub fn window_starts(clip: &Clip, stride: usize) -> impl Iterator<Item = usize> {
    let n = clip.len();
    (0..n.saturating_sub(WINDOW - 1)).step_by(stride.max(1))
}

/// The whole of a clip shorter than a window, relative to its tenth frame
/// (or its last, if shorter): for statistics of tiny imported sets.
pub fn short_window(clip: &Clip) -> Option<Window> {
    if clip.is_empty() {
        return None;
    }
    let reference = ground_frame(clip, (PAST_FRAMES - 1).min(clip.len() - 1));
    let has_ball = clip.skill.has_ball();
    Some(Window {
        skill: clip.skill.index(),
        reference,
        motion: clip
            .frames
            .iter()
            .map(|f| encode(f, &reference, has_ball))
            .collect(),
        trajectory: (0..clip.len())
            .map(|i| {
                TrajSample::from_frame(&reference.to_local_frame(&ground_frame(clip, i))).encode()
            })
            .collect(),
    })
}
