//! `smg rollout`: drives the controller headlessly with a timed input script
//! and writes a BVH (and optionally a JSON of the played frames).

use anyhow::Context;
use smg_runtime::bvh::write_bvh;
use smg_runtime::script::InputScript;
use smg_runtime::{
    Controller, ControllerOptions, GradientVariant, GuidanceSchedule, Planner, PlannerOptions,
    ShotOptions, StartMotion,
};
use std::path::{Path, PathBuf};

/// Options of one rollout.
#[derive(clap::Args)]
pub struct RolloutArgs {
    /// Input script (JSON: {"events": [{"t": 0, "skill": "dribble", "direction": "right"}, ...]}).
    #[arg(long)]
    pub script: PathBuf,
    /// Seconds to play.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f32,
    /// BVH output.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the played frames as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Weights folder (tgm.safetensors, mdm.safetensors and manifests).
    #[arg(long, default_value = "weights")]
    pub weights: PathBuf,
    /// Seed; the same seed and script give the same motion.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Use the trajectory model (`--no-tgm`, the ablation: a straight-line
    /// trajectory from the input instead).
    #[arg(long = "no-tgm", action = clap::ArgAction::SetFalse)]
    pub use_tgm: bool,
    /// Use contact guidance (`--no-guidance`, the ablation: none).
    #[arg(long = "no-guidance", action = clap::ArgAction::SetFalse)]
    pub use_guidance: bool,
    /// Denoising steps (at most the model's; fewer are respaced).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Guided steps: none, end2 (default), start1, start2, end1, start1+end1, ...
    #[arg(long)]
    pub guidance_schedule: Option<String>,
    /// Gradient for guidance: x0 (w.r.t. the predicted motion, default) or xt (through the network).
    #[arg(long)]
    pub gradient: Option<String>,
    /// How far contact guidance moves the last denoising step: noise (0, the
    /// official code's), guided-dims or sphere (default: the runtime's).
    #[arg(long)]
    pub last_step_radius: Option<smg_runtime::LastStepRadius>,
    /// Frames played from each plan before the next replan.
    #[arg(long, default_value_t = 15)]
    pub replan_every: usize,
    /// Backend: flex (CPU).
    #[arg(long, default_value = "flex")]
    pub backend: String,
    /// The shoot-strike rule.
    #[command(flatten)]
    pub strike: StrikeArgs,
    /// Foot locking (planted feet held by leg IK).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub foot_lock: bool,
}

/// Reads a manifest's SHA-256 if there is one.
pub fn manifest_sha(weights: &Path, model: &str) -> Option<String> {
    let text = std::fs::read_to_string(weights.join(format!("{model}.manifest.json"))).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["sha256"].as_str().map(str::to_string)
}

/// Loads the committed (or given) weights into a planner.
pub fn load_planner(
    weights: &Path,
    device: &burn::tensor::Device,
    options: PlannerOptions,
) -> anyhow::Result<Planner> {
    load_planner_from(weights, weights, device, options)
}

/// [`load_planner`] with the trajectory model (and its manifest) from
/// `tgm_dir` and the motion model from `mdm_dir`.
pub fn load_planner_from(
    tgm_dir: &Path,
    mdm_dir: &Path,
    device: &burn::tensor::Device,
    options: PlannerOptions,
) -> anyhow::Result<Planner> {
    let read = |dir: &Path, name: &str| {
        std::fs::read(dir.join(name)).with_context(|| dir.join(name).display().to_string())
    };
    let tgm = read(tgm_dir, "tgm.safetensors")?;
    let mdm = read(mdm_dir, "mdm.safetensors")?;
    let (ts, ms) = (manifest_sha(tgm_dir, "tgm"), manifest_sha(mdm_dir, "mdm"));
    let sha = (ts.as_deref(), ms.as_deref());
    Ok(Planner::from_bytes(&tgm, &mdm, sha, device, options)?)
}

/// The shoot-strike rule's flags, shared by `smg rollout` and `smg eval`;
/// each one left out keeps the runtime's default.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct StrikeArgs {
    /// The shoot-strike rule's foot speed, m/s (`inf`: no strike rule, a shot
    /// is the model's own; default: the runtime's).
    #[arg(long)]
    pub strike_foot_speed: Option<f32>,
    /// Measure the shoot-strike rule's foot speed against the pelvis
    /// (default: the runtime's, against the ground).
    #[arg(long)]
    pub strike_relative: Option<bool>,
    /// Seconds of the shoot skill after which a stride's foot speed strikes
    /// too (`inf`: only a kick's; default: the runtime's).
    #[arg(long)]
    pub strike_late_after: Option<f32>,
}

impl StrikeArgs {
    /// Sets the given flags on `shot`, refusing a foot speed that is not
    /// positive and a delay that is negative (or NaN).
    pub fn apply(&self, shot: &mut ShotOptions) -> anyhow::Result<()> {
        if let Some(speed) = self.strike_foot_speed {
            anyhow::ensure!(
                speed > 0.0,
                "--strike-foot-speed {speed}: must be a positive speed in m/s or inf"
            );
            shot.foot_speed_mps = speed;
        }
        if let Some(seconds) = self.strike_late_after {
            anyhow::ensure!(
                seconds >= 0.0,
                "--strike-late-after {seconds}: must be seconds (0 or more) or inf"
            );
            shot.late_after_s = seconds;
        }
        shot.relative_to_pelvis = self.strike_relative.unwrap_or(shot.relative_to_pelvis);
        Ok(())
    }
}

/// Parses an input script, naming the file in any error.
pub fn parse_script(text: &str, file: &std::path::Path) -> anyhow::Result<InputScript> {
    InputScript::from_json(text).with_context(|| file.display().to_string())
}

/// Runs the rollout.
pub fn run(a: &RolloutArgs) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(&a.script).with_context(|| a.script.display().to_string())?;
    let script = parse_script(&text, &a.script)?;
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        anyhow::bail!("--seconds must be in (0, 3600], got {}", a.seconds);
    }
    if !(1..=45).contains(&a.replan_every) {
        anyhow::bail!("--replan-every must be 1–45 frames, got {}", a.replan_every);
    }
    let device = crate::backend::device(&a.backend)?;
    // The planner's options from the ablation switches.
    let mut options = PlannerOptions {
        steps: a.steps,
        use_tgm: a.use_tgm,
        ..PlannerOptions::default()
    };
    if let Some(s) = &a.guidance_schedule {
        options.guidance.schedule = s.parse::<GuidanceSchedule>().map_err(anyhow::Error::msg)?;
    }
    if !a.use_guidance {
        options.guidance.schedule = GuidanceSchedule::NONE;
    }
    if let Some(v) = &a.gradient {
        options.guidance.variant = v.parse::<GradientVariant>().map_err(anyhow::Error::msg)?;
    }
    if let Some(last) = a.last_step_radius {
        options.guidance.last_step = last;
    }
    let planner = load_planner(&a.weights, &device, options)?;
    let mut rules = ControllerOptions {
        replan_every: a.replan_every,
        seed: a.seed,
        record_seconds: a.seconds + 1.0,
        ..Default::default()
    };
    rules.foot_lock.enabled = a.foot_lock;
    a.strike.apply(&mut rules.shot)?;
    let mut ctl = Controller::new(&StartMotion::standing(), planner.skeleton().clone(), rules);
    let frames = (a.seconds * smg_core::FPS).round() as usize;
    let mut played = Vec::with_capacity(frames);
    let mut plan_ms = Vec::new();
    let mut rejections: Vec<String> = Vec::new();
    let t0 = std::time::Instant::now();
    for i in 0..frames {
        let t = i as f32 / smg_core::FPS;
        ctl.set_input(script.input_at(t));
        if ctl.needs_plan() {
            let plan = planner.plan_blocking(&ctl.plan_request())?;
            plan_ms.push(plan.timings.total_ms);
            if let Err(e) = ctl.accept(plan) {
                rejections.push(format!("{t:.2} s ({}): {e}", ctl.input().skill.name()));
            }
        }
        played.push(ctl.advance());
    }
    let bvh = write_bvh(planner.skeleton(), &played);
    std::fs::write(&a.out, bvh).with_context(|| a.out.display().to_string())?;
    if let Some(j) = &a.json {
        let text = serde_json::to_string(&serde_json::json!({
            "fps": smg_core::FPS,
            "seed": a.seed,
            "replan_every": a.replan_every,
            "options": planner.options(),
            "counters": ctl.counters(),
            "frames": played,
        }))?;
        std::fs::write(j, text).with_context(|| j.display().to_string())?;
    }
    plan_ms.sort_by(|x, y| x.total_cmp(y));
    for r in rejections.iter().take(12) {
        eprintln!("discarded at {r}");
    }
    let c = ctl.counters();
    let end = played.last().map(|f| f.world_root()).unwrap_or_default();
    eprintln!(
        "{frames} frames ({:.1} s) in {:.1} s; {} plans (median {:.0} ms), {} discarded, {} starved frames, {} ball returns; end root ({:.2}, {:.2}) m; wrote {}",
        a.seconds,
        t0.elapsed().as_secs_f32(),
        c.accepted,
        plan_ms.get(plan_ms.len() / 2).copied().unwrap_or(0.0),
        c.rejected,
        c.starved,
        c.ball_returns,
        end.x,
        end.z,
        a.out.display()
    );
    Ok(())
}

/// `smg data start-motion`: ten standing frames from the generator, moved to
/// the origin and turned to face −Z (away from the playground's camera).
pub fn start_motion(out: &Path, seed: u64) -> anyhow::Result<()> {
    use smg_core::{GroundFrame, Skill};
    use smg_data::synth::{generate_clip, ClipSpec};
    let spec = ClipSpec {
        index: 0,
        player: 3,
        skill: Skill::Stand,
        trick: None,
        seconds: 4.0,
    };
    let clip = generate_clip(&spec, seed);
    let (a, b) = (60usize, 70usize);
    anyhow::ensure!(clip.len() >= b, "the generated standing clip is too short");
    let last = &clip.frames[b - 1].pose;
    let from = GroundFrame::from_root(last.root, last.rotations[0]);
    let to = GroundFrame {
        origin: glam::Vec2::ZERO,
        yaw: std::f32::consts::PI,
    };
    let frames = clip.frames[a..b]
        .iter()
        .map(|f| {
            let mut f = f.clone();
            f.pose.root = to.to_world_point(from.to_local_point(f.pose.root));
            f.pose.rotations[0] = to.to_world_rotation(from.to_local_rotation(f.pose.rotations[0]));
            f.ball_position = to.to_world_point(from.to_local_point(f.ball_position));
            f.ball_velocity = to.to_world_vector(from.to_local_vector(f.ball_velocity));
            f.ball_rotation = to.to_world_rotation(from.to_local_rotation(f.ball_rotation));
            f
        })
        .collect();
    let m = StartMotion {
        source: format!(
            "smg data start-motion --seed {seed} (generator stand clip, player 3, frames {a}–{b})"
        ),
        frames,
    };
    std::fs::write(out, serde_json::to_string(&m)?).with_context(|| out.display().to_string())?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
