//! `smg train tgm|mdm`: configuration files, progress bar, checkpoints,
//! resume, the loss-curve plot and the weights manifest.

use anyhow::Context;
use indicatif::ProgressBar;
use serde::{Deserialize, Serialize};
use smg_data::lead_in::{split_training_lead_ins, LeadInSplit};
use smg_model::losses::MdmLossWeights;
use smg_model::packed_train::{train_mdm_packed, train_tgm_packed};
use smg_model::train::{
    train_mdm, train_tgm, LogPoint, MdmTrainConfig, OptimSchedule, Progress, Resume,
    TgmTrainConfig, TrainObserver,
};
use smg_model::weights::{
    read, save, sha256_hex, ModelKind, Precision as FilePrecision, WeightsMeta,
};
use smg_model::{MdmConfig, TgmConfig};
use smg_packed::train::Precision;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Deserialize)]
struct ConfigFile<M> {
    model: M,
    optim: OptimSchedule,
    paper_schedule: Option<OptimSchedule>,
    loss: Option<MdmLossWeights>,
    /// How the training clips are prepared before windows are drawn.
    #[serde(default)]
    data: DataPrep,
}

/// The config file's `data` section: what `smg train` does to the training
/// clips before it draws windows from them.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize)]
struct DataPrep {
    /// Cut the event clips that start from a dribble into a dribble and the
    /// event from its onset (`smg_data::lead_in`); `None` keeps them whole.
    #[serde(default)]
    lead_ins: Option<LeadInSplit>,
}

/// The networks `smg train` trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrainModel {
    /// The trajectory model.
    Tgm,
    /// The motion diffusion model.
    Mdm,
    /// The evaluation's skill classifier.
    Classifier,
}

/// Options of a training run.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// Which network.
    #[arg(value_enum)]
    pub model: TrainModel,
    /// Dataset file.
    #[arg(long, default_value = "data/synth.safetensors")]
    pub data: PathBuf,
    /// Configuration file (default: configs/<model>.json).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where the weights, manifest and loss curve go.
    #[arg(long, default_value = "weights")]
    pub out: PathBuf,
    /// Checkpoint folder (one subfolder per model).
    #[arg(long, default_value = "checkpoints")]
    pub checkpoints: PathBuf,
    /// Continue from the last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Start from these weights (e.g. the committed `weights/mdm.safetensors`,
    /// f16 or f32) as both the model and its EMA, at step 0 of the schedule.
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Use the paper's full schedule from the config (for a GPU).
    #[arg(long)]
    pub full: bool,
    /// Override the number of steps (for smoke runs).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Backend: flex (CPU).
    #[arg(long, default_value = "flex")]
    pub backend: String,
    /// Trainer: `cpu` (smg-packed's forward/backward, losses in burn; the
    /// default on the flex backend) or `burn` (burn autodiff end to end;
    /// the default, and the only choice, on GPU backends).
    #[arg(long, default_value = "auto")]
    pub trainer: String,
    /// Products of the CPU trainer: `bf16` (AMX tiles or AVX512-BF16, f32
    /// sums; the default where the CPU has either) or `f32`.
    #[arg(long, default_value = "auto")]
    pub precision: String,
}

/// Which trainer runs, and in what precision (None: burn autodiff).
fn cpu_trainer(a: &TrainArgs) -> anyhow::Result<Option<Precision>> {
    match (a.trainer.as_str(), a.backend.as_str()) {
        ("auto" | "cpu", "flex") => {}
        ("auto" | "burn", _) => return Ok(None),
        ("cpu", other) => anyhow::bail!(
            "the CPU trainer runs on the flex backend only, not {other:?} (use --trainer burn)"
        ),
        (other, _) => anyhow::bail!("unknown trainer {other:?} (cpu, burn or auto)"),
    }
    Ok(Some(match a.precision.as_str() {
        "auto" => Precision::fastest(),
        "f32" => Precision::F32,
        "bf16" => Precision::Bf16,
        other => anyhow::bail!("unknown precision {other:?} (bf16, f32 or auto)"),
    }))
}

struct Observer {
    bar: ProgressBar,
    dir: PathBuf,
    log: std::fs::File,
}

impl TrainObserver for Observer {
    fn log(&mut self, p: &LogPoint, total: usize) {
        use std::io::Write;
        self.bar.set_length(total as u64);
        self.bar.set_position(p.step as u64);
        let held = p
            .held_out
            .map(|h| format!(" held-out {h:.4}"))
            .unwrap_or_default();
        self.bar.set_message(format!(
            "loss {:.4}{held} | {:.1} samples/s | lr {:.2e}",
            p.train, p.samples_per_s, p.lr
        ));
        let line = format!(
            "step {}/{total}: train {:.4}{held}, {:.1} samples/s",
            p.step, p.train, p.samples_per_s
        );
        if self.bar.is_hidden() {
            // No terminal (a log file): a plain line every 50 steps and at epoch ends.
            if p.held_out.is_some() || p.step.is_multiple_of(50) {
                eprintln!("{line}");
            }
        } else if p.held_out.is_some() {
            self.bar.println(line);
        }
        let _ = writeln!(self.log, "{}", serde_json::to_string(p).unwrap_or_default());
    }
    fn checkpoint(&mut self, model: &[u8], ema: &[u8], progress: &Progress) {
        if let Err(e) = std::fs::create_dir_all(&self.dir) {
            eprintln!("warning: checkpoint folder {}: {e}", self.dir.display());
        }
        let progress = serde_json::to_string_pretty(progress).unwrap_or_default();
        write_checkpoint_file(&self.dir.join("model.safetensors"), model);
        write_checkpoint_file(&self.dir.join("ema.safetensors"), ema);
        write_checkpoint_file(&self.dir.join("progress.json"), progress.as_bytes());
    }
    fn optimizer_state(&mut self, bytes: &[u8]) {
        write_checkpoint_file(&self.dir.join("optimizer.safetensors"), bytes);
    }
}

/// Writes one checkpoint file through a temporary file and a rename (an interrupted
/// write leaves the previous file whole); a failure is reported, not fatal.
fn write_checkpoint_file(path: &Path, bytes: &[u8]) {
    let tmp = path.with_extension("tmp");
    if let Err(e) = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path)) {
        eprintln!(
            "warning: checkpoint {}: {e} (training goes on; the next checkpoint tries again)",
            path.display()
        );
    }
}

/// An SVG line plot of training and held-out losses (log scale).
pub fn loss_svg(history: &[LogPoint], title: &str) -> String {
    let (w, h, pad) = (760.0f32, 420.0f32, 60.0f32);
    let positive = |v: &f32| v.is_finite() && *v > 0.0;
    let series = |value: fn(&LogPoint) -> Option<f32>| -> Vec<(usize, f32)> {
        let point = |p: &LogPoint| value(p).filter(positive).map(|v| (p.step, v));
        history.iter().filter_map(point).collect()
    };
    let (pts, held) = (series(|p| Some(p.train)), series(|p| p.held_out));
    let all: Vec<f32> = pts.iter().chain(&held).map(|p| p.1).collect();
    let lo = all.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = all.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo.ln(), hi.ln())
    } else {
        (0.0, 1.0)
    };
    let max_step = history.last().map(|p| p.step).unwrap_or(1).max(1) as f32;
    let x = |s: usize| pad + (w - 2.0 * pad) * s as f32 / max_step;
    let y = |v: f32| h - pad - (h - 2.0 * pad) * (v.ln() - lo) / (hi - lo).max(1e-6);
    let line = |p: &[(usize, f32)]| {
        p.iter()
            .map(|(s, v)| format!("{:.1},{:.1}", x(*s), y(*v)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut svg = format!("<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n<rect width='100%' height='100%' fill='white'/>\n<text x='{pad}' y='24' font-size='15'>{title}</text>\n");
    svg += &format!("<line x1='{pad}' y1='{}' x2='{}' y2='{}' stroke='#888'/><line x1='{pad}' y1='{pad}' x2='{pad}' y2='{}' stroke='#888'/>\n", h - pad, w - pad, h - pad, h - pad);
    for k in 0..=4 {
        let v = (lo + (hi - lo) * k as f32 / 4.0).exp();
        svg += &format!("<text x='4' y='{:.1}'>{v:.3}</text>\n", y(v) + 4.0);
    }
    let (text_x, text_y, last) = (w - pad - 60.0, h - pad + 30.0, max_step as usize);
    svg += &format!("<text x='{text_x:.1}' y='{text_y}'>step {last}</text>\n");
    for (points, colour, width) in [(&pts, "#2a5bd7", "1.5"), (&held, "#e07b00", "2.5")] {
        svg += &format!(
            "<polyline fill='none' stroke='{colour}' stroke-width='{width}' points='{}'/>\n",
            line(points)
        );
    }
    svg += &format!("<text x='{}' y='{}' fill='#2a5bd7'>train (mean per 10 steps)</text><text x='{}' y='{}' fill='#e07b00'>held-out (EMA-free model, fixed windows)</text>\n</svg>\n", w - 320.0, pad, w - 320.0, pad + 16.0);
    svg
}

#[derive(Serialize)]
struct Manifest<'a, M: Serialize> {
    file: String,
    sha256: String,
    bytes: usize,
    model: &'a str,
    precision: &'a str,
    config: &'a M,
    schedule: &'a OptimSchedule,
    loss: Option<&'a MdmLossWeights>,
    data_prep: DataPrep,
    data: String,
    data_source: String,
    data_frames: usize,
    data_clips: usize,
    steps: usize,
    wall_s: f64,
    final_train_loss: Option<f32>,
    final_held_out_loss: Option<f32>,
    backend: &'a str,
    command: String,
}

fn read_resume(dir: &Path) -> anyhow::Result<(Vec<u8>, Vec<u8>, Progress)> {
    let m =
        std::fs::read(dir.join("model.safetensors")).with_context(|| dir.display().to_string())?;
    let e =
        std::fs::read(dir.join("ema.safetensors")).with_context(|| dir.display().to_string())?;
    let p: Progress = serde_json::from_slice(&std::fs::read(dir.join("progress.json"))?)?;
    Ok((m, e, p))
}

/// Runs `smg train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<()> {
    let kind = match a.model {
        TrainModel::Tgm => ModelKind::Tgm,
        TrainModel::Mdm => ModelKind::Mdm,
        TrainModel::Classifier => {
            return crate::eval_cmd::train_classifier(&a.data, &a.out, a.steps.unwrap_or(400));
        }
    };
    let device = crate::backend::device(&a.backend)?;
    let mut ds = crate::load_dataset(&a.data)?;
    let config = a
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("configs/{}.json", kind.name())));
    let text = std::fs::read_to_string(&config).with_context(|| config.display().to_string())?;
    let prep: DataPrep = serde_json::from_str::<ConfigFile<serde_json::Value>>(&text)
        .with_context(|| config.display().to_string())?
        .data;
    if let Some(lead_ins) = prep.lead_ins {
        let (split, report) = split_training_lead_ins(ds, lead_ins);
        ds = split;
        eprintln!(
            "lead-ins: {} training clips cut before their event, {} of them into a dribble clip ({} frames; {} frames between)",
            report.split_clips, report.dribble_clips, report.dribble_frames, report.gap_frames
        );
    }
    let ckpt = a.checkpoints.join(kind.name());
    let trainer = cpu_trainer(a)?;
    let backend_label = match trainer {
        Some(p) => format!("{} (CPU trainer, {} products)", a.backend, p.name()),
        None => format!("{} (burn autodiff)", a.backend),
    };
    // The optimizer's moments continue a resumed CPU run (burn's are not saved).
    let optimizer = match (a.resume, trainer) {
        (true, Some(_)) => std::fs::read(ckpt.join("optimizer.safetensors")).ok(),
        _ => None,
    };
    let resume_bytes = match (&a.init, a.resume) {
        (Some(init), _) => {
            let w = std::fs::read(init).with_context(|| init.display().to_string())?;
            Some((w.clone(), w, Progress::default()))
        }
        (None, true) => Some(read_resume(&ckpt)?),
        (None, false) => None,
    };
    // A warm start keeps the normalisation its network learned with, so a
    // continuation on fresh data still pairs with the other model of its run.
    if let Some((model, _, _)) = &resume_bytes {
        let (meta, _) =
            read::<serde_json::Value>(model, kind, None).context("the weights to continue from")?;
        ds.norm.motion = meta.motion_norm;
        ds.norm.trajectory = meta.traj_norm;
    }
    let bar = crate::progress_bar(
        1,
        "{spinner} [{bar:30}] {pos}/{len} steps, eta {eta} | {msg}",
    );
    std::fs::create_dir_all(&ckpt)?;
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(ckpt.join("log.jsonl"))?;
    let mut obs = Observer {
        bar: bar.clone(),
        dir: ckpt.clone(),
        log,
    };
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let t0 = Instant::now();
    std::fs::create_dir_all(&a.out)?;
    let resume = resume_bytes.as_ref().map(|(m, e, p)| Resume {
        model: m,
        ema: e,
        progress: p.clone(),
    });
    let provenance = format!("{command} (data {})", a.data.display());
    let pick = |cf_optim: OptimSchedule, paper: Option<OptimSchedule>| -> OptimSchedule {
        let mut o = paper.filter(|_| a.full).unwrap_or(cf_optim);
        if let Some(s) = a.steps {
            o.steps = s;
            o.warmup = o.warmup.min(s / 4 + 1);
            o.epoch_steps = o.epoch_steps.min(s.max(1));
        }
        o
    };
    // The two networks differ only in their types, trainers and loss weights.
    macro_rules! train {
        ($cfg:ident, $packed:ident, $burn:ident, $loss:expr) => {{
            let (model, progress) = match trainer {
                Some(p) => $packed(
                    &ds,
                    &$cfg,
                    &device,
                    resume,
                    optimizer.as_deref(),
                    &mut obs,
                    provenance.clone(),
                    p,
                ),
                None => $burn(&ds, &$cfg, &device, resume, &mut obs, provenance.clone()),
            }?;
            let meta = WeightsMeta {
                config: $cfg.model.clone(),
                motion_norm: ds.norm.motion.clone(),
                traj_norm: ds.norm.trajectory.clone(),
                provenance,
            };
            let bytes = save(&model, kind, &meta, FilePrecision::F16)?;
            let config_json = serde_json::to_value(&$cfg.model).unwrap_or_default();
            (bytes, progress, $cfg.optim, config_json, $loss)
        }};
    }
    let (bytes, progress, schedule_used, config_json, loss_used) = match kind {
        ModelKind::Tgm => {
            let cf: ConfigFile<TgmConfig> =
                serde_json::from_str(&text).with_context(|| config.display().to_string())?;
            let cfg = TgmTrainConfig {
                model: cf.model,
                optim: pick(cf.optim, cf.paper_schedule),
            };
            train!(cfg, train_tgm_packed, train_tgm, None)
        }
        ModelKind::Mdm => {
            let cf: ConfigFile<MdmConfig> =
                serde_json::from_str(&text).with_context(|| config.display().to_string())?;
            let cfg = MdmTrainConfig {
                model: cf.model,
                optim: pick(cf.optim, cf.paper_schedule),
                loss: cf.loss.unwrap_or_default(),
            };
            train!(cfg, train_mdm_packed, train_mdm, Some(cfg.loss))
        }
    };
    bar.finish_and_clear();
    let (history, wall) = (progress.history, progress.wall_s);
    let name = kind.name();
    let file_name = format!("{name}.safetensors");
    let file = a.out.join(&file_name);
    std::fs::write(&file, &bytes)?;
    let (steps, batch) = (schedule_used.steps, schedule_used.batch_size);
    let title = name.to_uppercase() + &format!(" loss ({steps} steps, batch {batch})");
    let svg = loss_svg(&history, &title);
    std::fs::write(a.out.join(format!("{name}_loss.svg")), svg)?;
    let manifest = Manifest {
        file: file_name,
        sha256: sha256_hex(&bytes),
        bytes: bytes.len(),
        model: name,
        precision: "f16",
        config: &config_json,
        schedule: &schedule_used,
        loss: loss_used.as_ref(),
        data_prep: prep,
        data: a.data.display().to_string(),
        data_source: ds.source.clone(),
        data_frames: ds.frames(),
        data_clips: ds.clips.len(),
        steps: history.last().map(|p| p.step).unwrap_or(0),
        wall_s: wall,
        final_train_loss: history
            .iter()
            .rev()
            .find(|p| p.train.is_finite())
            .map(|p| p.train),
        final_held_out_loss: history.iter().rev().find_map(|p| p.held_out),
        backend: &backend_label,
        command,
    };
    let manifest_json = serde_json::to_string_pretty(&manifest)?;
    std::fs::write(a.out.join(format!("{name}.manifest.json")), manifest_json)?;
    let (mb, seconds) = (bytes.len() as f64 / 1e6, t0.elapsed().as_secs_f64());
    let (file, sha) = (file.display(), &manifest.sha256);
    eprintln!("wrote {file} ({mb:.1} MB, sha256 {sha}) in {seconds:.0} s");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn configs() -> Vec<(String, String)> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("the configs folder")
            .map(|e| e.expect("a config file").path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        files
            .into_iter()
            .map(|p| {
                let name = p
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned();
                (
                    name,
                    std::fs::read_to_string(&p).expect("a readable config"),
                )
            })
            .collect()
    }

    #[test]
    fn every_committed_config_parses_for_its_network() {
        let all = configs();
        assert!(all.len() >= 4, "{} configs", all.len());
        for (name, text) in &all {
            let parsed = if name.starts_with("tgm") {
                serde_json::from_str::<ConfigFile<TgmConfig>>(text).map(|c| c.data)
            } else {
                serde_json::from_str::<ConfigFile<MdmConfig>>(text).map(|c| c.data)
            };
            if let Err(e) = parsed {
                panic!("{name}: {e}");
            }
        }
    }

    #[test]
    fn the_data_section_asks_for_the_lead_in_cut_and_defaults_to_none() {
        let all = configs();
        let prep = |file: &str| {
            let (_, text) = all.iter().find(|(n, _)| n == file).expect("the config");
            serde_json::from_str::<ConfigFile<serde_json::Value>>(text)
                .expect("a valid config")
                .data
        };
        assert_eq!(
            prep("mdm_run25.json").lead_ins,
            Some(LeadInSplit::default())
        );
        assert_eq!(
            prep("mdm_run27.json").lead_ins,
            Some(LeadInSplit {
                shots: false,
                ..LeadInSplit::default()
            })
        );
        assert_eq!(prep("mdm_run24.json").lead_ins, None);
    }
}
