//! `smg rollout`: drives the controller headlessly with a timed input script
//! and writes a BVH (and optionally a JSON of the played frames).

use smg_runtime::bvh::write_bvh;
use smg_runtime::hfte::HfteParams;
use smg_runtime::script::InputScript;
use smg_runtime::GuidanceOptions;
use smg_runtime::{
    Controller, ControllerOptions, GradientVariant, GuidanceSchedule, Planner, PlannerOptions,
    StartMotion,
};
use std::path::{Path, PathBuf};

/// Options of one rollout.
pub struct RolloutArgs {
    /// Input script (JSON).
    pub script: PathBuf,
    /// Seconds to play.
    pub seconds: f32,
    /// BVH output.
    pub out: PathBuf,
    /// JSON of played frames.
    pub json: Option<PathBuf>,
    /// Weights folder.
    pub weights: PathBuf,
    /// Seed.
    pub seed: u64,
    /// Skip the trajectory model.
    pub no_tgm: bool,
    /// Skip contact guidance.
    pub no_guidance: bool,
    /// Denoising steps.
    pub steps: Option<usize>,
    /// Guidance schedule.
    pub guidance_schedule: Option<String>,
    /// Gradient variant.
    pub gradient: Option<String>,
    /// Replan every k frames.
    pub replan_every: usize,
    /// Backend name.
    pub backend: String,
}

/// Reads a manifest's SHA-256 if there is one.
pub fn manifest_sha(weights: &Path, model: &str) -> Option<String> {
    let text = std::fs::read_to_string(weights.join(format!("{model}.manifest.json"))).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("sha256").and_then(|s| s.as_str()).map(str::to_string)
}

/// Loads the committed (or given) weights into a planner.
pub fn load_planner(
    weights: &Path,
    device: &burn::tensor::Device,
    options: PlannerOptions,
) -> Result<Planner, String> {
    let read = |name: &str| {
        std::fs::read(weights.join(name))
            .map_err(|e| format!("{}: {e}", weights.join(name).display()))
    };
    let (tgm, mdm) = (read("tgm.safetensors")?, read("mdm.safetensors")?);
    let (ts, ms) = (manifest_sha(weights, "tgm"), manifest_sha(weights, "mdm"));
    Planner::from_bytes(&tgm, &mdm, (ts.as_deref(), ms.as_deref()), device, options)
        .map_err(|e| e.to_string())
}

/// Planner options from the ablation switches.
pub fn planner_options(
    no_tgm: bool,
    no_guidance: bool,
    steps: Option<usize>,
    schedule: Option<&str>,
    gradient: Option<&str>,
) -> Result<PlannerOptions, String> {
    let mut g = GuidanceOptions::default();
    if let Some(s) = schedule {
        g.schedule = s.parse::<GuidanceSchedule>()?;
    }
    if no_guidance {
        g.schedule = GuidanceSchedule::NONE;
    }
    if let Some(v) = gradient {
        g.variant = v.parse::<GradientVariant>()?;
    }
    Ok(PlannerOptions {
        steps,
        guidance: g,
        use_tgm: !no_tgm,
        hfte: HfteParams::default(),
        ..PlannerOptions::default()
    })
}

/// Parses an input script, naming the file in any error.
pub fn parse_script(text: &str, file: &std::path::Path) -> Result<InputScript, String> {
    InputScript::from_json(text).map_err(|e| format!("{}: {e}", file.display()))
}

/// Runs the rollout.
pub fn run(a: &RolloutArgs) -> Result<(), String> {
    let text =
        std::fs::read_to_string(&a.script).map_err(|e| format!("{}: {e}", a.script.display()))?;
    let script = parse_script(&text, &a.script)?;
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        return Err(format!("--seconds must be in (0, 3600], got {}", a.seconds));
    }
    if !(1..=45).contains(&a.replan_every) {
        return Err(format!(
            "--replan-every must be 1–45 frames, got {}",
            a.replan_every
        ));
    }
    let device = crate::backend::device(&a.backend)?;
    let options = planner_options(
        a.no_tgm,
        a.no_guidance,
        a.steps,
        a.guidance_schedule.as_deref(),
        a.gradient.as_deref(),
    )?;
    let planner = load_planner(&a.weights, &device, options)?;
    let mut ctl = Controller::new(
        &StartMotion::standing(),
        planner.skeleton().clone(),
        ControllerOptions {
            replan_every: a.replan_every,
            seed: a.seed,
            record_seconds: a.seconds + 1.0,
            ..Default::default()
        },
    );
    let frames = (a.seconds * smg_core::FPS).round() as usize;
    let mut played = Vec::with_capacity(frames);
    let mut plan_ms = Vec::new();
    let mut rejections: Vec<String> = Vec::new();
    let t0 = std::time::Instant::now();
    for i in 0..frames {
        ctl.set_input(script.input_at(i as f32 / smg_core::FPS));
        if ctl.needs_plan() {
            let req = ctl.plan_request();
            let plan = planner.plan_blocking(&req).map_err(|e| e.to_string())?;
            plan_ms.push(plan.timings.total_ms);
            if let Err(e) = ctl.accept(plan) {
                rejections.push(format!(
                    "{:.2} s ({}): {e}",
                    i as f32 / smg_core::FPS,
                    ctl.input().skill.name()
                ));
            }
        }
        played.push(ctl.advance());
    }
    let bvh = write_bvh(planner.skeleton(), &played);
    std::fs::write(&a.out, bvh).map_err(|e| format!("{}: {e}", a.out.display()))?;
    if let Some(j) = &a.json {
        let text = serde_json::to_string(&serde_json::json!({
            "fps": smg_core::FPS,
            "seed": a.seed,
            "replan_every": a.replan_every,
            "options": planner.options(),
            "counters": ctl.counters(),
            "frames": played,
        }))
        .map_err(|e| e.to_string())?;
        std::fs::write(j, text).map_err(|e| format!("{}: {e}", j.display()))?;
    }
    plan_ms.sort_by(|x, y| x.total_cmp(y));
    for r in rejections.iter().take(12) {
        eprintln!("discarded at {r}");
    }
    let c = ctl.counters();
    let end = played.last().map(|f| f.world_root()).unwrap_or_default();
    eprintln!(
        "{} frames ({:.1} s) in {:.1} s; {} plans (median {:.0} ms), {} discarded, {} starved frames, {} ball returns; end root ({:.2}, {:.2}) m; wrote {}",
        frames,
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
pub fn start_motion(out: &Path, seed: u64) -> Result<(), String> {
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
    if clip.len() < b {
        return Err("the generated standing clip is too short".into());
    }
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
    std::fs::write(out, serde_json::to_string(&m).map_err(|e| e.to_string())?)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
