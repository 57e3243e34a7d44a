//! `smg`: the SMGDiff playground's command line.
//!
//! ```text
//! smg data synth   --frames 320000 --seed 1 --out data/synth.safetensors
//! smg data import  --soccer-x DIR --out data/soccer_x.safetensors
//! smg data stats   data/synth.safetensors [--json]
//! smg data preview data/synth.safetensors --clip 12 --out clip12.png
//! smg data start-motion --out weights/start.json
//! smg rollout --script inputs.json --seconds 10 --out clip.bvh [--json frames.json]
//! smg bench replan [--backends flex]
//! smg bench gemm
//! smg bench train
//! smg bench latency [--seeds 3] [--variants]
//! ```

mod alloc_count;
mod backend;
mod bench;
mod bench_train;
mod eval_cmd;
mod fuzz_bench;
mod latency;
mod rollout_cmd;
mod train_cmd;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use smg_data::dataset::Dataset;
use smg_data::import::soccer_x::{clip_from_bytes, find_clips, player_of, ImportOptions};
use smg_data::synth::{generate, plan_specs, SynthConfig};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "smg",
    version,
    about = "SMGDiff soccer-motion playground: data, training, rollout, evaluation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Motion data: synthesise, import, inspect.
    #[command(subcommand)]
    Data(DataCommand),
    /// Train a network: `smg train tgm`, `smg train mdm` or `smg train classifier`.
    Train(TrainCli),
    /// Benchmarks: `smg bench models`, `smg bench replan`, `smg bench gemm`, `smg bench latency`, `smg bench train`.
    Bench(BenchCli),
    /// The paper's Tables 1–4 on the held-out split (writes docs/results.md with --out).
    Eval(EvalCli),
    /// Drive the controller headlessly with a timed input script; write BVH (and JSON).
    Rollout(RolloutCli),
}

#[derive(Args)]
struct EvalCli {
    /// Dataset file.
    #[arg(long, default_value = "data/synth.safetensors")]
    data: PathBuf,
    /// Weights folder (tgm, mdm, classifier).
    #[arg(long, default_value = "weights")]
    weights: PathBuf,
    /// Write the Markdown here (and results_steps.svg beside it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// A small, fast run (2 clips × 2.5 s, 2 seeds) for CI.
    #[arg(long)]
    quick: bool,
    /// Held-out clips.
    #[arg(long, default_value_t = 12)]
    clips: usize,
    /// Seconds per clip.
    #[arg(long, default_value_t = 4.0)]
    seconds: f32,
    /// Seeds per clip (for diversity).
    #[arg(long, default_value_t = 2)]
    seeds: usize,
    /// Only Tables 1 and 2 (a quicker comparison).
    #[arg(long)]
    main_only: bool,
    /// HFTE's position blend exponent for every diffusion row (default: the runtime's).
    #[arg(long)]
    hfte_position: Option<f32>,
}

#[derive(Args)]
struct RolloutCli {
    /// Input script (JSON: {"events": [{"t": 0, "skill": "dribble", "direction": "right"}, ...]}).
    #[arg(long)]
    script: PathBuf,
    /// Seconds to play.
    #[arg(long, default_value_t = 10.0)]
    seconds: f32,
    /// BVH output.
    #[arg(long)]
    out: PathBuf,
    /// Also write the played frames as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Weights folder (tgm.safetensors, mdm.safetensors and manifests).
    #[arg(long, default_value = "weights")]
    weights: PathBuf,
    /// Seed; the same seed and script give the same motion.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Ablation: a straight-line trajectory from the input instead of the trajectory model.
    #[arg(long)]
    no_tgm: bool,
    /// Ablation: no contact guidance.
    #[arg(long)]
    no_guidance: bool,
    /// Denoising steps (at most the model's; fewer are respaced).
    #[arg(long)]
    steps: Option<usize>,
    /// Guided steps: none, end2 (default), start1, start2, end1, start1+end1, ...
    #[arg(long)]
    guidance_schedule: Option<String>,
    /// Gradient for guidance: x0 (w.r.t. the predicted motion, default) or xt (through the network).
    #[arg(long)]
    gradient: Option<String>,
    /// Frames played from each plan before the next replan.
    #[arg(long, default_value_t = 15)]
    replan_every: usize,
    /// Backend: flex (CPU).
    #[arg(long, default_value = "flex")]
    backend: String,
}

#[derive(Args)]
struct BenchCli {
    /// What to measure: models, replan, gemm, latency (frames from an
    /// input change to the motion's response, diffusion vs motion matching),
    /// train or fuzz (every file loader against mutated inputs).
    what: String,
    /// Backends to measure.
    #[arg(long, default_value = "flex")]
    backends: Vec<String>,
    /// Timed repetitions.
    #[arg(long, default_value_t = 10)]
    reps: usize,
    /// Weights folder (for `replan`).
    #[arg(long, default_value = "weights")]
    weights: PathBuf,
    /// Denoising steps (for `replan`; default: the model's).
    #[arg(long)]
    steps: Option<usize>,
    /// Dataset whose training clips the motion matcher searches (for `latency`).
    #[arg(long, default_value = "data/synth.safetensors")]
    data: PathBuf,
    /// Seeds per scenario (for `latency`).
    #[arg(long, default_value_t = 3)]
    seeds: usize,
    /// For `latency`: one column per runtime variant of the diffusion planner
    /// (anticipation, HFTE's position exponent, continuity correction, TGM)
    /// instead of the comparison with motion matching.
    #[arg(long)]
    variants: bool,
    /// Precisions of the CPU trainer to measure (for `train`): f32, bf16.
    #[arg(long, value_delimiter = ',', default_values_t = vec!["f32".to_string(), "bf16".to_string()])]
    precision: Vec<String>,
    /// Batch sizes (for `train`).
    #[arg(long, value_delimiter = ',', default_values_t = vec![32usize, 64])]
    batch: Vec<usize>,
    /// Mutated inputs per loader (for `fuzz`).
    #[arg(long, default_value_t = 100_000)]
    cases: u64,
    /// Only the loaders whose name contains this (for `fuzz`).
    #[arg(long)]
    only: Option<String>,
    /// Replay this one case (for `fuzz`).
    #[arg(long)]
    case: Option<u64>,
}

#[derive(Args)]
struct TrainCli {
    /// Which network: tgm or mdm.
    model: String,
    /// Dataset file.
    #[arg(long, default_value = "data/synth.safetensors")]
    data: PathBuf,
    /// Configuration file (default: configs/<model>.json).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Where the weights, manifest and loss curve go.
    #[arg(long, default_value = "weights")]
    out: PathBuf,
    /// Checkpoint folder (one subfolder per model).
    #[arg(long, default_value = "checkpoints")]
    checkpoints: PathBuf,
    /// Continue from the last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start from these weights (e.g. the committed `weights/mdm.safetensors`,
    /// f16 or f32) as both the model and its EMA, at step 0 of the schedule.
    #[arg(long, conflicts_with = "resume")]
    init: Option<PathBuf>,
    /// Use the paper's full schedule from the config (for a GPU).
    #[arg(long)]
    full: bool,
    /// Override the number of steps (for smoke runs).
    #[arg(long)]
    steps: Option<usize>,
    /// Backend: flex (CPU).
    #[arg(long, default_value = "flex")]
    backend: String,
    /// Trainer: `cpu` (smg-fast's forward/backward, losses in burn; the
    /// default on the flex backend) or `burn` (burn autodiff end to end;
    /// the default, and the only choice, on GPU backends).
    #[arg(long, default_value = "auto")]
    trainer: String,
    /// Products of the CPU trainer: `bf16` (AMX tiles, f32 sums; the
    /// default where the CPU has AMX) or `f32`.
    #[arg(long, default_value = "auto")]
    precision: String,
}

#[derive(Subcommand)]
enum DataCommand {
    /// Generate a synthetic Soccer-X-compatible dataset.
    Synth(SynthArgs),
    /// Import real Soccer-X `.pt` clips.
    Import(ImportArgs),
    /// Print statistics of a dataset file (Markdown, or JSON with --json).
    Stats(StatsArgs),
    /// Render a preview PNG of one clip.
    Preview(PreviewArgs),
    /// Write the controller's start motion (ten standing frames) as JSON.
    StartMotion(StartMotionArgs),
}

#[derive(Args)]
struct StartMotionArgs {
    /// Output JSON.
    #[arg(long, default_value = "weights/start.json")]
    out: PathBuf,
    /// Generator seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

#[derive(Args)]
struct SynthArgs {
    /// Frames to generate at least (30 Hz).
    #[arg(long, default_value_t = 320_000)]
    frames: usize,
    /// Random seed; the same seed gives the same dataset.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of distinct players.
    #[arg(long, default_value_t = 32)]
    players: u32,
    /// Output file (.safetensors).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct ImportArgs {
    /// Folder holding Soccer-X `.pt` files (searched recursively).
    #[arg(long = "soccer-x")]
    soccer_x: PathBuf,
    /// Output file (.safetensors).
    #[arg(long)]
    out: PathBuf,
    /// Body height for the skeleton, m.
    #[arg(long, default_value_t = 1.78)]
    height: f32,
    /// The files are Z-up.
    #[arg(long)]
    z_up: bool,
    /// Skip files that fail to import (each is reported) instead of stopping.
    #[arg(long)]
    skip_bad: bool,
    /// Seed of the train/test split.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Args)]
struct StatsArgs {
    /// Dataset file.
    file: PathBuf,
    /// Print JSON instead of Markdown.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct PreviewArgs {
    /// Dataset file.
    file: PathBuf,
    /// Clip index, or a substring of its name (e.g. `roulette`).
    #[arg(long)]
    clip: String,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

fn synth(a: &SynthArgs) -> Result<(), String> {
    let cfg = SynthConfig {
        frames: a.frames,
        seed: a.seed,
        players: a.players,
    };
    let specs = plan_specs(&cfg);
    let pb = bar(specs.len() as u64, "generating clips");
    let t0 = Instant::now();
    let clips = generate(&cfg, &|_| pb.inc(1));
    pb.finish_and_clear();
    let gen_s = t0.elapsed().as_secs_f32();
    let frames: usize = clips.iter().map(|c| c.len()).sum();
    let source = format!(
        "smg data synth --frames {} --seed {} --players {} (generator {})",
        a.frames,
        a.seed,
        a.players,
        env!("CARGO_PKG_VERSION")
    );
    let ds = Dataset::build(clips, a.seed, source).map_err(|e| e.to_string())?;
    ds.save(&a.out).map_err(|e| e.to_string())?;
    let size = std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "{} clips, {} frames in {:.1} s ({:.0} frames/s generation, {:.1} s total); wrote {} ({:.1} MB)",
        ds.clips.len(),
        frames,
        gen_s,
        frames as f32 / gen_s.max(1e-6),
        t0.elapsed().as_secs_f32(),
        a.out.display(),
        size as f64 / 1e6
    );
    Ok(())
}

fn import(a: &ImportArgs) -> Result<(), String> {
    let files = find_clips(&a.soccer_x).map_err(|e| e.to_string())?;
    if files.is_empty() {
        return Err(format!("no .pt files under {}", a.soccer_x.display()));
    }
    let opts = ImportOptions {
        height: a.height,
        z_up: a.z_up,
        ..Default::default()
    };
    let pb = bar(files.len() as u64, "importing");
    let mut folders = Vec::new();
    let mut clips = Vec::new();
    let mut failures = Vec::new();
    for f in &files {
        let name = f.display().to_string();
        let player = player_of(f, &mut folders);
        let r = std::fs::read(f)
            .map_err(|e| format!("{name}: {e}"))
            .and_then(|b| clip_from_bytes(&b, &name, player, &opts).map_err(|e| e.to_string()));
        match r {
            Ok(c) => clips.push(c),
            Err(e) if a.skip_bad => failures.push(e),
            Err(e) => {
                return Err(format!(
                    "{e}\n(use --skip-bad to import the other files and list every failure)"
                ))
            }
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    for e in &failures {
        eprintln!("skipped: {e}");
    }
    let n = clips.len();
    let ds = Dataset::build(
        clips,
        a.seed,
        format!("smg data import --soccer-x {}", a.soccer_x.display()),
    )
    .map_err(|e| e.to_string())?;
    ds.save(&a.out).map_err(|e| e.to_string())?;
    eprintln!(
        "imported {n} of {} files ({} frames), skipped {}; wrote {}",
        files.len(),
        ds.frames(),
        failures.len(),
        a.out.display()
    );
    Ok(())
}

/// The command that makes the default dataset (the data of the shipped weights).
pub const DEFAULT_DATA_COMMAND: &str =
    "smg data synth --frames 640000 --seed 11 --players 48 --out data/synth.safetensors";

/// Loads a dataset; a missing file's error says how to make one (the
/// loader's own errors already name the file).
pub fn load_dataset(path: &std::path::Path) -> Result<Dataset, String> {
    if !path.exists() {
        return Err(format!(
            "{}: no such dataset file; make it with `{DEFAULT_DATA_COMMAND}` \
             (or `./scripts/train.sh`), or import Soccer-X clips with `smg data import`",
            path.display()
        ));
    }
    Dataset::load(path).map_err(|e| e.to_string())
}

fn stats(a: &StatsArgs) -> Result<(), String> {
    let ds = load_dataset(&a.file)?;
    let s = smg_data::stats::compute(&ds);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
        );
    } else {
        println!(
            "# {}\n\nsource: {}\n\n{}",
            a.file.display(),
            ds.source,
            s.markdown()
        );
    }
    Ok(())
}

fn preview(a: &PreviewArgs) -> Result<(), String> {
    let ds = load_dataset(&a.file)?;
    let index = match a.clip.parse::<usize>() {
        Ok(i) if i < ds.clips.len() => i,
        Ok(i) => {
            return Err(format!(
                "clip {i} does not exist ({} clips)",
                ds.clips.len()
            ))
        }
        Err(_) => ds
            .clips
            .iter()
            .position(|c| c.name.contains(&a.clip))
            .ok_or_else(|| format!("no clip name contains {:?}", a.clip))?,
    };
    let clip = &ds.clips[index];
    let q = smg_data::quality::measure(clip);
    let lines = vec![
        format!(
            "FOOT SLIDING (PAPER) {:.3}  TOE SLIDE {:.2} CM/FRAME  MAX STANCE SLIDE {:.2} CM  PENETRATION {:.2} CM",
            q.slide.value(),
            q.slide.toe_cm_per_frame(),
            q.max_stance_slide * 100.0,
            q.penetration * 100.0
        ),
        format!(
            "LABEL AGREEMENT {}  BALL TOUCH FRAMES {} ({} WITHIN 0.15 M)  UNEXPLAINED BALL CHANGES {}  SPLIT {:?}",
            q.agreement.iter().map(|a| format!("{:.0}", a * 100.0)).collect::<Vec<_>>().join("/"),
            q.ball_contact_frames,
            q.ball_contacts_within_reach,
            q.unexplained_ball_changes,
            ds.split[index]
        ),
    ];
    smg_data::preview::write_png(clip, &lines, &a.out).map_err(|e| e.to_string())?;
    eprintln!("clip {index} ({}) -> {}", clip.name, a.out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match &cli.command {
        Command::Data(DataCommand::Synth(a)) => synth(a),
        Command::Data(DataCommand::Import(a)) => import(a),
        Command::Data(DataCommand::Stats(a)) => stats(a),
        Command::Data(DataCommand::Preview(a)) => preview(a),
        Command::Data(DataCommand::StartMotion(a)) => rollout_cmd::start_motion(&a.out, a.seed),
        Command::Bench(b) if b.what == "models" => bench::run(&b.backends, b.reps),
        Command::Bench(b) if b.what == "replan" => {
            bench::replan(&b.backends, b.reps, &b.weights, b.steps)
        }
        Command::Bench(b) if b.what == "gemm" => bench::gemm(b.reps),
        Command::Bench(b) if b.what == "train" => {
            bench_train::run(&b.data, b.reps, &b.precision, &b.batch)
        }
        Command::Bench(b) if b.what == "latency" => {
            latency::run(&b.weights, &b.data, b.seeds, b.variants)
        }
        Command::Bench(b) if b.what == "fuzz" => {
            fuzz_bench::run(b.cases, &b.weights, b.only.as_deref(), b.case)
        }
        Command::Bench(b) => Err(format!(
            "unknown benchmark {:?} (models, replan, gemm, latency, train, fuzz)",
            b.what
        )),
        Command::Rollout(r) => rollout_cmd::run(&rollout_cmd::RolloutArgs {
            script: r.script.clone(),
            seconds: r.seconds,
            out: r.out.clone(),
            json: r.json.clone(),
            weights: r.weights.clone(),
            seed: r.seed,
            no_tgm: r.no_tgm,
            no_guidance: r.no_guidance,
            steps: r.steps,
            guidance_schedule: r.guidance_schedule.clone(),
            gradient: r.gradient.clone(),
            replan_every: r.replan_every,
            backend: r.backend.clone(),
        }),
        Command::Eval(e) => eval_cmd::run(&eval_cmd::EvalArgs {
            data: e.data.clone(),
            weights: e.weights.clone(),
            out: e.out.clone(),
            quick: e.quick,
            clips: e.clips,
            seconds: e.seconds,
            seeds: e.seeds,
            main_only: e.main_only,
            hfte_position: e.hfte_position,
        }),
        Command::Train(t) if t.model == "classifier" => {
            eval_cmd::train_classifier(&t.data, &t.out, t.steps.unwrap_or(400))
        }
        Command::Train(t) => train_cmd::run(&train_cmd::TrainArgs {
            config: t
                .config
                .clone()
                .unwrap_or_else(|| PathBuf::from(format!("configs/{}.json", t.model))),
            model: t.model.clone(),
            data: t.data.clone(),
            out: t.out.clone(),
            checkpoints: t.checkpoints.clone(),
            resume: t.resume,
            init: t.init.clone(),
            full: t.full,
            steps: t.steps,
            backend: t.backend.clone(),
            trainer: t.trainer.clone(),
            precision: t.precision.clone(),
        }),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
