//! Event onsets: the frame where an event skill (a shot, a celebration)
//! visibly starts, found from the motion itself so that imported clips get
//! one too.
//!
//! A shot clip is a run-up of 1.5–2.4 s (most often dribbled) and then the
//! strike; a celebration starts with 0.3–2 s of running or standing before
//! the arms go up, after a dribble of 1.2–2.2 s in most clips. A window whose past is in that lead-in and whose label is the event
//! teaches the model that the event happens "somewhere in the next 1.5 s",
//! and a model replanning every half second from its own past then puts it
//! off for ever (the rollout gap in docs/training.md). Training can keep only
//! the windows that start close to the onset ([`keeps_window`]), so that the
//! label means "now", as a key press does.

use crate::clip::Clip;
use smg_core::skeleton::joint;
use smg_core::{Skill, PAST_FRAMES};

/// Ball speed that marks a strike, m/s (a dribble touch stays under 6).
pub const STRIKE_SPEED_MPS: f32 = 8.0;
/// Frames from the start of a kick's wind-up to the strike (0.45 s).
pub const WIND_UP_FRAMES: usize = 14;
/// A celebration starts when a wrist comes within this of the neck's height, m.
pub const RAISED_WRIST_BELOW_NECK_M: f32 = 0.12;

/// The first frame of `clip`'s event, if its skill has one and it is found:
/// for a shot, the start of the wind-up before the first frame the ball
/// leaves faster than [`STRIKE_SPEED_MPS`]; for a celebration, the first
/// frame a wrist is raised to about neck height. Other skills have none.
pub fn event_onset(clip: &Clip) -> Option<usize> {
    match clip.skill {
        Skill::Shoot => strike_frame(clip).map(|s| s.saturating_sub(WIND_UP_FRAMES)),
        Skill::Celebrate => raised_arm_frame(clip),
        _ => None,
    }
}

/// The first frame whose ball speed exceeds [`STRIKE_SPEED_MPS`].
pub fn strike_frame(clip: &Clip) -> Option<usize> {
    clip.frames
        .iter()
        .position(|f| f.ball_velocity.length() > STRIKE_SPEED_MPS)
}

/// The first frame with a wrist within [`RAISED_WRIST_BELOW_NECK_M`] of the
/// neck's height.
pub fn raised_arm_frame(clip: &Clip) -> Option<usize> {
    clip.global_poses().iter().position(|g| {
        let p = &g.positions;
        let wrist = p[joint::L_WRIST].y.max(p[joint::R_WRIST].y);
        wrist > p[joint::NECK].y - RAISED_WRIST_BELOW_NECK_M
    })
}

/// Whether a training window starting at `start` is kept when windows of
/// event clips may begin their future at most `lead_frames` before the
/// event's onset (`onset` from [`event_onset`]; `None` keeps every window).
pub fn keeps_window(start: usize, onset: Option<usize>, lead_frames: usize) -> bool {
    match onset {
        Some(onset) => start + PAST_FRAMES + lead_frames >= onset,
        None => true,
    }
}

/// Frames after an event's onset within which a window's future may begin
/// and still count as starting the event ([`starts_event`]).
pub const ONSET_TAIL_FRAMES: usize = 4;

/// Whether a window starting at `start` has its future begin within
/// `lead_frames` before and [`ONSET_TAIL_FRAMES`] after the event's onset:
/// the windows that teach the model to start the event from a past that does
/// not show it yet.
pub fn starts_event(start: usize, onset: Option<usize>, lead_frames: usize) -> bool {
    match onset {
        Some(onset) => {
            let future = start + PAST_FRAMES;
            future + lead_frames >= onset && future <= onset + ONSET_TAIL_FRAMES
        }
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::six_second_clip;
    use smg_core::FPS;

    fn clip(skill: Skill, index: usize) -> Clip {
        six_second_clip(skill, index, 7)
    }

    #[test]
    fn a_shot_starts_its_wind_up_after_the_approach() {
        for index in 0..6 {
            let c = clip(Skill::Shoot, index);
            let strike = strike_frame(&c).expect("a shot clip has a strike");
            // The approach lasts 1.5–2.4 s, then the plant beside the ball.
            let t = strike as f32 / FPS;
            assert!((1.4..3.2).contains(&t), "clip {index}: strike at {t} s");
            assert_eq!(event_onset(&c), Some(strike - WIND_UP_FRAMES));
        }
    }

    #[test]
    fn a_celebration_starts_when_an_arm_goes_up() {
        let mut found = 0;
        for index in 0..12 {
            let c = clip(Skill::Celebrate, index);
            if let Some(onset) = event_onset(&c) {
                found += 1;
                let t = onset as f32 / FPS;
                // A dribble of up to 2.2 s, then 0.3–2 s before the arms go up.
                assert!(t < 5.0, "clip {index}: onset at {t} s");
            }
        }
        assert!(found >= 10, "only {found} of 12 celebrations have an onset");
    }

    #[test]
    fn dribbles_and_stands_have_no_onset_and_never_raise_their_arms() {
        for (index, skill) in [Skill::Dribble, Skill::Stand, Skill::Move]
            .into_iter()
            .enumerate()
        {
            let c = clip(skill, index);
            assert_eq!(event_onset(&c), None);
            assert_eq!(raised_arm_frame(&c), None, "{skill:?}");
            if skill == Skill::Dribble {
                assert_eq!(strike_frame(&c), None, "a dribble touch is not a strike");
            }
        }
    }

    #[test]
    fn only_windows_whose_future_starts_near_the_onset_are_kept() {
        let onset = Some(60);
        // The future starts at start + 10: kept from 60 - 10 - 6 = 44 on.
        assert!(!keeps_window(43, onset, 6));
        assert!(keeps_window(44, onset, 6));
        assert!(keeps_window(200, onset, 6));
        assert!(keeps_window(0, None, 6));
    }
}
