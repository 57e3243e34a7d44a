//! One evaluation row: a method replayed on held-out clips, all metrics.

use crate::classifier::{batch, window_input, SkillClassifier, WINDOW};
use crate::frechet::{frechet_distance, Gaussian};
use crate::interval::{bootstrap_ratio, paired_difference, paired_ratio_difference, Difference};
use crate::metrics::{
    acceleration, diversity, foot_sliding, missed_contact_rate, orientation_error,
    trajectory_error, Joints,
};
use crate::runner::{controls, ground_truth, rollout, Method, Sequence};
use burn::tensor::Device;
use serde::Serialize;
use smg_core::{GroundFrame, Skill, PAST_FRAMES};
use smg_data::clip::Clip;
use std::collections::BTreeMap;

/// The metrics of one method (the paper's Table 1 columns plus two).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Row {
    /// Method name.
    pub name: String,
    /// FID on classifier features, per skill, divided by the dimension, averaged over skills.
    pub fid: f64,
    /// The per-skill FIDs behind [`Row::fid`], in [`Skill::ALL`] order (NaN
    /// for a skill with too few windows or no reference).
    pub fid_by_skill: [f64; Skill::COUNT],
    /// Foot sliding (toe displacement per contact frame / root displacement per frame).
    pub foot_sliding: f32,
    /// Toe slide, cm per contact frame.
    pub toe_slide_cm: f32,
    /// Mean joint acceleration, m/s².
    pub acceleration: f32,
    /// Diversity across seeds, m² (None for the ground truth).
    pub diversity: Option<f32>,
    /// Trajectory error, degrees.
    pub trajectory_error: f32,
    /// Orientation error, degrees.
    pub orientation_error: f32,
    /// The trajectory error of each skill's clips, degrees, in [`Skill::ALL`]
    /// order (NaN where none counted).
    pub trajectory_by_skill: [f32; Skill::COUNT],
    /// The orientation error of each skill's clips, degrees (as above).
    pub orientation_by_skill: [f32; Skill::COUNT],
    /// Skill accuracy of the classifier on the generated windows.
    pub skill_accuracy: f32,
    /// The 90 % bootstrap interval of [`Row::skill_accuracy`] over clips
    /// ([`crate::interval`]; None without windows).
    pub skill_accuracy_90: Option<(f32, f32)>,
    /// Windows per (true skill, classified skill), in [`Skill::ALL`] order.
    pub confusion: [[u32; Skill::COUNT]; Skill::COUNT],
    /// Missed-contact rate.
    pub missed_contacts: f32,
    /// Median ms per replan (diffusion).
    pub ms_per_replan: Option<f64>,
    /// Median height of the ball while it is within 1 m (horizontally) of
    /// the pelvis, m (None without ball skills).
    pub ball_height_near_m: Option<f32>,
    /// Each clip's own scores, in the order of the clips given to
    /// [`evaluate`] (what [`comparison_table`] pairs).
    #[serde(skip)]
    pub per_clip: Vec<ClipScore>,
}

/// One clip's scores in a [`Row`]: the means over its seeds (None where the
/// metric does not apply to the clip).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClipScore {
    /// Windows the classifier called right, and windows.
    pub skill: (u32, u32),
    /// Foot sliding (CAMDM's ratio).
    pub foot_sliding: Option<f32>,
    /// Trajectory error, degrees.
    pub trajectory_error: Option<f32>,
    /// Orientation error, degrees.
    pub orientation_error: Option<f32>,
    /// Missed-contact rate (ball skills only).
    pub missed_contacts: Option<f32>,
}

/// Ball heights of the frames whose ball is within 1 m of the pelvis.
fn ball_heights_near(seq: &Sequence, out: &mut Vec<f32>) {
    for (j, b) in seq.joints.iter().zip(&seq.balls) {
        if let Some(b) = b {
            let d = glam::Vec2::new(b.x - j[0].x, b.z - j[0].z).length();
            if d < 1.0 {
                out.push(b.y);
            }
        }
    }
}

/// Classifier features of 60-frame windows of a sequence (stride 30), with their skill.
pub fn window_features(
    model: &SkillClassifier,
    seq: &Sequence,
    skill: Skill,
    device: &Device,
    out: &mut BTreeMap<usize, Vec<Vec<f32>>>,
    labels: &mut Vec<(usize, Vec<f32>)>,
) {
    let mut inputs = Vec::new();
    let n = seq.joints.len();
    if n < WINDOW {
        return;
    }
    for s in (0..=n - WINDOW).step_by(30) {
        let r = seq.joints[s][0];
        let g = GroundFrame {
            origin: glam::Vec2::new(r.x, r.z),
            yaw: seq.yaws[s],
        };
        inputs.push(window_input(&seq.joints[s..s + WINDOW], &g));
    }
    let feats = model
        .features(batch(&inputs, device))
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap_or_default();
    let logits = model
        .forward(batch(&inputs, device))
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap_or_default();
    for (k, f) in feats.chunks_exact(crate::classifier::FEATURES).enumerate() {
        out.entry(skill.index()).or_default().push(f.to_vec());
        labels.push((
            skill.index(),
            logits[k * Skill::COUNT..(k + 1) * Skill::COUNT].to_vec(),
        ));
    }
}

/// Reference feature statistics per skill (from training windows).
pub type Reference = BTreeMap<usize, Gaussian>;

fn mean(v: &[f32]) -> f32 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f32>() / v.len() as f32
    }
}

/// The skill index a window's logits call it (the largest), if any.
pub fn classified(logits: &[f32]) -> Option<usize> {
    let best = logits.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1));
    best.map(|(k, _)| k)
}

/// Evaluates one method (or the ground truth with `method == None`).
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    name: &str,
    method: Option<&Method>,
    clips: &[&Clip],
    frames: usize,
    seeds: usize,
    classifier: &SkillClassifier,
    reference: &Reference,
    device: &Device,
) -> Row {
    let (mut fs, mut toe, mut acc, mut div, mut te, mut oe, mut missed) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut feats = BTreeMap::new();
    let mut labels = Vec::new();
    let mut ms = Vec::new();
    let mut ball_heights = Vec::new();
    let mut te_skill: [Vec<f32>; Skill::COUNT] = Default::default();
    let mut oe_skill: [Vec<f32>; Skill::COUNT] = Default::default();
    // Each clip's own scores (for the intervals over clips).
    let is_right = |(s, l): &(usize, Vec<f32>)| classified(l) == Some(*s);
    let mut per_clip = Vec::with_capacity(clips.len());
    for clip in clips {
        let first_window = labels.len();
        let starts = (fs.len(), te.len(), oe.len(), missed.len());
        let (velocity, yaws) = controls(clip);
        let runs: Vec<Sequence> = match method {
            None => vec![ground_truth(clip, frames)],
            Some(m) => (0..seeds.max(1))
                .map(|s| rollout(m, clip, frames, 1000 + s as u64))
                .collect(),
        };
        if runs.len() > 1 {
            let js: Vec<Vec<Joints>> = runs.iter().map(|r| r.joints.clone()).collect();
            div.push(diversity(&js));
        }
        // Every seed's rollout counts in every metric (not only the first's).
        for seq in &runs {
            if seq.joints.len() < 3 {
                continue;
            }
            ms.extend(seq.plan_ms.iter().copied());
            let (r, cm) = foot_sliding(&seq.joints);
            fs.push(r);
            toe.push(cm);
            acc.push(acceleration(&seq.joints) / 100.0);
            let roots: Vec<_> = seq.joints.iter().map(|j| j[0]).collect();
            let cmds: Vec<_> = (0..roots.len())
                .map(|t| velocity[(PAST_FRAMES + t).min(velocity.len() - 1)])
                .collect();
            if let Some(e) = trajectory_error(&roots, &cmds, 0.5, 3) {
                te.push(e);
                te_skill[clip.skill.index()].push(e);
            }
            let cy: Vec<_> = (0..seq.yaws.len())
                .map(|t| yaws[(PAST_FRAMES + t).min(yaws.len() - 1)])
                .collect();
            if let Some(e) = orientation_error(&seq.yaws, &cy) {
                oe.push(e);
                oe_skill[clip.skill.index()].push(e);
            }
            if clip.skill.has_ball() {
                missed.push(missed_contact_rate(&seq.joints, &seq.balls).0);
                ball_heights_near(seq, &mut ball_heights);
            }
            window_features(classifier, seq, clip.skill, device, &mut feats, &mut labels);
        }
        let windows = &labels[first_window..];
        let hits = windows.iter().filter(|x| is_right(x)).count();
        let mean_from = |v: &[f32], from: usize| (v.len() > from).then(|| mean(&v[from..]));
        per_clip.push(ClipScore {
            skill: (hits as u32, windows.len() as u32),
            foot_sliding: mean_from(&fs, starts.0),
            trajectory_error: mean_from(&te, starts.1),
            orientation_error: mean_from(&oe, starts.2),
            missed_contacts: mean_from(&missed, starts.3),
        });
    }
    let mut fids = Vec::new();
    let mut fid_by_skill = [f64::NAN; Skill::COUNT];
    for (skill, f) in &feats {
        if let (Some(g), Some(r)) = (Gaussian::fit(f), reference.get(skill)) {
            let d = frechet_distance(&g, r);
            fids.push(d);
            if let Some(slot) = fid_by_skill.get_mut(*skill) {
                *slot = d;
            }
        }
    }
    let mut confusion = [[0u32; Skill::COUNT]; Skill::COUNT];
    for (s, l) in &labels {
        if let (Some(row), Some(g)) = (confusion.get_mut(*s), classified(l)) {
            row[g] += 1;
        }
    }
    let right: u32 = (0..Skill::COUNT).map(|k| confusion[k][k]).sum();
    let skill_counts: Vec<(u32, u32)> = per_clip.iter().map(|c| c.skill).collect();
    ms.sort_by(|a, b| a.total_cmp(b));
    ball_heights.sort_by(|a, b| a.total_cmp(b));
    Row {
        name: name.into(),
        fid: if fids.is_empty() {
            f64::NAN
        } else {
            fids.iter().sum::<f64>() / fids.len() as f64
        },
        fid_by_skill,
        foot_sliding: mean(&fs),
        toe_slide_cm: mean(&toe),
        acceleration: mean(&acc),
        diversity: (!div.is_empty()).then(|| mean(&div)),
        trajectory_error: mean(&te),
        orientation_error: mean(&oe),
        trajectory_by_skill: te_skill.map(|v| mean_or_nan(&v)),
        orientation_by_skill: oe_skill.map(|v| mean_or_nan(&v)),
        skill_accuracy: right as f32 / labels.len().max(1) as f32,
        skill_accuracy_90: bootstrap_ratio(&skill_counts, 0.9),
        confusion,
        missed_contacts: mean(&missed),
        ms_per_replan: ms.get(ms.len() / 2).copied(),
        ball_height_near_m: ball_heights.get(ball_heights.len() / 2).copied(),
        per_clip,
    }
}

/// One metric of [`comparison_table`]: both rows' values as text and their
/// difference clip by clip.
struct ComparedMetric {
    name: &'static str,
    values: (String, String),
    difference: Option<Difference>,
    /// Multiplies the difference for display (100 for shares, in points).
    scale: f32,
    unit: &'static str,
    lower_is_better: bool,
}

impl ComparedMetric {
    /// A metric that is a per-clip mean (the clips where both rows have one).
    fn mean(
        name: &'static str,
        (a, b): (&Row, &Row),
        per_clip: fn(&ClipScore) -> Option<f32>,
        text: impl Fn(&Row) -> String,
        (scale, unit): (f32, &'static str),
    ) -> Self {
        let values = |r: &Row| r.per_clip.iter().map(per_clip).collect::<Vec<_>>();
        ComparedMetric {
            name,
            values: (text(a), text(b)),
            difference: paired_difference(&values(a), &values(b), 0.9),
            scale,
            unit,
            lower_is_better: true,
        }
    }

    /// The table line; `names` are the rows' names, for the one the clips favour.
    fn line(&self, names: (&str, &str)) -> String {
        let (diff, favour) = match self.difference {
            None => ("–".to_string(), "–"),
            Some(d) => {
                let p = if self.scale >= 100.0 { 1 } else { 3 };
                let (v, lo, hi) = (d.value, d.interval.0, d.interval.1);
                let text = format!(
                    "{:+.p$}{u} ({:+.p$} … {:+.p$})",
                    v * self.scale,
                    lo * self.scale,
                    hi * self.scale,
                    u = self.unit,
                );
                let favour = match (d.is_clear(), (v < 0.0) == self.lower_is_better) {
                    (false, _) => "neither",
                    (true, true) => names.0,
                    (true, false) => names.1,
                };
                (text, favour)
            }
        };
        let (va, vb) = &self.values;
        format!("| {} | {va} | {vb} | {diff} | {favour} |\n", self.name)
    }
}

/// Markdown table of two rows replayed on the same clips and seeds: each
/// metric of both, their difference clip by clip with its 90 % interval
/// ([`crate::interval`]), and which row the clips favour where the interval
/// leaves out zero. FID is a property of all windows together, so it has no
/// interval.
pub fn comparison_table(a: &Row, b: &Row) -> String {
    let skill = |r: &Row| r.per_clip.iter().map(|c| c.skill).collect::<Vec<_>>();
    let share = |v: f32| format!("{:.1} %", v * 100.0);
    let metrics = [
        ComparedMetric {
            name: "skill accuracy ↑",
            values: (share(a.skill_accuracy), share(b.skill_accuracy)),
            difference: paired_ratio_difference(&skill(a), &skill(b), 0.9),
            scale: 100.0,
            unit: " pt",
            lower_is_better: false,
        },
        ComparedMetric::mean(
            "foot sliding ↓",
            (a, b),
            |c| c.foot_sliding,
            |r| format!("{:.3}", r.foot_sliding),
            (1.0, ""),
        ),
        ComparedMetric::mean(
            "trajectory error ° ↓",
            (a, b),
            |c| c.trajectory_error,
            |r| format!("{:.2}", r.trajectory_error),
            (1.0, "°"),
        ),
        ComparedMetric::mean(
            "orientation error ° ↓",
            (a, b),
            |c| c.orientation_error,
            |r| format!("{:.2}", r.orientation_error),
            (1.0, "°"),
        ),
        ComparedMetric::mean(
            "missed contacts ↓",
            (a, b),
            |c| c.missed_contacts,
            |r| share(r.missed_contacts),
            (100.0, " pt"),
        ),
    ];
    let fid = |r: &Row| match r.fid.is_finite() {
        true => format!("{:.3}", r.fid),
        false => "–".into(),
    };
    let mut s = format!(
        "| metric | {} | {} | difference (90 % over clips) | the clips favour |\n|---|---|---|---|---|\n| FID ↓ | {} | {} | – (no interval) | – |\n",
        a.name,
        b.name,
        fid(a),
        fid(b)
    );
    for m in &metrics {
        s += &m.line((&a.name, &b.name));
    }
    s
}

/// Markdown table of rows.
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from("| method | FID ↓ | foot sliding ↓ (toe cm/frame) | accel. m/s² | diversity m² ↑ | traj. err. ° ↓ | orient. err. ° ↓ | skill acc. ↑ (90 % over clips) | missed contacts ↓ | ball height m | ms / replan |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s +=
            &format!(
            "| {} | {} | {:.3} ({:.2}) | {:.2} | {} | {:.1} | {:.1} | {:.0} %{} | {:.1} % | {} | {} |\n",
            r.name,
            if r.fid.is_finite() { format!("{:.3}", r.fid) } else { "– (too few windows)".into() },
            r.foot_sliding,
            r.toe_slide_cm,
            r.acceleration,
            r.diversity.map(|d| format!("{d:.4}")).unwrap_or("–".into()),
            r.trajectory_error,
            r.orientation_error,
            r.skill_accuracy * 100.0,
            r.skill_accuracy_90
                .map(|(lo, hi)| format!(" ({:.0}–{:.0})", lo * 100.0, hi * 100.0))
                .unwrap_or_default(),
            r.missed_contacts * 100.0,
            r.ball_height_near_m.map(|h| format!("{h:.2}")).unwrap_or("–".into()),
            r.ms_per_replan.map(|m| format!("{m:.0}")).unwrap_or("–".into())
        );
    }
    s
}

/// The mean, NaN for none.
fn mean_or_nan(v: &[f32]) -> f32 {
    if v.is_empty() {
        f32::NAN
    } else {
        mean(v)
    }
}

/// Markdown table of a row's skill confusion: windows per true skill
/// (rows) and the skill the classifier gave them (columns), with each true
/// skill's FID (what [`Row::fid`] averages) and its clips' trajectory and
/// orientation errors in the last columns.
pub fn confusion_table(row: &Row) -> String {
    let names: Vec<&str> = Skill::ALL.iter().map(|s| s.name()).collect();
    let mut s = format!(
        "| {} (true ↓, classified →) | {} | FID of the skill | traj. err. ° | orient. err. ° |\n|---|",
        row.name,
        names.join(" | ")
    );
    s += &"---|".repeat(names.len() + 3);
    s.push('\n');
    for (k, name) in names.iter().enumerate() {
        let cells: Vec<String> = row.confusion[k].iter().map(|n| n.to_string()).collect();
        let fid = row.fid_by_skill[k];
        let fid = if fid.is_finite() {
            format!("{fid:.3}")
        } else {
            "–".into()
        };
        let degrees = |v: f32| {
            if v.is_finite() {
                format!("{v:.1}")
            } else {
                "–".into()
            }
        };
        s += &format!(
            "| {name} | {} | {fid} | {} | {} |\n",
            cells.join(" | "),
            degrees(row.trajectory_by_skill[k]),
            degrees(row.orientation_by_skill[k])
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of 12 clips: sliding `slide + k / 100` on clip k, the skill
    /// right in `hits` of each clip's 6 windows.
    fn row(name: &str, slide: f32, hits: u32) -> Row {
        let per_clip: Vec<ClipScore> = (0..12)
            .map(|k| ClipScore {
                skill: (hits, 6),
                foot_sliding: Some(slide + k as f32 / 100.0),
                trajectory_error: Some(4.0 + (k % 3) as f32),
                orientation_error: None,
                missed_contacts: Some(0.01),
            })
            .collect();
        Row {
            name: name.into(),
            fid: 0.5,
            foot_sliding: slide + 0.055,
            skill_accuracy: hits as f32 / 6.0,
            per_clip,
            ..Row::default()
        }
    }

    #[test]
    fn the_comparison_names_the_row_the_clips_favour_and_only_where_they_do() {
        let md = comparison_table(&row("new", 0.20, 3), &row("old", 0.25, 3));
        let line = |metric: &str| {
            md.lines()
                .find(|l| l.starts_with(&format!("| {metric}")))
                .unwrap_or_else(|| panic!("no {metric} line in\n{md}"))
                .to_string()
        };
        assert!(line("foot sliding").ends_with("| new |"), "{md}");
        assert!(line("foot sliding").contains("-0.050"), "{md}");
        assert!(line("skill accuracy").ends_with("| neither |"), "{md}");
        assert!(line("trajectory error").ends_with("| neither |"), "{md}");
        assert!(line("orientation error").ends_with("| – | – |"), "{md}");
        let md = comparison_table(&row("new", 0.20, 2), &row("old", 0.20, 4));
        assert!(md.contains("-33.3 pt"), "{md}");
        assert!(
            md.lines()
                .any(|l| l.starts_with("| skill accuracy") && l.ends_with("| old |")),
            "{md}"
        );
    }
}
