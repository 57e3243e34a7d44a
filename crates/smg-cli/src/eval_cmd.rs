//! `smg eval`: the paper's Tables 1–4 on the held-out split, and
//! `smg train classifier`: the skill classifier they use.

use anyhow::Context;
use burn::tensor::Device;
use smg_core::{Skill, PAST_FRAMES};
use smg_data::clip::Clip;
use smg_data::dataset::{Dataset, Split};
use smg_eval::evaluate::{
    comparison_table, confusion_table, evaluate, table, window_features, Reference, Row,
};
use smg_eval::frechet::Gaussian;
use smg_eval::mm::MotionMatcher;
use smg_eval::runner::Method;
use smg_eval::session;
use smg_runtime::hfte::CommittedSteering;
use smg_runtime::{ControllerOptions, FootLockOptions, GuidanceSchedule, PlannerOptions};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `--committed-steering`'s values ([`CommittedSteering`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CommittedSteeringArg {
    /// The trajectory model's path.
    Model,
    /// The arrows' heading at the trajectory model's pace.
    InputHeading,
}

/// Options of `smg eval`.
#[derive(clap::Args)]
pub struct EvalArgs {
    /// Dataset file.
    #[arg(long, default_value = "data/synth.safetensors")]
    pub data: PathBuf,
    /// Weights folder (tgm, mdm, classifier).
    #[arg(long, default_value = "weights")]
    pub weights: PathBuf,
    /// Write the Markdown here (and results_steps.svg beside it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A small, fast run (2 clips × 2.5 s, 2 seeds) for CI.
    #[arg(long)]
    pub quick: bool,
    /// Held-out clips.
    #[arg(long, default_value_t = 12)]
    pub clips: usize,
    /// Seconds per clip.
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f32,
    /// Seeds per clip (for diversity).
    #[arg(long, default_value_t = 2)]
    pub seeds: usize,
    /// Only Tables 1 and 2 (a quicker comparison).
    #[arg(long)]
    pub main_only: bool,
    /// Only the ground truth and our row (the quickest comparison of two
    /// weight folders: no baseline, no ablations, no page sessions).
    #[arg(long, conflicts_with = "main_only")]
    pub ours_only: bool,
    /// With `--ours-only`: a second weights folder replayed on the same
    /// clips and seeds (the classifier stays `--weights`'s, and so does the
    /// TGM when the folder has only an MDM), and a table of
    /// each metric's difference clip by clip with its 90 % interval: which
    /// of two checkpoints the clips really favour.
    #[arg(long, requires = "ours_only")]
    pub against: Option<PathBuf>,
    /// HFTE's position blend exponent for every diffusion row (default: the runtime's).
    #[arg(long)]
    pub hfte_position: Option<f32>,
    /// HFTE's facing blend exponent for every diffusion row (default: the runtime's).
    #[arg(long)]
    pub hfte_direction: Option<f32>,
    /// HFTE's position exponent for the committed skills (default: the runtime's, 0.4).
    #[arg(long)]
    pub committed_position: Option<f32>,
    /// HFTE's facing exponent for the committed skills (default: the runtime's, 3.5).
    #[arg(long)]
    pub committed_direction: Option<f32>,
    /// The skills that take the committed position exponent, comma-separated
    /// (`none` for none; default: the runtime's, shoot and celebrate).
    #[arg(long, value_delimiter = ',')]
    pub committed_skills: Option<Vec<String>>,
    /// How the arrows steer a committed skill's plan: `model` (they barely
    /// do) or `input-heading` (their heading at the trajectory model's pace;
    /// default: the runtime's).
    #[arg(long, value_enum)]
    pub committed_steering: Option<CommittedSteeringArg>,
    /// Scale of the trajectory model's starting noise for every diffusion row
    /// (default: the runtime's, 1).
    #[arg(long)]
    pub tgm_noise_scale: Option<f32>,
    /// Classifier-free skill guidance scale for every diffusion row (1: off;
    /// default: the runtime's, 2.5, for a motion model trained with skill dropout).
    #[arg(long)]
    pub skill_guidance: Option<f32>,
    /// The least training timestep skill guidance applies at, for every
    /// diffusion row (default: the runtime's, 4; larger leaves more of the
    /// last, detail-setting steps to the conditioned model alone).
    #[arg(long)]
    pub skill_guidance_from: Option<usize>,
    /// The shoot-strike rule for every diffusion row.
    #[command(flatten)]
    pub strike: crate::rollout_cmd::StrikeArgs,
    /// The contact guidance's DSG rate w_r for every guided row, in (0, 1]
    /// (default: the runtime's).
    #[arg(long)]
    pub guidance_rate: Option<f32>,
    /// How far contact guidance moves the last denoising step, which adds no
    /// noise, for every guided row: noise (0, the official code's),
    /// guided-dims (√n_g·σ over the numbers the loss depends on) or sphere (√n·σ); default noise.
    #[arg(long)]
    pub last_step_radius: Option<smg_runtime::LastStepRadius>,
    /// Foot locking (planted feet held by leg IK) in every diffusion row
    /// (default: the runtime's, on; motion matching always locks).
    #[arg(long)]
    pub foot_lock: Option<bool>,
    /// Foot locking's thresholds for every diffusion row, as JSON fields of
    /// `smg_runtime::FootLockOptions` (e.g. `{"plant_speed_mps": 2.0}`; the
    /// fields left out keep their defaults).
    #[arg(long)]
    pub foot_lock_options: Option<String>,
    /// Keep the model's ball on the ground in every diffusion row (default:
    /// the runtime's, off: the model's own ball height).
    #[arg(long)]
    pub ball_on_ground: Option<bool>,
    /// Decode the planned ball from b' and w_b together (default: the
    /// runtime's, on; off divides b' by the predicted w_b alone).
    #[arg(long)]
    pub settle_ball: Option<bool>,
    /// Correct the trajectory model's first sample so its path continues the
    /// played past, in every diffusion row (default: the runtime's, off).
    #[arg(long)]
    pub continuity: Option<bool>,
    /// How far from the root the model's ball stays the model's, m, in every
    /// diffusion row (default: the runtime's, 1.6; inf: never released).
    #[arg(long)]
    pub release_radius: Option<f32>,
    /// Instead of the tables: one line per rollout of our method (clip,
    /// seed, what the classifier calls each window, the frame the ball first
    /// flies faster than 8 m/s, beside the ground truth's), for these skills
    /// (comma-separated names, e.g. `shoot,celebrate`).
    #[arg(long, value_delimiter = ',')]
    pub detail: Vec<String>,
    /// Folder with a T = 16 motion model (`mdm.safetensors` and its
    /// manifest; the TGM from it too if it has one, else from `--weights`)
    /// for Table 3's 16-step row, e.g. `weights/t16`; without it the row is not run.
    #[arg(long)]
    pub t16_weights: Option<PathBuf>,
}

/// Table 5's row without the shoot-strike rule.
const NO_STRIKE_RULE: &str = "w/o the shoot-strike rule";

fn pick_clips(ds: &Dataset, n: usize, frames: usize) -> Vec<&Clip> {
    let mut by_skill: BTreeMap<usize, Vec<&Clip>> = BTreeMap::new();
    let long_enough = |clip: &&Clip| clip.len() >= PAST_FRAMES + frames;
    for clip in ds.clips_in(Split::Test).filter(long_enough) {
        by_skill.entry(clip.skill.index()).or_default().push(clip);
    }
    // Round robin over the skills: each one's first clip, then each one's second, ...
    let rounds = by_skill.values().map(Vec::len).max().unwrap_or(0);
    (0..rounds)
        .flat_map(|round| by_skill.values().filter_map(move |v| v.get(round).copied()))
        .take(n)
        .collect()
}

/// Reference statistics: classifier features of training windows per skill
/// (every second training clip, every eighth with `quick`), and how many windows.
fn reference_stats(
    ds: &Dataset,
    classifier: &smg_eval::classifier::SkillClassifier,
    device: &Device,
    quick: bool,
) -> (Reference, usize) {
    let mut feats = BTreeMap::new();
    let mut labels = Vec::new();
    for (c, clip) in ds.clips.iter().enumerate() {
        if ds.split[c] != Split::Train || clip.len() < 60 || c % if quick { 8 } else { 2 } != 0 {
            continue;
        }
        window_features(
            classifier,
            &smg_eval::runner::ground_truth(clip, clip.len() - PAST_FRAMES),
            clip.skill,
            device,
            &mut feats,
            &mut labels,
        );
    }
    let reference = feats
        .iter()
        .filter_map(|(k, f)| Gaussian::fit(f).map(|g| (*k, g)))
        .collect();
    (reference, labels.len())
}

/// A positive, finite HFTE exponent from `flag`.
fn exponent(flag: &str, value: f32) -> anyhow::Result<f32> {
    let ok = value.is_finite() && value > 0.0;
    anyhow::ensure!(ok, "{flag} {value}: must be a positive number");
    Ok(value)
}

/// Runs the evaluation and writes the Markdown.
pub fn run(a: &EvalArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let (clips_n, seconds, seeds) = match a.quick {
        true => (2, 2.5, 2),
        false => (a.clips, a.seconds, a.seeds),
    };
    let frames = (seconds * smg_core::FPS) as usize;
    let ds = crate::load_dataset(&a.data)?;
    let device = Device::flex();
    let path = a.weights.join("classifier.safetensors");
    let bytes = std::fs::read(&path)
        .with_context(|| format!("{} (make it with `smg train classifier`)", path.display()))?;
    let classifier = smg_eval::classifier_file::load(&bytes, &device)?;
    let clips = pick_clips(&ds, clips_n, frames);
    if clips.is_empty() {
        let needed = PAST_FRAMES + frames;
        anyhow::bail!("the held-out split has no clip of {needed} frames");
    }
    let planner = |o: PlannerOptions| crate::rollout_cmd::load_planner(&a.weights, &device, o);
    // Another folder's MDM, with its own TGM if it has one, else `--weights`'s
    // (a folder with an MDM alone compares MDMs).
    let planner_of_folder = |dir: &Path, o: PlannerOptions| {
        let tgm_dir = match dir.join("tgm.safetensors").exists() {
            true => dir,
            false => a.weights.as_path(),
        };
        crate::rollout_cmd::load_planner_from(tgm_dir, dir, &device, o)
    };
    let mut base = PlannerOptions::default();
    if let Some(p) = a.hfte_position {
        base.hfte.position = exponent("--hfte-position", p)?;
    }
    if let Some(d) = a.hfte_direction {
        base.hfte.direction = exponent("--hfte-direction", d)?;
    }
    if let Some(p) = a.committed_position {
        base.hfte.committed_position = exponent("--committed-position", p)?;
    }
    if let Some(steering) = a.committed_steering {
        base.hfte.committed_steering = match steering {
            CommittedSteeringArg::Model => CommittedSteering::Model,
            CommittedSteeringArg::InputHeading => CommittedSteering::InputHeadingModelPace,
        };
    }
    if let Some(d) = a.committed_direction {
        base.hfte.committed_direction = exponent("--committed-direction", d)?;
    }
    if let Some(s) = a.tgm_noise_scale {
        if !(s.is_finite() && s >= 0.0) {
            anyhow::bail!("--tgm-noise-scale must be a finite number ≥ 0, got {s}");
        }
        base.tgm_noise_scale = s;
    }
    if let Some(names) = &a.committed_skills {
        base.hfte.committed = [false; 6];
        for name in names.iter().filter(|n| n.as_str() != "none") {
            let skill: Skill = name.parse().context("--committed-skills")?;
            base.hfte.committed[skill.index()] = true;
        }
    }
    if let Some(scale) = a.skill_guidance {
        let ok = scale.is_finite() && (0.0..=10.0).contains(&scale);
        anyhow::ensure!(ok, "--skill-guidance {scale}: must be in [0, 10]");
        base.skill_guidance.scale = scale;
    }
    if let Some(from) = a.skill_guidance_from {
        base.skill_guidance.min_timestep = from;
    }
    if let Some(rate) = a.guidance_rate {
        let ok = rate.is_finite() && rate > 0.0 && rate <= 1.0;
        anyhow::ensure!(ok, "--guidance-rate {rate}: must be in (0, 1]");
        base.guidance.rate = rate;
    }
    if let Some(last) = a.last_step_radius {
        base.guidance.last_step = last;
    }
    base.settle_ball = a.settle_ball.unwrap_or(base.settle_ball);
    base.continuity = a.continuity.unwrap_or(base.continuity);
    let (mut without_cgm, mut without_tgm) = (base, base);
    without_cgm.guidance.schedule = GuidanceSchedule::NONE;
    without_tgm.use_tgm = false;
    let mut rules = ControllerOptions::default();
    a.strike.apply(&mut rules.shot)?;
    if let Some(json) = &a.foot_lock_options {
        rules.foot_lock = foot_lock_options(json)?;
    }
    rules.foot_lock.enabled = a.foot_lock.unwrap_or(rules.foot_lock.enabled);
    rules.ball_on_ground = a.ball_on_ground.unwrap_or(rules.ball_on_ground);
    if let Some(r) = a.release_radius {
        anyhow::ensure!(
            r > 0.0,
            "--release-radius {r}: must be a positive distance in m or inf"
        );
        rules.release_radius_m = r;
    }
    // The base planner serves our row and the teacher-forcing diagnostic.
    let base_planner = planner(base)?;
    let base_method = Method::Diffusion(&base_planner, rules);
    if !a.detail.is_empty() {
        let skills = a
            .detail
            .iter()
            .map(|n| n.parse::<Skill>())
            .collect::<Result<Vec<_>, _>>()
            .context("--detail")?;
        let picked: Vec<&Clip> = clips
            .iter()
            .copied()
            .filter(|c| skills.contains(&c.skill))
            .collect();
        print!(
            "{}",
            detail_lines(&base_method, &picked, frames, seeds, &classifier, &device)
        );
        return Ok(());
    }
    let (reference, reference_windows) = reference_stats(&ds, &classifier, &device, a.quick);
    eprintln!(
        "reference: {reference_windows} training windows; {} held-out clips × {seconds} s × {seeds} seeds",
        clips.len()
    );
    let eval = |name: &str, m: Option<&Method>, n: usize| {
        evaluate(name, m, &clips, frames, n, &classifier, &reference, &device)
    };
    // One evaluated row of a method, timed on stderr.
    let timed = |name: &str, method: &Method| -> Row {
        let t = Instant::now();
        let r = eval(name, Some(method), seeds);
        eprintln!("  {name}: {:.0} s", t.elapsed().as_secs_f32());
        r
    };
    let row_with =
        |name: &str, o: PlannerOptions, rules: ControllerOptions| -> anyhow::Result<Row> {
            Ok(timed(name, &Method::Diffusion(&planner(o)?, rules)))
        };
    let row = |name: &str, o: PlannerOptions| row_with(name, o, rules);
    let gt = eval("ground truth (held-out)", None, 1);
    let ours = timed("SMGDiff (ours: TGM + MDM, end2 guidance)", &base_method);
    if a.ours_only {
        let mut rows = vec![gt.clone(), ours.clone()];
        let mut compared = String::new();
        if let Some(dir) = &a.against {
            let other = planner_of_folder(dir, base)?;
            let theirs = timed(
                &format!("SMGDiff with {}", dir.display()),
                &Method::Diffusion(&other, rules),
            );
            let named = |r: &Row, w: &Path| Row {
                name: w.display().to_string(),
                ..r.clone()
            };
            compared = format!(
                "## {} against {}, clip by clip\n\n{}\n",
                a.weights.display(),
                dir.display(),
                comparison_table(&named(&ours, &a.weights), &named(&theirs, dir))
            );
            rows.push(theirs);
        }
        let against = a
            .against
            .as_ref()
            .map(|d| format!(" --against {}", d.display()))
            .unwrap_or_default();
        let md = format!(
            "# Evaluation (our row only)\n\nMade by `smg eval --data {data} --weights {w} --ours-only{against} --clips {c} --seconds {seconds} --seeds {seeds}` ({secs:.0} s).\n\n{t}\n{compared}{confusion}\n",
            data = a.data.display(),
            w = a.weights.display(),
            c = clips.len(),
            t = table(&rows),
            confusion = rows.iter().map(confusion_table).collect::<Vec<_>>().join("\n"),
            secs = t0.elapsed().as_secs_f32(),
        );
        println!("{md}");
        if let Some(out) = &a.out {
            std::fs::write(out, &md).with_context(|| out.display().to_string())?;
        }
        return Ok(());
    }
    let mm = MotionMatcher::new(ds.clips_in(Split::Train).cloned().collect());
    eprintln!("  motion matching over {} frames", mm.len());
    let matching = Method::MotionMatching(&mm);
    let mm_row = timed("motion matching (Holden-style)", &matching);
    // The straight-line planner serves its Table 2 row and its page sessions.
    let wo_tgm_planner = planner(without_tgm)?;
    let wo_tgm = timed(
        "w/o TGM (straight-line trajectory)",
        &Method::Diffusion(&wo_tgm_planner, rules),
    );
    let wo_cgm = row("w/o CGM (no contact guidance)", without_cgm)?;
    let teacher = timed(
        "diagnostic: ground-truth past at every replan (teacher forcing)",
        &Method::TeacherForced(&base_planner),
    );
    // What the classifier calls each window, and Tables 1 and 2: in both reports.
    let confusion = [&gt, &ours, &wo_tgm, &wo_cgm, &teacher]
        .map(confusion_table)
        .join("\n");
    let t1 = table(&[gt, ours.clone(), mm_row]);
    let t2 = table(&[ours.clone(), wo_tgm, wo_cgm, teacher]);
    // The page's kind of session: the standing start, the six-skill script, the model's own past.
    let (session_s, session_seeds): (f32, Vec<u64>) = match a.quick {
        true => (8.0, vec![0]),
        false => (40.0, (0..seeds as u64).collect()),
    };
    let script = smg_runtime::script::InputScript::from_json(session::SKILL_CHANGES_SCRIPT)
        .map_err(anyhow::Error::msg)?;
    let t = Instant::now();
    let sessions = session::session_table(&[
        (
            "SMGDiff (ours)".to_string(),
            session::measure_sessions(&base_planner, rules, &script, session_s, &session_seeds)?,
        ),
        (
            "w/o TGM (straight-line trajectory)".to_string(),
            session::measure_sessions(&wo_tgm_planner, rules, &script, session_s, &session_seeds)?,
        ),
    ]);
    eprintln!("  page sessions: {:.0} s", t.elapsed().as_secs_f32());
    let sessions = format!(
        "The page's six-skill script (`tests/fixtures/rollout/skill_changes.json`: a skill every 4 s, an arrow held) from the standing start, {session_s} s × {n} seeds, each on the model's own past; the ball columns are over the frames where the ball is the model's. The data's ball height is Table 1's ground-truth column.\n\n{sessions}",
        n = session_seeds.len(),
    );
    if a.main_only {
        let md = format!(
            "# Evaluation (Tables 1 and 2 only)\n\nMade by `smg eval --data {data} --main-only --clips {c} --seconds {sec} --seeds {seeds}` (HFTE position exponent {hp}, skill guidance {sg} at timesteps ≥ {sgf}, contact guidance rate {gr}, last-step radius {lr:?}, strike foot speed {sf} m/s, a stride's after {late} s of shoot, continuity correction {cont}; {secs:.0} s).\n\n## Table 1\n\n{t1}\n## Table 2\n\n{t2}\n## The page's sessions\n\n{sessions}\n## Skills: what the classifier calls each window\n\n{confusion}\n",
            data = a.data.display(),
            c = clips.len(),
            sec = seconds,
            hp = base.hfte.position,
            sg = base.skill_guidance.scale,
            sgf = base.skill_guidance.min_timestep,
            gr = base.guidance.rate,
            lr = base.guidance.last_step,
            sf = rules.shot.foot_speed_mps,
            late = rules.shot.late_after_s,
            cont = if base.continuity { "on" } else { "off" },
            secs = t0.elapsed().as_secs_f32(),
        );
        println!("{md}");
        if let Some(out) = &a.out {
            std::fs::write(out, &md).with_context(|| out.display().to_string())?;
        }
        return Ok(());
    }
    let renamed = |name: &str| Row {
        name: name.into(),
        ..ours.clone()
    };
    let mut steps_rows = Vec::new();
    for s in [2usize, 4] {
        let mut o = base;
        o.steps = Some(s);
        let name = format!("{s} steps (respaced from the T = 8 model)");
        steps_rows.push(row(&name, o)?);
    }
    steps_rows.push(renamed("8 steps (the trained schedule)"));
    let t16_note = match &a.t16_weights {
        Some(dir) => {
            let p16 = planner_of_folder(dir, base)?;
            anyhow::ensure!(
                p16.trained_steps() == 16,
                "--t16-weights {}: its motion model has T = {}, not 16",
                dir.display(),
                p16.trained_steps()
            );
            let name = "16 steps (a T = 16 motion model, --t16-weights)";
            steps_rows.push(timed(name, &Method::Diffusion(&p16, rules)));
            format!("The 16-step row is the motion model in `{}` (its manifest says how it was made).", dir.display())
        }
        None => "16 steps: not run — it needs a model trained with T = 16 (`configs/mdm_t16.json`; `--t16-weights DIR`); the shipped model has T = 8 and fewer steps are respaced from it.".into(),
    };
    let mut sched_rows = Vec::new();
    for s in ["start1", "end1", "start2", "end2", "start1+end1"] {
        let mut o = base;
        o.guidance.schedule = s.parse().map_err(anyhow::Error::msg)?;
        let label = s
            .replace("start", "Start ")
            .replace("end", "End ")
            .replace('+', " + ");
        sched_rows.push(match s {
            "end2" => renamed(&label),
            _ => row(&label, o)?,
        });
    }
    // Table 5: the runtime rules that exist because the model was weak, each switched off.
    let mut rule_rows = vec![renamed("all runtime rules (shipped)")];
    let (mut camdm_hfte, mut camdm_facing, mut other_continuity) = (base, base, base);
    let mut divided_ball = base;
    divided_ball.settle_ball = false;
    camdm_hfte.hfte.position = smg_runtime::hfte::CAMDM_POSITION_EXPONENT;
    let mut uncommitted = base;
    uncommitted.hfte.committed = [false; 6];
    camdm_facing.hfte.direction = smg_runtime::hfte::CAMDM_DIRECTION_EXPONENT;
    other_continuity.continuity = !base.continuity;
    let (mut no_strike, mut no_lock, mut no_radius) = (rules, rules, rules);
    let mut no_release = rules;
    no_release.release_radius_m = f32::INFINITY;
    let mut with_ground = rules;
    with_ground.ball_on_ground = true;
    no_strike.shot.foot_speed_mps = f32::INFINITY;
    no_lock.foot_lock.enabled = false;
    no_radius.acquire_radius_m = f32::INFINITY;
    for (name, o, r) in [
        (
            "CAMDM's HFTE position exponent for every skill (0.4: the TGM's path until late in the plan)",
            camdm_hfte,
            rules,
        ),
        (
            "w/o committed skills (shoot and celebrate at the steering exponent too)",
            uncommitted,
            rules,
        ),
        (
            "CAMDM's HFTE facing exponent (2.2: the input's facing later in the plan)",
            camdm_facing,
            rules,
        ),
        (
            if base.continuity {
                "w/o continuity correction of the TGM's first sample"
            } else {
                "with the continuity correction of the TGM's first sample (off by default)"
            },
            other_continuity,
            rules,
        ),
        (
            "with the model's ball kept on the ground",
            base,
            with_ground,
        ),
        (
            "w/o the ball settled from b' and w_b (b' / w_b alone)",
            divided_ball,
            rules,
        ),
        (NO_STRIKE_RULE, base, no_strike),
        ("w/o foot locking", base, no_lock),
        ("w/o the ball acquisition radius", base, no_radius),
        (
            "w/o the ball's release radius (the model's ball until w_b = 0)",
            base,
            no_release,
        ),
    ] {
        rule_rows.push(row_with(name, o, r)?);
    }
    let mode = match a.quick {
        true => " --quick".to_string(),
        false => format!(" --clips {clips_n} --seconds {seconds} --seeds {seeds}"),
    };
    let md = format!(
        "# Evaluation: the paper's Tables 1–4 on this project's held-out data\n\n\
Made by `smg eval --data {data}{mode}` ({n} held-out clips of unseen players, {seconds} s each after a 10-frame ground-truth start, {seeds} seeds per clip; {secs:.0} s on this machine). \
Each method replays the clip's skill and, per frame, its future root velocity over the next 0.5 s as the target velocity; diffusion replans every 15 frames, motion matching every 3 (0.1 s). \
FID compares skill-classifier features (512-d, per skill, divided by the dimension) with those of training windows. \
Foot sliding is CAMDM's ratio (toe slide per contact frame / root motion per frame; toe cm per frame in brackets); acceleration is the mean joint acceleration; diversity the variance across seeds; trajectory/orientation errors are absolute wrapped angles.\n\n\
## Table 1: ground truth vs ours vs motion matching\n\n{t1}\n\
## Table 2: ablations\n\n{t2}\n\
The teacher-forcing row is a diagnostic, not a method: the planner gets the clip's own last ten frames at every replan and its plan plays 15 frames, so it separates what the model gets wrong from what the autoregressive rollout adds (its acceleration and trajectory error count the jumps back to the data at each replan).\n\n\
### What the classifier calls each window\n\n{confusion}\n\
### The page's sessions\n\n{sessions}\n\
## Table 3: denoising steps\n\n{t3}\n{t16_note}\n\n\
## Table 4: contact-guidance schedules (8 steps)\n\n{t4}\n\
## Table 5: runtime rules, each switched off on its own\n\n\
The controller releases the model's ball beyond {release} m from the root, strikes the ball in the shoot skill when a fast foot meets it, and lets the model take the ball only within {acquire} m of it; it no longer keeps the model's ball on the ground nor corrects the TGM's first sample towards the past by default, so those rows switch the rule on (docs/runtime.md). The ball-height column is the median height of the ball within 1 m of the pelvis.\n\n{t5}\n\
Without the strike rule a shot is the model's own; what the classifier calls each window then:\n\n{c5}\n",
        data = a.data.display(),
        n = clips.len(),
        secs = t0.elapsed().as_secs_f32(),
        t3 = table(&steps_rows),
        t4 = table(&sched_rows),
        c5 = rule_rows
            .iter()
            .find(|r| r.name == NO_STRIKE_RULE)
            .map(confusion_table)
            .unwrap_or_default(),
        t5 = table(&rule_rows),
        release = rules.release_radius_m,
        acquire = rules.acquire_radius_m,
    );
    println!("{md}");
    if let Some(out) = &a.out {
        std::fs::write(out, &md).with_context(|| out.display().to_string())?;
        let svg = steps_svg(&steps_rows);
        let svg_path = out.with_file_name("results_steps.svg");
        std::fs::write(&svg_path, svg).with_context(|| svg_path.display().to_string())?;
    }
    Ok(())
}

/// First frame at which the ball moves faster than `speed_mps`.
fn first_fast_ball(balls: &[Option<glam::Vec3>], speed_mps: f32) -> Option<usize> {
    balls.windows(2).position(|w| match (w[0], w[1]) {
        (Some(a), Some(b)) => (b - a).length() * smg_core::FPS > speed_mps,
        _ => false,
    })
}

/// `smg eval --detail`: per rollout, the classifier's call on each window
/// and when the ball first flies, beside the ground truth's.
fn detail_lines(
    method: &Method,
    clips: &[&Clip],
    frames: usize,
    seeds: usize,
    classifier: &smg_eval::classifier::SkillClassifier,
    device: &Device,
) -> String {
    const SHOT_MPS: f32 = 8.0;
    let calls = |seq: &smg_eval::runner::Sequence, skill: Skill| -> String {
        let (mut feats, mut labels) = (BTreeMap::new(), Vec::new());
        window_features(classifier, seq, skill, device, &mut feats, &mut labels);
        labels
            .iter()
            .map(|(_, l)| {
                smg_eval::evaluate::classified(l)
                    .and_then(Skill::from_index)
                    .map_or("?", Skill::name)
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let frame = |f: Option<usize>| f.map_or("never".to_string(), |f| f.to_string());
    // Every 15th frame: the ball's horizontal distance from the root, and
    // the closest foot joint's distance from the ball, m.
    let reach = |seq: &smg_eval::runner::Sequence| -> String {
        use smg_core::skeleton::joint;
        let feet = [joint::L_ANKLE, joint::R_ANKLE, joint::L_FOOT, joint::R_FOOT];
        (0..seq.joints.len())
            .step_by(15)
            .filter_map(|t| {
                let b = seq.balls.get(t).copied().flatten()?;
                let j = &seq.joints[t];
                let d = (b - j[0]) * glam::Vec3::new(1.0, 0.0, 1.0);
                let foot = feet
                    .iter()
                    .map(|&f| (j[f] - b).length())
                    .fold(f32::INFINITY, f32::min);
                Some(format!("{:.2}/{:.2}", d.length(), foot))
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut out = String::new();
    for clip in clips {
        let gt = smg_eval::runner::ground_truth(clip, frames);
        out += &format!(
            "{} ({}): ground truth [{}], ball > {SHOT_MPS} m/s at frame {}; ball-root/foot-ball m every 15 frames: {}\n",
            clip.name,
            clip.skill.name(),
            calls(&gt, clip.skill),
            frame(first_fast_ball(&gt.balls, SHOT_MPS)),
            reach(&gt)
        );
        for s in 0..seeds.max(1) {
            let seq = smg_eval::runner::rollout(method, clip, frames, 1000 + s as u64);
            out += &format!(
                "  seed {s}: [{}], ball > {SHOT_MPS} m/s at frame {}; {}\n",
                calls(&seq, clip.skill),
                frame(first_fast_ball(&seq.balls, SHOT_MPS)),
                reach(&seq)
            );
        }
    }
    out
}

fn steps_svg(rows: &[Row]) -> String {
    let (w, h, pad) = (520.0f32, 260.0f32, 46.0f32);
    // 2, 4 and 8 steps, and 16 when Table 3 has a T = 16 row.
    let steps: Vec<f32> = [2.0f32, 4.0, 8.0, 16.0]
        .into_iter()
        .take(rows.len().max(2))
        .collect();
    let span = steps.last().map_or(2.0, |m| m.log2() - 1.0).max(1.0);
    let fid: Vec<f32> = rows.iter().map(|r| r.fid as f32).collect();
    let ms: Vec<f32> = rows
        .iter()
        .map(|r| r.ms_per_replan.unwrap_or(0.0) as f32)
        .collect();
    let series = [("FID", "#2a5bd7", fid), ("ms / replan", "#e07b00", ms)];
    let x_of = |x: f32| pad + (x.log2() - 1.0) / span * (w - 2.0 * pad);
    let mut s = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'><rect width='100%' height='100%' fill='white'/><text x='{pad}' y='18'>metric vs denoising steps (each curve scaled to its maximum)</text>");
    for (k, (name, colour, v)) in series.iter().enumerate() {
        let max = v.iter().copied().fold(1e-6f32, f32::max);
        let pts: Vec<String> = v
            .iter()
            .zip(&steps)
            .map(|(y, &x)| format!("{:.1},{:.1}", x_of(x), h - pad - y / max * (h - 2.0 * pad)))
            .collect();
        s += &format!("<polyline fill='none' stroke='{colour}' stroke-width='2' points='{}'/><text x='{}' y='{}' fill='{colour}'>{name} (max {max:.2})</text>", pts.join(" "), w - 190.0, 40.0 + k as f32 * 16.0);
    }
    for &x in &steps {
        let (text_x, text_y) = (x_of(x) - 4.0, h - pad + 18.0);
        s += &format!("<text x='{text_x:.1}' y='{text_y}'>{x}</text>");
    }
    s + "</svg>\n"
}

/// `smg train classifier`.
pub fn train_classifier(data: &Path, out: &Path, steps: usize) -> anyhow::Result<()> {
    let ds = crate::load_dataset(data)?;
    let t0 = Instant::now();
    let (model, log) = smg_eval::train_classifier::train(&ds, steps, 1, &Device::flex());
    let acc = log.last().map(|l| l.2).unwrap_or(0.0);
    let bytes = smg_eval::classifier_file::save(
        &model,
        &[
            ("held_out_accuracy", format!("{acc:.4}")),
            ("steps", steps.to_string()),
            ("data", ds.source.clone()),
        ],
    )?;
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("classifier.safetensors"), &bytes)?;
    let manifest = serde_json::json!({
        "model": "skill classifier (CAMDM evaluator: 2 × Conv1d(k5, 128) + max-pool → 1024 → 512 features → 6)",
        "data": ds.source,
        "steps": steps, "batch_size": 64, "lr": "1e-3 cosine", "seed": 1,
        "windows": "60 frames, stride 10 (train) / 15 (held-out), root-relative and facing-aligned joint positions",
        "log": log.iter().map(|(s, l, a)| serde_json::json!({"step": s, "train_loss": l, "held_out_accuracy": a})).collect::<Vec<_>>(),
        "held_out_accuracy": acc,
        "chance": 1.0 / Skill::COUNT as f32,
        "wall_s": t0.elapsed().as_secs_f32(),
        "precision": "f16",
        "sha256": smg_model::weights::sha256_hex(&bytes),
        "command": format!("smg train classifier --data {} --steps {steps}", data.display()),
    });
    let manifest = serde_json::to_string_pretty(&manifest)?;
    std::fs::write(out.join("classifier.manifest.json"), manifest)?;
    eprintln!("classifier: held-out accuracy {:.1} % (chance {:.1} %) after {steps} steps in {:.0} s; wrote {}", acc * 100.0, 100.0 / 6.0, t0.elapsed().as_secs_f32(), out.join("classifier.safetensors").display());
    Ok(())
}

/// Foot-lock thresholds from JSON fields of [`FootLockOptions`]; an unknown
/// field is an error rather than a silently kept default.
fn foot_lock_options(json: &str) -> anyhow::Result<FootLockOptions> {
    let given: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(json).context("--foot-lock-options: not a JSON object")?;
    let known = serde_json::to_value(FootLockOptions::default())?;
    for key in given.keys() {
        anyhow::ensure!(
            known.get(key).is_some(),
            "--foot-lock-options: unknown field {key:?} (known: {})",
            known
                .as_object()
                .map(|o| o.keys().cloned().collect::<Vec<_>>().join(", "))
                .unwrap_or_default()
        );
    }
    serde_json::from_value(serde_json::Value::Object(given)).context("--foot-lock-options")
}

#[cfg(test)]
mod tests {
    use super::{first_fast_ball, foot_lock_options};
    use glam::Vec3;

    #[test]
    fn the_first_fast_ball_is_the_frame_before_the_jump() {
        let step = |m: f32| Some(Vec3::new(m, 0.11, 0.0));
        // 0.1 m a frame (3 m/s at 30 fps), then 0.5 m (15 m/s), then free.
        let balls = [step(0.0), step(0.1), step(0.2), step(0.7), None, step(2.0)];
        assert_eq!(first_fast_ball(&balls, 8.0), Some(2));
        assert_eq!(first_fast_ball(&balls, 20.0), None);
        // A ball that is not there (a skill without one) never flies.
        assert_eq!(first_fast_ball(&[None, None], 1.0), None);
    }

    #[test]
    fn foot_lock_options_given_change_and_the_rest_keep_their_defaults() {
        let o = foot_lock_options(r#"{"plant_speed_mps": 2.0}"#).unwrap();
        assert_eq!(o.plant_speed_mps, 2.0);
        let d = smg_runtime::FootLockOptions::default();
        assert_eq!(o.max_stretch_m, d.max_stretch_m);
        assert!(o.enabled);
    }

    #[test]
    fn foot_lock_options_with_an_unknown_field_or_bad_json_are_an_error() {
        let e = foot_lock_options(r#"{"plant_speed": 2.0}"#).unwrap_err();
        assert!(e.to_string().contains("unknown field"), "{e}");
        assert!(foot_lock_options("2.0").is_err());
        assert!(foot_lock_options(r#"{"plant_speed_mps": "fast"}"#).is_err());
    }
}
