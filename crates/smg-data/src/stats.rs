//! Dataset statistics: frames per skill and trick, ground-truth foot sliding
//! by the paper's metric, penetration, contact rates and their agreement with
//! the threshold rule, ball speeds, and the split.

use crate::clip::Clip;
use crate::dataset::{Dataset, Split};
use crate::quality::{measure, FootSlideSums};
use rayon::prelude::*;
use serde::Serialize;
use smg_core::{Skill, Trick, FPS};

/// Statistics of one skill.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct SkillStats {
    /// Skill name.
    pub skill: String,
    /// Clips.
    pub clips: usize,
    /// Frames.
    pub frames: usize,
    /// The paper's foot-sliding metric over these clips (toe slide / root motion).
    pub foot_sliding: f64,
    /// Mean toe displacement per toe-contact frame, cm.
    pub toe_slide_cm: f64,
    /// Largest displacement of a toe labelled in ground contact, cm.
    pub max_stance_slide_cm: f32,
    /// Deepest joint below the ground, cm.
    pub max_penetration_cm: f32,
    /// Share of frames with each contact (l/r ankle–ground, l/r foot–ground, l/r foot–ball).
    pub contact_rate: [f32; 6],
    /// Agreement of the event labels with the threshold rule, per slot.
    pub contact_agreement: [f32; 6],
    /// Ball-contact frames whose foot is within 0.15 m of the ball, share.
    pub touches_within_reach: f32,
    /// Ball velocity jumps no foot or ground explains.
    pub unexplained_ball_changes: usize,
    /// Mean ball speed, m/s.
    pub ball_speed_mean: f32,
    /// Largest ball speed, m/s.
    pub ball_speed_max: f32,
    /// Mean root speed, m/s.
    pub root_speed_mean: f32,
    /// Pelvis height as a share of the player's standing pelvis height: mean over frames.
    pub pelvis_height_share_mean: f32,
    /// The same share's 10th percentile over frames.
    pub pelvis_height_share_p10: f32,
    /// Mean horizontal distance from the pelvis to the ball while the player runs
    /// faster than 4 m/s with the ball (dribble only), m.
    pub ball_distance_at_speed_m: f32,
}

/// Statistics of a dataset.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct DatasetStats {
    /// Clips.
    pub clips: usize,
    /// Frames.
    pub frames: usize,
    /// Hours of motion.
    pub hours: f32,
    /// Distinct players.
    pub players: usize,
    /// Train clips.
    pub train_clips: usize,
    /// Test clips.
    pub test_clips: usize,
    /// Players that appear only in test.
    pub test_only_players: Vec<u32>,
    /// Per skill, then "all".
    pub skills: Vec<SkillStats>,
    /// Frames per trick.
    pub trick_frames: Vec<(String, usize)>,
    /// Pelvis height as a share of standing per trick: (name, mean, p10).
    pub trick_pelvis_share: Vec<(String, f32, f32)>,
}

/// Computes the statistics (clips are measured in parallel).
pub fn compute(ds: &Dataset) -> DatasetStats {
    let measured: Vec<_> = ds.clips.par_iter().map(measure).collect();
    let mut out = DatasetStats {
        clips: ds.clips.len(),
        frames: ds.frames(),
        hours: ds.frames() as f32 / FPS / 3600.0,
        train_clips: ds.split.iter().filter(|s| **s == Split::Train).count(),
        test_clips: ds.split.iter().filter(|s| **s == Split::Test).count(),
        ..Default::default()
    };
    let mut players: Vec<u32> = ds.clips.iter().map(|c| c.player).collect();
    players.sort_unstable();
    players.dedup();
    out.players = players.len();
    out.test_only_players = players
        .iter()
        .copied()
        .filter(|p| {
            ds.clips
                .iter()
                .zip(&ds.split)
                .all(|(c, s)| c.player != *p || *s == Split::Test)
        })
        .collect();
    let groups: Vec<Option<Skill>> = Skill::ALL
        .iter()
        .copied()
        .map(Some)
        .chain(std::iter::once(None))
        .collect();
    for g in groups {
        let mut s = SkillStats {
            skill: g
                .map(|k| k.name().to_string())
                .unwrap_or_else(|| "all".into()),
            ..Default::default()
        };
        let mut slide = FootSlideSums::default();
        let (mut contacts, mut agree) = ([0f64; 6], [0f64; 6]);
        let (mut reach, mut touches) = (0usize, 0usize);
        let (mut ball_sum, mut ball_n, mut root_sum) = (0f64, 0usize, 0f64);
        let mut pelvis_shares: Vec<f32> = Vec::new();
        let (mut lead_sum, mut lead_n) = (0f64, 0usize);
        for (c, q) in ds.clips.iter().zip(&measured) {
            if g.map(|k| k != c.skill).unwrap_or(false) {
                continue;
            }
            s.clips += 1;
            s.frames += c.len();
            slide.add(&q.slide);
            s.max_stance_slide_cm = s.max_stance_slide_cm.max(q.max_stance_slide * 100.0);
            s.max_penetration_cm = s.max_penetration_cm.max(q.penetration * 100.0);
            s.unexplained_ball_changes += q.unexplained_ball_changes;
            reach += q.ball_contacts_within_reach;
            touches += q.ball_contact_frames;
            for k in 0..6 {
                agree[k] += q.agreement[k] as f64 * c.len() as f64;
            }
            pelvis_shares.extend(pelvis_shares_of(c));
            for (i, f) in c.frames.iter().enumerate() {
                for (k, v) in f.contacts.to_array().iter().enumerate() {
                    contacts[k] += *v as f64;
                }
                if c.skill.has_ball() {
                    let v = f.ball_velocity.length();
                    ball_sum += v as f64;
                    ball_n += 1;
                    s.ball_speed_max = s.ball_speed_max.max(v);
                }
                if i > 0 {
                    let d = f.pose.root - c.frames[i - 1].pose.root;
                    let speed = glam::Vec2::new(d.x, d.z).length() * FPS;
                    root_sum += speed as f64;
                    if c.skill == Skill::Dribble && speed > 4.0 {
                        let to_ball = f.ball_position - f.pose.root;
                        lead_sum += glam::Vec2::new(to_ball.x, to_ball.z).length() as f64;
                        lead_n += 1;
                    }
                }
            }
        }
        let n = s.frames.max(1) as f64;
        s.foot_sliding = slide.value();
        s.toe_slide_cm = slide.toe_cm_per_frame();
        s.contact_rate = contacts.map(|x| (x / n) as f32);
        s.contact_agreement = agree.map(|x| (x / n) as f32);
        s.touches_within_reach = if touches > 0 {
            reach as f32 / touches as f32
        } else {
            1.0
        };
        s.ball_speed_mean = if ball_n > 0 {
            (ball_sum / ball_n as f64) as f32
        } else {
            0.0
        };
        s.root_speed_mean = (root_sum / n) as f32;
        (s.pelvis_height_share_mean, s.pelvis_height_share_p10) = mean_and_p10(&mut pelvis_shares);
        s.ball_distance_at_speed_m = if lead_n > 0 {
            (lead_sum / lead_n as f64) as f32
        } else {
            0.0
        };
        out.skills.push(s);
    }
    out.trick_frames = Trick::ALL
        .iter()
        .map(|t| {
            (
                t.name().to_string(),
                ds.clips
                    .iter()
                    .filter(|c| c.trick == Some(*t))
                    .map(|c| c.len())
                    .sum(),
            )
        })
        .collect();
    out.trick_pelvis_share = Trick::ALL
        .iter()
        .map(|t| {
            let mut shares: Vec<f32> = ds
                .clips
                .iter()
                .filter(|c| c.trick == Some(*t))
                .flat_map(pelvis_shares_of)
                .collect();
            let (mean, p10) = mean_and_p10(&mut shares);
            (t.name().to_string(), mean, p10)
        })
        .collect();
    out
}

/// Each frame's pelvis height as a share of the clip's standing pelvis height.
fn pelvis_shares_of(c: &Clip) -> impl Iterator<Item = f32> + '_ {
    let standing_pelvis_m = c.skeleton.pelvis_height().max(1e-3);
    c.frames
        .iter()
        .map(move |f| f.pose.root.y / standing_pelvis_m)
}

/// The mean and the 10th percentile of `values` (sorted in place); zeros when empty.
fn mean_and_p10(values: &mut [f32]) -> (f32, f32) {
    if values.is_empty() {
        return (0.0, 0.0);
    }
    let mean = values.iter().map(|v| *v as f64).sum::<f64>() / values.len() as f64;
    values.sort_unstable_by(f32::total_cmp);
    let p10 = values[((values.len() - 1) as f32 * 0.1).round() as usize];
    (mean as f32, p10)
}

impl DatasetStats {
    /// A Markdown report.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "{} clips, {} frames ({:.2} h at 30 Hz), {} players; split {} train / {} test clips; test-only players {:?}\n\n",
            self.clips, self.frames, self.hours, self.players, self.train_clips, self.test_clips, self.test_only_players
        ));
        s.push_str("| skill | clips | frames | foot sliding (paper) | toe slide cm/contact frame | max stance slide cm | max penetration cm | ground contact rate L/R toe | ball contact rate L/R | label agreement (6 slots, %) | touches within 0.15 m | unexplained ball changes | ball speed mean / max m/s | root speed m/s | pelvis height % of standing, mean / p10 | ball distance > 4 m/s, m |\n");
        s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for k in &self.skills {
            s.push_str(&format!(
                "| {} | {} | {} | {:.3} | {:.2} | {:.2} | {:.2} | {:.2} / {:.2} | {:.3} / {:.3} | {} | {:.1} % | {} | {:.2} / {:.1} | {:.2} | {:.1} / {:.1} | {:.2} |\n",
                k.skill,
                k.clips,
                k.frames,
                k.foot_sliding,
                k.toe_slide_cm,
                k.max_stance_slide_cm,
                k.max_penetration_cm,
                k.contact_rate[2],
                k.contact_rate[3],
                k.contact_rate[4],
                k.contact_rate[5],
                k.contact_agreement.iter().map(|a| format!("{:.0}", a * 100.0)).collect::<Vec<_>>().join("/"),
                k.touches_within_reach * 100.0,
                k.unexplained_ball_changes,
                k.ball_speed_mean,
                k.ball_speed_max,
                k.root_speed_mean,
                k.pelvis_height_share_mean * 100.0,
                k.pelvis_height_share_p10 * 100.0,
                k.ball_distance_at_speed_m
            ));
        }
        s.push_str(
            "\n| trick | frames | pelvis height % of standing, mean / p10 |\n|---|---|---|\n",
        );
        for ((t, f), (_, mean, p10)) in self.trick_frames.iter().zip(&self.trick_pelvis_share) {
            s.push_str(&format!(
                "| {t} | {f} | {:.1} / {:.1} |\n",
                mean * 100.0,
                p10 * 100.0
            ));
        }
        s
    }
}
