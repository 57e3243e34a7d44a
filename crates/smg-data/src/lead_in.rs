//! Dribbled lead-ins: most event clips (a shot, a celebration) start with the
//! player dribbling, and the clip's one skill label covers that dribble too.
//! A model given "celebrate" beside a dribbling past then learns to go on
//! dribbling for a while, the lead-in's length, and replanning from its own
//! past it puts the event off for ever.
//!
//! [`split_dribbled_lead_in`] cuts such a clip in two: the dribble, labelled
//! dribble, and the event from just before its onset ([`crate::events`]).
//! The windows that straddle the cut (a dribbling past with the event well
//! inside the future) are in neither piece. A change of label is then what
//! starts the event, as a key press does in play.

use crate::clip::Clip;
use crate::dataset::{Dataset, Split};
use crate::events::event_onset;
use crate::windows::WINDOW;
use glam::Vec2;
use smg_core::{FrameState, Skill, PAST_FRAMES};

/// Horizontal ball–pelvis distance within which the ball counts as dribbled, m.
pub const DRIBBLE_REACH_M: f32 = 1.5;
/// Ball speed above which the ball counts as dribbled, m/s (a resting ball
/// beside a standing player is not a dribble).
pub const DRIBBLE_MIN_SPEED_MPS: f32 = 0.5;

/// How [`split_dribbled_lead_in`] cuts a clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LeadInSplit {
    /// Frames before the event's onset at which the event piece's first
    /// window begins its future (the same reach as the onset windows'
    /// `lead_frames` in training).
    #[serde(default = "default_lead_frames")]
    pub lead_frames: usize,
    /// Whether shot clips are cut. Left whole, a shot's windows include its
    /// run-up under the shot's label, so the model learns the run-up as part
    /// of the shot (cut, it learns to strike within a wind-up of the key,
    /// from wherever the ball is).
    #[serde(default = "cut_by_default")]
    pub shots: bool,
    /// Whether celebration clips are cut.
    #[serde(default = "cut_by_default")]
    pub celebrations: bool,
}

fn default_lead_frames() -> usize {
    8
}

fn cut_by_default() -> bool {
    true
}

impl Default for LeadInSplit {
    fn default() -> Self {
        LeadInSplit {
            lead_frames: default_lead_frames(),
            shots: cut_by_default(),
            celebrations: cut_by_default(),
        }
    }
}

impl LeadInSplit {
    /// Whether clips of `skill` are cut.
    pub fn cuts(&self, skill: Skill) -> bool {
        match skill {
            Skill::Shoot => self.shots,
            Skill::Celebrate => self.celebrations,
            _ => false,
        }
    }
}

/// Whether the ball of `frame` is being dribbled: moving, and within
/// [`DRIBBLE_REACH_M`] of the pelvis on the ground plane.
fn ball_dribbled(frame: &FrameState) -> bool {
    let root = frame.pose.root;
    let ball = frame.ball_position;
    let gap = Vec2::new(ball.x - root.x, ball.z - root.z).length();
    gap <= DRIBBLE_REACH_M && frame.ball_velocity.length() >= DRIBBLE_MIN_SPEED_MPS
}

/// The end (exclusive) of the dribble that opens `clip` before `onset`: the
/// first frame whose ball is not dribbled, at most `onset`. `None` when that
/// dribble is shorter than a window's past (no past would show it).
pub fn dribble_end(clip: &Clip, onset: usize) -> Option<usize> {
    let onset = onset.min(clip.len());
    let end = clip.frames[..onset]
        .iter()
        .position(|f| !ball_dribbled(f))
        .unwrap_or(onset);
    (end >= PAST_FRAMES).then_some(end)
}

/// The two pieces of an event clip that starts from a dribble.
#[derive(Clone, Debug, PartialEq)]
pub struct SplitClip {
    /// Frames up to the dribble's end (at most `lead_frames` before the
    /// onset), labelled [`Skill::Dribble`]; `None` when that is shorter than
    /// a window (its windows are dropped with the lead-in).
    pub dribble: Option<Clip>,
    /// Frames from `lead_frames + PAST_FRAMES` before the onset to the end,
    /// with the clip's own label.
    pub event: Clip,
    /// The frame of the whole clip that `event` starts at.
    pub event_start: usize,
}

/// Splits an event clip whose onset ([`event_onset`]) follows a dribble at
/// least a window's past long; `None` for other clips (a skill `split` does
/// not cut, no onset, no dribble, or an event piece shorter than a window),
/// which stay as they are.
pub fn split_dribbled_lead_in(clip: &Clip, split: LeadInSplit) -> Option<SplitClip> {
    if !split.cuts(clip.skill) {
        return None;
    }
    let onset = event_onset(clip)?;
    let event_start = onset.checked_sub(split.lead_frames + PAST_FRAMES)?;
    let dribble_stop = dribble_end(clip, onset)?.min(onset - split.lead_frames);
    if clip.len() < event_start + WINDOW {
        return None;
    }
    let piece = |frames: &[FrameState], skill: Skill, suffix: &str| Clip {
        name: format!("{}#{suffix}", clip.name),
        player: clip.player,
        skill,
        trick: if skill == clip.skill {
            clip.trick
        } else {
            None
        },
        skeleton: clip.skeleton.clone(),
        frames: frames.to_vec(),
    };
    Some(SplitClip {
        dribble: (dribble_stop >= WINDOW)
            .then(|| piece(&clip.frames[..dribble_stop], Skill::Dribble, "lead-in")),
        event: piece(&clip.frames[event_start..], clip.skill, "event"),
        event_start,
    })
}

/// What [`split_training_lead_ins`] changed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LeadInReport {
    /// Training clips whose lead-in was cut off.
    pub split_clips: usize,
    /// Of those, the clips whose dribble became a dribble clip.
    pub dribble_clips: usize,
    /// Frames of those clips now labelled dribble.
    pub dribble_frames: usize,
    /// Frames between a dribble's end and the event piece's first future
    /// frame, summed: the stretch no window's future starts in any more.
    pub gap_frames: usize,
}

/// Cuts the dribbled lead-in off every training clip of `ds` that starts
/// from one ([`split_dribbled_lead_in`]); held-out clips and the normalisation
/// statistics are left as they are, so held-out losses stay comparable.
pub fn split_training_lead_ins(ds: Dataset, split: LeadInSplit) -> (Dataset, LeadInReport) {
    let Dataset {
        clips,
        split: splits,
        norm,
        source,
    } = ds;
    let mut report = LeadInReport::default();
    let mut out_clips = Vec::with_capacity(clips.len());
    let mut out_splits = Vec::with_capacity(clips.len());
    for (clip, s) in clips.into_iter().zip(splits) {
        let cut = (s == Split::Train)
            .then(|| split_dribbled_lead_in(&clip, split))
            .flatten();
        match cut {
            Some(pieces) => {
                report.split_clips += 1;
                let dribble_len = pieces.dribble.as_ref().map_or(0, Clip::len);
                report.dribble_frames += dribble_len;
                report.gap_frames += (pieces.event_start + PAST_FRAMES).saturating_sub(dribble_len);
                if let Some(dribble) = pieces.dribble {
                    report.dribble_clips += 1;
                    out_clips.push(dribble);
                    out_splits.push(s);
                }
                out_clips.push(pieces.event);
                out_splits.push(s);
            }
            None => {
                out_clips.push(clip);
                out_splits.push(s);
            }
        }
    }
    let ds = Dataset {
        clips: out_clips,
        split: out_splits,
        norm,
        source,
    };
    (ds, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::starts_event;
    use crate::synth::six_second_clip;
    use crate::windows::{window, window_starts};

    fn clip(skill: Skill, index: usize) -> Clip {
        six_second_clip(skill, index, 11)
    }

    #[test]
    fn most_event_clips_split_into_a_dribble_and_the_event_from_its_onset() {
        let lead = LeadInSplit::default();
        for skill in [Skill::Shoot, Skill::Celebrate] {
            let (mut split, mut with_dribble) = (0, 0);
            for index in 0..20 {
                let c = clip(skill, index);
                let Some(pieces) = split_dribbled_lead_in(&c, lead) else {
                    continue;
                };
                split += 1;
                let onset = event_onset(&c).expect("a split clip has an onset");
                assert_eq!(pieces.event.skill, skill);
                let Some(dribble) = &pieces.dribble else {
                    continue;
                };
                with_dribble += 1;
                assert_eq!(dribble.skill, Skill::Dribble);
                assert!(dribble.len() >= WINDOW);
                assert!(dribble.len() + lead.lead_frames <= onset);
                assert!(dribble.frames.iter().all(ball_dribbled));
                assert_eq!(dribble.frames[..], c.frames[..dribble.len()]);
                // The event piece's first window begins its future at the
                // onset's reach: it is an onset window of the whole clip.
                let event_start = pieces.event_start;
                assert!(starts_event(event_start, Some(onset), lead.lead_frames));
                assert_eq!(pieces.event.frames[0], c.frames[event_start]);
            }
            // The generator starts 60 % of celebrations and 80 % of shots
            // from a dribble; a shot's run-up is mostly shorter than a window.
            assert!(split >= 10, "{skill:?}: {split} of 20 split");
            let least = if skill == Skill::Celebrate { 6 } else { 3 };
            assert!(
                with_dribble >= least,
                "{skill:?}: {with_dribble} of 20 with a dribble clip"
            );
        }
    }

    #[test]
    fn a_skill_left_out_of_the_cut_keeps_its_clips_whole() {
        let celebrations_only = LeadInSplit {
            shots: false,
            ..LeadInSplit::default()
        };
        let split_count = |skill: Skill, lead: LeadInSplit| {
            (0..10)
                .filter(|&i| split_dribbled_lead_in(&clip(skill, i), lead).is_some())
                .count()
        };
        assert!(split_count(Skill::Shoot, LeadInSplit::default()) > 0);
        assert_eq!(split_count(Skill::Shoot, celebrations_only), 0);
        assert_eq!(
            split_count(Skill::Celebrate, celebrations_only),
            split_count(Skill::Celebrate, LeadInSplit::default())
        );
        let parsed: LeadInSplit =
            serde_json::from_str(r#"{"shots": false}"#).expect("a valid data section");
        assert_eq!(parsed, celebrations_only);
    }

    #[test]
    fn clips_without_a_dribbled_lead_in_stay_whole() {
        for (index, skill) in [Skill::Dribble, Skill::Stand, Skill::Move, Skill::Trick]
            .into_iter()
            .enumerate()
        {
            assert_eq!(
                split_dribbled_lead_in(&clip(skill, index), LeadInSplit::default()),
                None
            );
        }
        // A celebration beside a resting ball has no dribble to cut off.
        let mut c = clip(Skill::Celebrate, 3);
        for f in &mut c.frames {
            f.ball_velocity = glam::Vec3::ZERO;
        }
        assert_eq!(split_dribbled_lead_in(&c, LeadInSplit::default()), None);
    }

    #[test]
    fn only_training_clips_are_split_and_every_window_keeps_its_frames() {
        let clips: Vec<Clip> = (0..8)
            .map(|i| clip([Skill::Shoot, Skill::Celebrate][i % 2], i))
            .collect();
        let mut ds = Dataset::build(clips, 5, "test".into()).expect("a valid dataset");
        ds.split = (0..8)
            .map(|i| if i < 6 { Split::Train } else { Split::Test })
            .collect();
        let before = ds.clone();
        let (after, report) = split_training_lead_ins(ds, LeadInSplit::default());
        assert!(report.dribble_clips >= 2, "{report:?}");
        assert_eq!(after.clips.len(), before.clips.len() + report.dribble_clips);
        assert_eq!(after.norm, before.norm);
        let held_out = |d: &Dataset| d.clips_in(Split::Test).cloned().collect::<Vec<_>>();
        assert_eq!(held_out(&after), held_out(&before));
        // Every window of a piece is a window of its clip with the piece's label.
        for c in after.clips_in(Split::Train) {
            let Some((name, _)) = c.name.split_once('#') else {
                continue;
            };
            let whole = before
                .clips
                .iter()
                .find(|w| w.name == name)
                .expect("a piece comes from a clip");
            let offset = (0..=whole.len() - c.len())
                .find(|&o| whole.frames[o] == c.frames[0])
                .expect("a piece is a run of its clip's frames");
            for start in window_starts(c, 9) {
                let piece = window(c, start).expect("a window of the piece");
                let orig = window(whole, start + offset).expect("the same window of the clip");
                assert_eq!(piece.motion, orig.motion);
                assert_eq!(piece.skill, c.skill.index());
            }
        }
    }
}
