//! `smg`: the SMGDiff playground's command line (`smg --help` lists the
//! commands, `smg <command> --help` their flags).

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
    Train(train_cmd::TrainArgs),
    /// Benchmarks: `smg bench models`, `smg bench replan`, `smg bench gemm`, `smg bench latency`, `smg bench train`.
    Bench(BenchCli),
    /// The paper's Tables 1–4 on the held-out split (writes docs/results.md with --out).
    Eval(eval_cmd::EvalArgs),
    /// Drive the controller headlessly with a timed input script; write BVH (and JSON).
    Rollout(rollout_cmd::RolloutArgs),
}

/// The benchmarks of `smg bench`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Benchmark {
    /// Burn's networks per backend, and the packed engine.
    Models,
    /// One replan of the committed weights, per backend and guidance.
    Replan,
    /// The matrix-product kernels.
    Gemm,
    /// Frames from an input change to the motion's response, diffusion vs motion matching.
    Latency,
    /// The CPU trainer's step.
    Train,
    /// Every file loader against mutated inputs.
    Fuzz,
}

#[derive(Args)]
struct BenchCli {
    /// What to measure.
    #[arg(value_enum)]
    what: Benchmark,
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

/// A progress bar of `len` steps drawn with `template`.
pub fn progress_bar(len: u64, template: &str) -> ProgressBar {
    ProgressBar::new(len).with_style(
        ProgressStyle::with_template(template)
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    )
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = progress_bar(len, "{msg} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})");
    pb.set_message(what.to_string());
    pb
}

fn synth(a: &SynthArgs) -> anyhow::Result<()> {
    let (frames, seed, players) = (a.frames, a.seed, a.players);
    let cfg = SynthConfig {
        frames,
        seed,
        players,
    };
    let specs = plan_specs(&cfg);
    let pb = bar(specs.len() as u64, "generating clips");
    let t0 = Instant::now();
    let clips = generate(&cfg, &|_| pb.inc(1));
    pb.finish_and_clear();
    let gen_s = t0.elapsed().as_secs_f32();
    let generated: usize = clips.iter().map(|c| c.len()).sum();
    let version = env!("CARGO_PKG_VERSION");
    let source = format!(
        "smg data synth --frames {frames} --seed {seed} --players {players} (generator {version})"
    );
    let ds = Dataset::build(clips, seed, source)?;
    ds.save(&a.out)?;
    let size = std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "{} clips, {generated} frames in {gen_s:.1} s ({:.0} frames/s generation, {:.1} s total); wrote {} ({:.1} MB)",
        ds.clips.len(),
        generated as f32 / gen_s.max(1e-6),
        t0.elapsed().as_secs_f32(),
        a.out.display(),
        size as f64 / 1e6
    );
    Ok(())
}

fn import(a: &ImportArgs) -> anyhow::Result<()> {
    let files = find_clips(&a.soccer_x)?;
    if files.is_empty() {
        anyhow::bail!("no .pt files under {}", a.soccer_x.display());
    }
    let opts = ImportOptions {
        height: a.height,
        z_up: a.z_up,
        ..Default::default()
    };
    let pb = bar(files.len() as u64, "importing");
    let (mut folders, mut clips, mut failures) = (Vec::new(), Vec::new(), Vec::new());
    for f in &files {
        let name = f.display().to_string();
        let player = player_of(f, &mut folders);
        let r = std::fs::read(f)
            .map_err(|e| format!("{name}: {e}"))
            .and_then(|b| clip_from_bytes(&b, &name, player, &opts).map_err(|e| e.to_string()));
        match r {
            Ok(c) => clips.push(c),
            Err(e) if a.skip_bad => failures.push(e),
            Err(e) => anyhow::bail!(
                "{e}\n(use --skip-bad to import the other files and list every failure)"
            ),
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    for e in &failures {
        eprintln!("skipped: {e}");
    }
    let n = clips.len();
    let source = format!("smg data import --soccer-x {}", a.soccer_x.display());
    let ds = Dataset::build(clips, a.seed, source)?;
    ds.save(&a.out)?;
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

/// Loads a dataset; a missing file's error says how to make one.
pub fn load_dataset(path: &std::path::Path) -> anyhow::Result<Dataset> {
    if !path.exists() {
        anyhow::bail!(
            "{}: no such dataset file; make it with `{DEFAULT_DATA_COMMAND}` \
             (or `./scripts/train.sh`), or import Soccer-X clips with `smg data import`",
            path.display()
        );
    }
    Ok(Dataset::load(path)?)
}

fn stats(a: &StatsArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.file)?;
    let s = smg_data::stats::compute(&ds);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        let (file, md) = (a.file.display(), s.markdown());
        println!("# {file}\n\nsource: {}\n\n{md}", ds.source);
    }
    Ok(())
}

fn preview(a: &PreviewArgs) -> anyhow::Result<()> {
    let ds = load_dataset(&a.file)?;
    let index = match a.clip.parse::<usize>() {
        Ok(i) if i < ds.clips.len() => i,
        Ok(i) => anyhow::bail!("clip {i} does not exist ({} clips)", ds.clips.len()),
        Err(_) => ds
            .clips
            .iter()
            .position(|c| c.name.contains(&a.clip))
            .ok_or_else(|| anyhow::anyhow!("no clip name contains {:?}", a.clip))?,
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
    smg_data::preview::write_png(clip, &lines, &a.out)?;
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
        Command::Bench(b) => match b.what {
            Benchmark::Models => bench::run(&b.backends, b.reps),
            Benchmark::Replan => bench::replan(&b.backends, b.reps, &b.weights, b.steps),
            Benchmark::Gemm => bench::gemm(b.reps),
            Benchmark::Train => bench_train::run(&b.data, b.reps, &b.precision, &b.batch),
            Benchmark::Latency => latency::run(&b.weights, &b.data, b.seeds, b.variants),
            Benchmark::Fuzz => fuzz_bench::run(b.cases, &b.weights, b.only.as_deref(), b.case),
        },
        Command::Rollout(r) => rollout_cmd::run(r),
        Command::Eval(e) => eval_cmd::run(e),
        Command::Train(t) => train_cmd::run(t),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes on one line, each once (messages often repeat their source).
fn error_chain(e: &anyhow::Error) -> String {
    let mut message = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !message.contains(&cause) {
            message = format!("{message}: {cause}");
        }
    }
    message
}
