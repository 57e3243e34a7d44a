//! `smg bench fuzz`: every loader a user can feed a file to, against seeded
//! mutations of real inputs (truncations, bit flips, overwritten spans,
//! inserted junk, huge length-like values, random bytes: `smg_core::mutate`),
//! 100 000 cases each by default. Reports accepted / refused / panicked
//! inputs, the distinct errors, refusals that do not name the file, and the
//! largest allocation one case made (the binary's counting allocator).
//! CI runs the same loaders with a few thousand cases (`hostile_files.rs` in
//! smg-data and smg-runtime).

use crate::alloc_count::COUNTING;
use anyhow::Context;
use burn::tensor::Device;
use smg_core::mutate::{fuzz, AllocProbe, FuzzReport};
use smg_data::dataset::Dataset;
use smg_data::import::pickle::unpickle;
use smg_data::import::soccer_x::{clip_from_bytes, ImportOptions};
use smg_data::import::torch::pickle_bytes;
use smg_data::synth::{generate, SynthConfig};
use smg_model::weights::{load, save, ModelKind, Precision, WeightsMeta};
use smg_model::{MdmConfig, TgmConfig};
use smg_runtime::{Planner, PlannerOptions};
use std::path::Path;
use std::time::Instant;

/// Peak allocation per case from the counting allocator.
struct Counting;

impl AllocProbe for Counting {
    fn start(&self) {
        COUNTING.reset_peak();
    }
    fn peak(&self) -> usize {
        COUNTING.peak_above_start()
    }
}

/// A loader's bound on what one case may allocate: `per_input` times the
/// input's size plus `fixed` bytes.
struct Bound {
    per_input: usize,
    fixed: usize,
}

/// The loaders, in the order they run (their seeds follow it).
const LOADERS: [&str; 6] = [
    "Soccer-X torch zip (importer)",
    "pickle reader (inside the importer)",
    "dataset loader",
    "weights loader, trajectory file",
    "weights loader, motion file",
    "rollout script parser",
];

struct Row {
    name: &'static str,
    report: FuzzReport,
    bound: Bound,
    seconds: f64,
}

/// Small weight files of both models (1 layer, width 32, seeded) with the
/// committed weights' normalisation: the loader's work per case stays
/// small, so 100 000 cases run in minutes.
fn small_weights(weights: &Path) -> anyhow::Result<(Vec<u8>, Vec<u8>)> {
    let device = Device::flex();
    // The same small files every run, so that a case replays.
    device.seed(0x5EED);
    let read = |f: &str| {
        std::fs::read(weights.join(f)).with_context(|| weights.join(f).display().to_string())
    };
    let (_, tgm_meta) = load::<TgmConfig>(&read("tgm.safetensors")?, None, &device)?;
    let (_, mdm_meta) = load::<MdmConfig>(&read("mdm.safetensors")?, None, &device)?;
    let tgm_cfg = TgmConfig {
        layers: 1,
        heads: 2,
        d_model: 32,
        d_ff: 64,
        ..tgm_meta.config.clone()
    };
    let mdm_cfg = MdmConfig {
        layers: 1,
        heads: 2,
        d_model: 32,
        d_ff: 64,
        ..mdm_meta.config.clone()
    };
    let tgm = save(
        &tgm_cfg.init(&device),
        ModelKind::Tgm,
        &WeightsMeta {
            config: tgm_cfg,
            ..tgm_meta
        },
        Precision::F16,
    )?;
    let mdm = save(
        &mdm_cfg.init(&device),
        ModelKind::Mdm,
        &WeightsMeta {
            config: mdm_cfg,
            ..mdm_meta
        },
        Precision::F16,
    )?;
    Ok((tgm, mdm))
}

/// Runs every loader (those whose name contains `only`) for `cases`
/// mutations each, or for the one case `case`, and prints the table.
pub fn run(
    cases: u64,
    weights: &Path,
    only: Option<&str>,
    case: Option<u64>,
) -> anyhow::Result<()> {
    let range = case.map_or(0..cases, |c| c..c + 1);
    let fixture = Path::new("tests/fixtures/soccer_x/good/player01/dribble_001.pt");
    let clip = std::fs::read(fixture)
        .with_context(|| format!("{} (run from the repository root)", fixture.display()))?;
    let pickle = pickle_bytes(&clip).with_context(|| fixture.display().to_string())?;
    let dataset = Dataset::build(
        generate(
            &SynthConfig {
                frames: 1_500,
                seed: 9,
                players: 4,
            },
            &|_| {},
        ),
        9,
        "fuzz".into(),
    )
    .and_then(|d| d.to_bytes())?;
    let script_path = Path::new("tests/fixtures/rollout/dribble_turn_shoot.json");
    let script = std::fs::read(script_path).with_context(|| script_path.display().to_string())?;
    let (tgm, mdm) = small_weights(weights)?;
    let device = Device::flex();
    let planner = |t: &[u8], m: &[u8]| {
        Planner::from_bytes(t, m, (None, None), &device, PlannerOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    // Panics are counted, not printed.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut rows = Vec::new();
    let mut go = |name: &'static str,
                  good: &[u8],
                  head: Option<usize>,
                  file: Option<&str>,
                  bound: Bound,
                  load: &dyn Fn(&[u8]) -> Result<(), String>| {
        // Each loader keeps its seed whichever others run.
        let seed = 0xF022_0000 + LOADERS.iter().position(|l| *l == name).unwrap_or(0) as u64;
        if only.is_some_and(|o| !name.contains(o)) {
            return;
        }
        let t0 = Instant::now();
        let report = fuzz(good, range.clone(), seed, head, file, &Counting, load);
        eprintln!(
            "{name}: {} cases in {:.0} s",
            report.cases,
            t0.elapsed().as_secs_f64()
        );
        rows.push(Row {
            name,
            report,
            bound,
            seconds: t0.elapsed().as_secs_f64(),
        });
    };
    go(
        "Soccer-X torch zip (importer)",
        &clip,
        Some(512),
        Some("mutated.pt"),
        Bound {
            per_input: 64,
            fixed: 8 << 20,
        },
        &|b| {
            clip_from_bytes(b, "mutated.pt", 1, &ImportOptions::default())
                .map(|_| ())
                .map_err(|e| e.to_string())
        },
    );
    go(
        "pickle reader (inside the importer)",
        &pickle,
        Some(512),
        None,
        Bound {
            per_input: 64,
            fixed: 8 << 20,
        },
        &|b| unpickle(b).map(|_| ()).map_err(|e| e.to_string()),
    );
    go(
        "dataset loader",
        &dataset,
        Some(512),
        Some("mutated.safetensors"),
        Bound {
            per_input: 16,
            fixed: 8 << 20,
        },
        &|b| {
            Dataset::from_bytes(b, "mutated.safetensors")
                .map(|_| ())
                .map_err(|e| e.to_string())
        },
    );
    go(
        "weights loader, trajectory file",
        &tgm,
        Some(4096),
        Some("trajectory (tgm)"),
        Bound {
            per_input: 64,
            fixed: 32 << 20,
        },
        &|b| planner(b, &mdm),
    );
    go(
        "weights loader, motion file",
        &mdm,
        Some(4096),
        Some("motion (mdm)"),
        Bound {
            per_input: 64,
            fixed: 32 << 20,
        },
        &|b| planner(&tgm, b),
    );
    go(
        "rollout script parser",
        &script,
        None,
        Some("mutated.json"),
        Bound {
            per_input: 64,
            fixed: 1 << 20,
        },
        &|b| {
            crate::rollout_cmd::parse_script(&String::from_utf8_lossy(b), Path::new("mutated.json"))
                .map(|_| ())
                .map_err(|e| format!("{e:#}"))
        },
    );
    std::panic::set_hook(hook);

    println!("| loader | cases | accepted | refused | panics | distinct errors | refusals not naming the file | largest input | largest allocation of one case (bound) | s |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut failed = Vec::new();
    for r in &rows {
        let f = &r.report;
        let bound = r.bound.per_input * f.max_input_bytes + r.bound.fixed;
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.1} KiB | {:.1} MiB ({:.0} MiB) | {:.0} |",
            r.name,
            f.cases,
            f.accepted,
            f.refused,
            f.panics.len(),
            f.errors.len(),
            f.unnamed.len(),
            f.max_input_bytes as f64 / 1024.0,
            f.max_peak_bytes as f64 / (1 << 20) as f64,
            bound as f64 / (1 << 20) as f64,
            r.seconds
        );
        if let Some(problem) = f.failure() {
            failed.push(format!(
                "{}: {problem} (replay one case: smg bench fuzz --only {:?} --case N)",
                r.name, r.name
            ));
        }
        if f.max_peak_bytes > bound {
            failed.push(format!(
                "{}: one case allocated {} bytes (bound {bound})",
                r.name, f.max_peak_bytes
            ));
        }
    }
    println!();
    for r in &rows {
        let mut common: Vec<_> = r.report.errors.iter().collect();
        common.sort_by(|a, b| b.1.cmp(a.1));
        println!("{} — most common errors:", r.name);
        for (e, n) in common.iter().take(3) {
            println!("  {n} × {e}");
        }
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(anyhow::anyhow!(failed.join("\n")))
    }
}
