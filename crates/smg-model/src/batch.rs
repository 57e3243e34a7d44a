//! Training batches: windows of the dataset, normalised, on the host.

use smg_core::frame::{FRAME_DIM, NET_FRAME_DIM};
use smg_core::trajectory::{
    command_goal, command_velocity_at, TrajSample, COMMAND_LOOKAHEAD_FRAMES, TRAJ_DIM,
};
use smg_core::{NormStats, Rng, Skill, FUTURE_FRAMES, PAST_FRAMES};
use smg_data::dataset::{Dataset, Split};
use smg_data::events::{event_onset, keeps_window, starts_event};
use smg_data::windows::{window, window_starts};

/// Which windows a split offers: (clip index, start frame).
#[derive(Clone, Debug, PartialEq)]
pub struct WindowIndex {
    /// (clip, start) pairs.
    pub entries: Vec<(usize, usize)>,
}

impl WindowIndex {
    /// Windows of `split` with `stride` frames between starts.
    pub fn new(ds: &Dataset, split: Split, stride: usize) -> Self {
        let mut entries = Vec::new();
        for (k, (c, s)) in ds.clips.iter().zip(&ds.split).enumerate() {
            if *s == split {
                entries.extend(window_starts(c, stride).map(|st| (k, st)));
            }
        }
        WindowIndex { entries }
    }

    /// Only the windows of event clips that begin their future at most
    /// `lead_frames` before the event's onset (`smg_data::events`); every
    /// window when `lead_frames` is `None`.
    pub fn near_events(mut self, ds: &Dataset, lead_frames: Option<usize>) -> Self {
        if let Some(lead) = lead_frames {
            let onsets: Vec<Option<usize>> = ds.clips.iter().map(event_onset).collect();
            self.entries
                .retain(|&(clip, start)| keeps_window(start, onsets[clip], lead));
        }
        self
    }

    /// Each window whose future begins at an event's onset (up to
    /// `lead_frames` before it, [`smg_data::events::starts_event`]) appears
    /// `copies` times in all, so that batches hold more of the moments a key
    /// press starts a shot or a celebration; unchanged when `oversample` is
    /// `None` or the copies are 1.
    pub fn oversample_onsets(mut self, ds: &Dataset, oversample: Option<OnsetOversample>) -> Self {
        let Some(o) = oversample else { return self };
        if o.copies <= 1 {
            return self;
        }
        let onsets: Vec<Option<usize>> = ds.clips.iter().map(event_onset).collect();
        let extra: Vec<(usize, usize)> = self
            .entries
            .iter()
            .filter(|&&(clip, start)| starts_event(start, onsets[clip], o.lead_frames))
            .copied()
            .collect();
        for _ in 1..o.copies {
            self.entries.extend_from_slice(&extra);
        }
        self
    }

    /// Each window of a clip labelled `o.skill` appears `o.copies` times in
    /// all, so that a skill the model renders weakly (by the evaluation's
    /// classifier) weighs more in the loss; unchanged when `oversample` is
    /// `None` or the copies are 1.
    pub fn oversample_skill(mut self, ds: &Dataset, oversample: Option<SkillOversample>) -> Self {
        let Some(o) = oversample else { return self };
        if o.copies <= 1 {
            return self;
        }
        let extra: Vec<(usize, usize)> = self
            .entries
            .iter()
            .filter(|&&(clip, _)| ds.clips[clip].skill == o.skill)
            .copied()
            .collect();
        for _ in 1..o.copies {
            self.entries.extend_from_slice(&extra);
        }
        self
    }

    /// The training windows a schedule asks for: `stride` apart, event clips
    /// cut to their onsets ([`WindowIndex::near_events`]), onsets and one
    /// skill repeated ([`WindowIndex::oversample_onsets`],
    /// [`WindowIndex::oversample_skill`]).
    pub fn training(ds: &Dataset, o: &crate::train::OptimSchedule) -> Self {
        WindowIndex::new(ds, Split::Train, o.stride)
            .near_events(ds, o.event_lead_frames)
            .oversample_onsets(ds, o.onset_oversample)
            .oversample_skill(ds, o.skill_oversample)
    }

    /// Number of windows.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// `n` windows drawn uniformly with replacement.
    pub fn sample(&self, rng: &mut Rng, n: usize) -> Vec<(usize, usize)> {
        (0..n)
            .map(|_| self.entries[rng.below(self.entries.len())])
            .collect()
    }

    /// `n` windows spread evenly over the index (a fixed evaluation set).
    pub fn spread(&self, n: usize) -> Vec<(usize, usize)> {
        let n = n.min(self.entries.len()).max(1);
        (0..n)
            .map(|i| self.entries[i * self.entries.len() / n])
            .collect()
    }
}

/// How [`WindowIndex::oversample_onsets`] repeats the windows at an event's onset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct OnsetOversample {
    /// Copies of each onset window in all (1 leaves the index as it is).
    pub copies: usize,
    /// How many frames before the onset a window's future may begin.
    #[serde(default = "default_onset_lead_frames")]
    pub lead_frames: usize,
}

/// How [`WindowIndex::oversample_skill`] repeats the windows of one skill.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SkillOversample {
    /// The skill whose clips' windows are repeated.
    pub skill: Skill,
    /// Copies of each of its windows in all (1 leaves the index as it is).
    pub copies: usize,
}

fn default_onset_lead_frames() -> usize {
    8
}

/// What target point G a training window gives the trajectory model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalPoint {
    /// The window's last future sample, position and facing (the official code).
    #[default]
    Endpoint,
    /// The goal the runtime builds from a command ([`command_goal`]), with the
    /// command read off the window's future as the evaluation reads it
    /// ([`command_velocity_at`]: the displacement over the next half second):
    /// training and play then give the model the same kind of G.
    Command,
    /// [`GoalPoint::Command`] for the skills the arrows steer, the endpoint
    /// for shoot and celebrate: the skills whose path the runtime takes from
    /// the model rather than from the arrows (`smg_runtime::hfte::HfteParams::committed`),
    /// so that the model keeps drawing their own path (the run-up slowing to
    /// the plant, the celebration's run) instead of the command's line.
    CommandWhileSteering,
}

impl GoalPoint {
    /// Whether a window of `skill` (by [`Skill::index`]) is given the
    /// command's G (else its endpoint).
    pub fn uses_command(self, skill: usize) -> bool {
        let shaped = [Skill::Shoot.index(), Skill::Celebrate.index()].contains(&skill);
        match self {
            GoalPoint::Endpoint => false,
            GoalPoint::Command => true,
            GoalPoint::CommandWhileSteering => !shaped,
        }
    }
}

/// G of a window's trajectory (`[past + future][8]`, relative to its last past frame).
fn window_goal(trajectory: &[[f32; TRAJ_DIM]], skill: usize, goal: GoalPoint) -> [f32; TRAJ_DIM] {
    if !goal.uses_command(skill) {
        return trajectory[PAST_FRAMES + FUTURE_FRAMES - 1];
    }
    // Only the samples the command's reading looks at, from the last past frame on.
    let origin = PAST_FRAMES - 1;
    let end = (origin + COMMAND_LOOKAHEAD_FRAMES + 1).min(trajectory.len());
    let path: Vec<TrajSample> = trajectory[origin..end]
        .iter()
        .map(TrajSample::decode)
        .collect();
    command_goal(command_velocity_at(&path, 0)).encode()
}

/// A normalised batch in row-major host memory.
#[derive(Clone, Debug, PartialEq)]
pub struct HostBatch {
    /// Batch size.
    pub size: usize,
    /// Skill index per window.
    pub skill: Vec<usize>,
    /// Past trajectory `[b, 10, 8]`.
    pub past_traj: Vec<f32>,
    /// Future trajectory `[b, 45, 8]`.
    pub future_traj: Vec<f32>,
    /// Target point G `[b, 8]` ([`GoalPoint`]; by default the last future sample, as in the official code).
    pub goal: Vec<f32>,
    /// Past motion `[b, 10, 168]`.
    pub past_motion: Vec<f32>,
    /// Future motion `[b, 45, 168]`.
    pub future_motion: Vec<f32>,
    /// Ground-truth contacts of the future `[b, 45, 6]` (0/1).
    pub contacts: Vec<f32>,
    /// The (clip, start frame) of each window.
    pub windows: Vec<(usize, usize)>,
}

/// Builds a batch of the given windows, normalised with the dataset's
/// statistics, G the official code's ([`GoalPoint::Endpoint`]).
pub fn make_batch(ds: &Dataset, windows: &[(usize, usize)]) -> HostBatch {
    make_batch_with_goal(ds, windows, GoalPoint::Endpoint)
}

/// [`make_batch`] with the given kind of target point G.
pub fn make_batch_with_goal(
    ds: &Dataset,
    windows: &[(usize, usize)],
    goal: GoalPoint,
) -> HostBatch {
    let motion = &ds.norm.motion;
    let traj = &ds.norm.trajectory;
    let mut b = HostBatch {
        size: windows.len(),
        skill: Vec::with_capacity(windows.len()),
        past_traj: Vec::new(),
        future_traj: Vec::new(),
        goal: Vec::new(),
        past_motion: Vec::new(),
        future_motion: Vec::new(),
        contacts: Vec::new(),
        windows: Vec::with_capacity(windows.len()),
    };
    let norm = |v: &[f32], s: &NormStats, out: &mut Vec<f32>| {
        for (k, x) in v.iter().enumerate() {
            out.push((x - s.mean[k]) / s.std[k]);
        }
    };
    for &(c, start) in windows {
        let Some(w) = window(&ds.clips[c], start) else {
            continue;
        };
        b.skill.push(w.skill);
        b.windows.push((c, start));
        for (i, t) in w.trajectory.iter().enumerate() {
            if i < PAST_FRAMES {
                norm(t, traj, &mut b.past_traj);
            } else {
                norm(t, traj, &mut b.future_traj);
            }
        }
        norm(
            &window_goal(&w.trajectory, w.skill, goal),
            traj,
            &mut b.goal,
        );
        for (i, m) in w.motion.iter().enumerate() {
            let dst = if i < PAST_FRAMES {
                &mut b.past_motion
            } else {
                &mut b.future_motion
            };
            norm(&m[..NET_FRAME_DIM], motion, dst);
            if i >= PAST_FRAMES {
                b.contacts.extend_from_slice(&m[NET_FRAME_DIM..FRAME_DIM]);
            }
        }
    }
    b.size = b.skill.len();
    debug_assert_eq!(b.past_traj.len(), b.size * PAST_FRAMES * TRAJ_DIM);
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use smg_data::synth::{generate_clip, ClipSpec};

    /// Window `k`'s normalised G in a batch.
    fn goal_of(b: &HostBatch, k: usize) -> &[f32] {
        &b.goal[k * TRAJ_DIM..(k + 1) * TRAJ_DIM]
    }

    fn shot_dribble_celebration() -> Dataset {
        let clips: Vec<_> = [Skill::Shoot, Skill::Dribble, Skill::Celebrate]
            .into_iter()
            .enumerate()
            .map(|(index, skill)| {
                let spec = ClipSpec {
                    index,
                    player: index as u32,
                    skill,
                    trick: None,
                    seconds: 6.0,
                };
                generate_clip(&spec, 3)
            })
            .collect();
        let mut ds = Dataset::build(clips, 3, "test".into()).expect("a valid dataset");
        ds.split = vec![Split::Train; 3];
        ds
    }

    #[test]
    fn oversampling_repeats_only_the_windows_at_an_onset() {
        let ds = shot_dribble_celebration();
        let all = WindowIndex::new(&ds, Split::Train, 1);
        let once = OnsetOversample {
            copies: 1,
            lead_frames: 8,
        };
        assert_eq!(all.clone().oversample_onsets(&ds, Some(once)), all);
        let more = all
            .clone()
            .oversample_onsets(&ds, Some(OnsetOversample { copies: 4, ..once }));
        let count =
            |idx: &WindowIndex, clip: usize| idx.entries.iter().filter(|e| e.0 == clip).count();
        assert_eq!(count(&more, 1), count(&all, 1), "a dribble has no onset");
        // The shot's onset windows: futures from 8 frames before to 4 after.
        let onset = event_onset(&ds.clips[0]).expect("the shot has an onset");
        let at_onset = 8 + smg_data::events::ONSET_TAIL_FRAMES + 1;
        assert_eq!(count(&more, 0), count(&all, 0) + 3 * at_onset);
        assert!(more.entries[all.len()..]
            .iter()
            .all(|&(c, st)| c != 0 || st + PAST_FRAMES + 8 >= onset));
        assert!(
            count(&more, 2) > count(&all, 2),
            "the celebration's onset repeats"
        );
    }

    #[test]
    fn skill_oversampling_repeats_every_window_of_that_skill_only() {
        let ds = shot_dribble_celebration();
        let all = WindowIndex::new(&ds, Split::Train, 1);
        let celebrate = |copies| SkillOversample {
            skill: Skill::Celebrate,
            copies,
        };
        assert_eq!(all.clone().oversample_skill(&ds, None), all);
        assert_eq!(all.clone().oversample_skill(&ds, Some(celebrate(1))), all);
        let more = all.clone().oversample_skill(&ds, Some(celebrate(3)));
        let count =
            |idx: &WindowIndex, clip: usize| idx.entries.iter().filter(|e| e.0 == clip).count();
        assert_eq!(count(&more, 0), count(&all, 0), "the shot is not repeated");
        assert_eq!(
            count(&more, 1),
            count(&all, 1),
            "the dribble is not repeated"
        );
        assert_eq!(count(&more, 2), 3 * count(&all, 2));
        let parsed: SkillOversample =
            serde_json::from_str(r#"{"skill": "Celebrate", "copies": 3}"#).expect("valid JSON");
        assert_eq!(parsed, celebrate(3));
    }

    #[test]
    fn near_events_drops_only_the_lead_in_of_event_clips() {
        let ds = shot_dribble_celebration();
        let all = WindowIndex::new(&ds, Split::Train, 1);
        assert_eq!(all.clone().near_events(&ds, None), all);
        let near = all.clone().near_events(&ds, Some(6));
        let count =
            |idx: &WindowIndex, clip: usize| idx.entries.iter().filter(|e| e.0 == clip).count();
        assert_eq!(
            count(&near, 1),
            count(&all, 1),
            "a dribble keeps every window"
        );
        let onset = event_onset(&ds.clips[0]).expect("the shot has an onset");
        assert_eq!(count(&all, 0) - count(&near, 0), onset - PAST_FRAMES - 6);
        assert!(near
            .entries
            .iter()
            .all(|&(c, st)| c != 0 || st + PAST_FRAMES + 6 >= onset));
        assert!(
            count(&near, 2) < count(&all, 2),
            "the celebration's lead-in goes"
        );
    }

    #[test]
    fn command_goal_is_the_half_second_velocity_carried_to_the_horizon() {
        let ds = shot_dribble_celebration();
        let windows = [(1, 0), (1, 37), (0, 20)];
        let endpoint = make_batch(&ds, &windows);
        let command = make_batch_with_goal(&ds, &windows, GoalPoint::Command);
        assert_eq!(endpoint.future_traj, command.future_traj, "only G differs");
        let traj = &ds.norm.trajectory;
        let raw = |v: &[f32]| -> Vec<f32> {
            v.iter()
                .enumerate()
                .map(|(k, x)| x * traj.std[k] + traj.mean[k])
                .collect()
        };
        for (k, &(clip, start)) in windows.iter().enumerate() {
            let w = window(&ds.clips[clip], start).expect("a window");
            let g = raw(goal_of(&command, k));
            let end = raw(goal_of(&endpoint, k));
            let p15 = w.trajectory[PAST_FRAMES - 1 + 15];
            // G lies three half-seconds along the first half second's displacement.
            assert!((g[0] - 3.0 * p15[0]).abs() < 1e-4 && (g[1] - 3.0 * p15[1]).abs() < 1e-4);
            let last = w.trajectory[PAST_FRAMES + FUTURE_FRAMES - 1];
            assert!(end.iter().zip(&last).all(|(a, b)| (a - b).abs() < 1e-4));
            let decoded = TrajSample::decode(&g.clone().try_into().expect("8 numbers"));
            let speed = (p15[0].hypot(p15[1])) * 2.0;
            if speed > 0.3 {
                let travel = p15[0].atan2(p15[1]);
                let off = smg_core::rotation::wrap_angle(decoded.yaw - travel).abs();
                assert!(off < 1e-3, "G faces the command's direction");
            }
        }
    }

    #[test]
    fn while_steering_the_shot_and_the_celebration_keep_their_endpoint() {
        let ds = shot_dribble_celebration();
        let windows = [(0, 20), (1, 20), (2, 20)];
        let endpoint = make_batch(&ds, &windows);
        let command = make_batch_with_goal(&ds, &windows, GoalPoint::Command);
        let mixed = make_batch_with_goal(&ds, &windows, GoalPoint::CommandWhileSteering);
        assert_eq!(
            goal_of(&mixed, 0),
            goal_of(&endpoint, 0),
            "the shot keeps its endpoint"
        );
        assert_eq!(
            goal_of(&mixed, 1),
            goal_of(&command, 1),
            "the dribble takes the command"
        );
        assert_eq!(
            goal_of(&mixed, 2),
            goal_of(&endpoint, 2),
            "the celebration keeps its endpoint"
        );
        assert_ne!(goal_of(&command, 0), goal_of(&endpoint, 0));
    }
}
