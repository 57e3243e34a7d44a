//! `smg bench models`: forward milliseconds per call (batch 1) and training
//! samples per second of both networks on each backend built in.

use burn::tensor::{Device, Tensor};
use smg_model::tokens::{one_hot, tensor2};
use smg_model::{MdmCondition, MdmConfig, TgmConfig, TgmInput};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    (v[v.len() / 2], v[(v.len() * 9 / 10).min(v.len() - 1)])
}

/// Runs the benchmark on the named backends, printing a Markdown table.
pub fn run(backends: &[String], reps: usize) -> anyhow::Result<()> {
    println!("| backend | TGM forward ms (median / p90) | MDM forward ms (median / p90) | TGM train samples/s | MDM train samples/s |");
    println!("|---|---|---|---|---|");
    for name in backends {
        let dev: Device = crate::backend::device(name)?;
        let tgm = TgmConfig::default().init(&dev);
        let mdm = MdmConfig::default().init(&dev);
        let tin = || TgmInput {
            skill: tensor2(one_hot(&[0], 6), 1, 6, &dev),
            past: Tensor::zeros([1, 10, 8], &dev),
            goal: Tensor::zeros([1, 8], &dev),
            noise: Tensor::ones([1, 45, 8], &dev),
        };
        let cond = MdmCondition {
            skill: tensor2(one_hot(&[0], 6), 1, 6, &dev),
            trajectory: Tensor::zeros([1, 45, 8], &dev),
            past: Tensor::zeros([1, 10, 168], &dev),
        };
        let (mut tt, mut mt) = (Vec::new(), Vec::new());
        for i in 0..reps + 2 {
            let t0 = Instant::now();
            let _ = tgm.forward(tin()).into_data();
            let a = t0.elapsed().as_secs_f64() * 1e3;
            let t1 = Instant::now();
            let _ = mdm
                .forward(
                    Tensor::zeros([1, 45, 168], &dev),
                    mdm.time_features(&[3], &dev),
                    &cond,
                )
                .into_data();
            let b = t1.elapsed().as_secs_f64() * 1e3;
            if i >= 2 {
                tt.push(a);
                mt.push(b);
            }
        }
        let ((tm, tp), (mm, mp)) = (median(tt), median(mt));
        let ad = dev.clone().autodiff();
        let train_rate = |f: &dyn Fn()| {
            let t0 = Instant::now();
            (0..2).for_each(|_| f());
            2.0 * 16.0 / t0.elapsed().as_secs_f64()
        };
        let tgm_ad = TgmConfig::default().init(&ad);
        let tr = train_rate(&|| {
            let x = TgmInput {
                skill: tensor2(one_hot(&[0; 16], 6), 16, 6, &ad),
                past: Tensor::zeros([16, 10, 8], &ad),
                goal: Tensor::zeros([16, 8], &ad),
                noise: Tensor::ones([16, 45, 8], &ad),
            };
            let _ = tgm_ad.forward(x).powf_scalar(2.0).mean().backward();
        });
        let mdm_ad = MdmConfig::default().init(&ad);
        let c16 = MdmCondition {
            skill: tensor2(one_hot(&[0; 16], 6), 16, 6, &ad),
            trajectory: Tensor::zeros([16, 45, 8], &ad),
            past: Tensor::zeros([16, 10, 168], &ad),
        };
        let mr = train_rate(&|| {
            let _ = mdm_ad
                .forward(
                    Tensor::ones([16, 45, 168], &ad),
                    mdm_ad.time_features(&[3; 16], &ad),
                    &c16,
                )
                .powf_scalar(2.0)
                .mean()
                .backward();
        });
        println!("| {name} | {tm:.1} / {tp:.1} | {mm:.1} / {mp:.1} | {tr:.1} | {mr:.1} |");
    }
    packed_models(reps)?;
    println!("\n(training rates: forward + backward of the paper-sized networks, batch 16, no optimiser or FK loss)");
    Ok(())
}

/// Rows of `bench models` for the packed CPU engine, one per kernel this CPU has.
fn packed_models(reps: usize) -> anyhow::Result<()> {
    let dev = Device::flex();
    let tgm = TgmConfig::default().init(&dev);
    let mdm = MdmConfig::default().init(&dev);
    for kernel in smg_packed::Kernel::available() {
        let (ft, fm) = (tgm.to_packed(kernel)?, mdm.to_packed(kernel)?);
        let prepared = fm.prepare(&one_hot(&[0], 6), &[0.0; 45 * 8], &[0.0; 10 * 168])?;
        let time = smg_model::tokens::sinusoid(3.0, 256);
        let (mut tt, mut mt) = (Vec::new(), Vec::new());
        for i in 0..reps + 2 {
            let t0 = Instant::now();
            ft.forward(&one_hot(&[0], 6), &[0.0; 80], &[0.0; 8], &[1.0; 360])?;
            let a = t0.elapsed().as_secs_f64() * 1e3;
            let t1 = Instant::now();
            fm.forward(&[0.0; 45 * 168], &time, &prepared)?;
            let b = t1.elapsed().as_secs_f64() * 1e3;
            if i >= 2 {
                tt.push(a);
                mt.push(b);
            }
        }
        let ((tm, tp), (mm, mp)) = (median(tt), median(mt));
        let gflops = |macs: usize, ms: f64| 2.0 * macs as f64 / ms / 1e6;
        println!(
            "| fast-{} ({:.0} / {:.0} GFLOP/s) | {tm:.1} / {tp:.1} | {mm:.1} / {mp:.1} | – | – |",
            kernel.name(),
            gflops(ft.macs(), tm),
            gflops(fm.macs(), mm)
        );
    }
    Ok(())
}

/// `smg bench replan`: milliseconds per replan of the committed weights and their
/// breakdown, guided and unguided, on each backend.
pub fn replan(
    backends: &[String],
    reps: usize,
    weights: &std::path::Path,
    steps: Option<usize>,
) -> anyhow::Result<()> {
    use smg_runtime::{
        ControlInput, Controller, ControllerOptions, Direction8, GuidanceSchedule, PlannerOptions,
        StartMotion,
    };
    println!("| backend | guidance | replan ms (median / p90) | upload | TGM | HFTE | MDM steps (median each; * = guided) | read |");
    println!("|---|---|---|---|---|---|---|---|");
    for name in backends {
        let dev: Device = crate::backend::device(name)?;
        // The packed engine (on flex only) and burn's kernels, each guided and unguided.
        let on_flex = dev == Device::flex();
        for (packed, schedule) in [true, false]
            .into_iter()
            .filter(|&packed| !packed || on_flex)
            .flat_map(|p| [(p, GuidanceSchedule::END2), (p, GuidanceSchedule::NONE)])
        {
            let mut opts = PlannerOptions {
                steps,
                packed_cpu: packed,
                ..PlannerOptions::default()
            };
            opts.guidance.schedule = schedule;
            let t_load = Instant::now();
            let planner = crate::rollout_cmd::load_planner(weights, &dev, opts)?;
            let load_ms = t_load.elapsed().as_secs_f64() * 1e3;
            let label = match planner.packed_kernel() {
                Some(k) => format!("{name} + packed {} ×{}", k.name(), smg_packed::threads()),
                None => format!("{name} (burn kernels)"),
            };
            eprintln!("{label}: weights loaded and prepared in {load_ms:.0} ms");
            let mut ctl = Controller::new(
                &StartMotion::standing(),
                planner.skeleton().clone(),
                ControllerOptions::default(),
            );
            ctl.set_input(ControlInput {
                direction: Some(Direction8::Right),
                skill: smg_core::Skill::Dribble,
            });
            for _ in 0..5 {
                ctl.advance();
            }
            let mut runs = Vec::new();
            for i in 0..reps + 2 {
                let mut req = ctl.plan_request();
                req.seed = i as u64;
                let plan = planner.plan_blocking(&req)?;
                if i >= 2 {
                    runs.push(plan.timings);
                }
            }
            let pick = |f: &dyn Fn(&smg_runtime::plan::PlanTimings) -> f64| {
                median(runs.iter().map(f).collect())
            };
            let (tm, tp) = pick(&|t| t.total_ms);
            let per_step: Vec<String> = (0..runs[0].mdm_steps_ms.len())
                .map(|k| {
                    let guided = if runs[0].guided[k] { "*" } else { "" };
                    format!("{:.1}{guided}", pick(&|t| t.mdm_steps_ms[k]).0)
                })
                .collect();
            println!(
                "| {label} | {schedule} | {tm:.1} / {tp:.1} | {:.2} | {:.1} | {:.2} | {} | {:.2} |",
                pick(&|t| t.upload_ms).0,
                pick(&|t| t.tgm_ms).0,
                pick(&|t| t.hfte_ms).0,
                per_step.join(" "),
                pick(&|t| t.read_ms).0
            );
        }
    }
    Ok(())
}

/// GFLOP/s of `flop` floating-point operations done by `f`: the median of
/// `reps` calls after two warm-up calls.
fn gflops(flop: f64, reps: usize, f: &mut dyn FnMut()) -> f64 {
    let mut t = Vec::new();
    for i in 0..reps + 2 {
        let t0 = Instant::now();
        f();
        if i >= 2 {
            t.push(t0.elapsed().as_secs_f64());
        }
    }
    flop / median(t).0 / 1e9
}

/// `smg bench gemm`: GFLOP/s of one MDM training step's matrix products (3264 rows:
/// batch 32 × 102 tokens), bf16 (AMX tiles, AVX512-BF16) beside the packed f32 kernels.
pub fn gemm(reps: usize) -> anyhow::Result<()> {
    use smg_packed::amx::{self, PackedBf16};
    use smg_packed::{matmul, Kernel, PackedMatrix};
    let shapes = [
        (3264, 256, 768),
        (3264, 256, 1024),
        (3264, 1024, 256),
        (3264, 256, 256),
    ];
    println!(
        "| m × k × n | bf16 GFLOP/s per unit (median) | packed f32 GFLOP/s per kernel (median) |"
    );
    println!("|---|---|---|");
    let values = |len: usize, prime: usize| -> Vec<f32> {
        (0..len)
            .map(|i| ((i * prime) % 1000) as f32 / 1000.0 - 0.5)
            .collect()
    };
    for (m, k, n) in shapes {
        let (a, b) = (values(m * k, 7919), values(k * n, 104_729));
        let mut c = vec![0f32; m * n];
        let flop = 2.0 * (m * k * n) as f64;
        let time = |f: &mut dyn FnMut()| gflops(flop, reps, f);
        let mut bf16_cells = Vec::new();
        for unit in amx::units() {
            let packed = PackedBf16::from_rows(&b, k, n);
            let mut ok = true;
            let g = time(&mut || ok &= amx::matmul_bf16_on(unit, &a, m, &packed, &mut c).is_ok());
            bf16_cells.push(match ok {
                true => format!("{} {g:.0}", unit.name()),
                false => format!("{} failed", unit.name()),
            });
        }
        let amx_cell = match bf16_cells.is_empty() {
            true => "not available".to_string(),
            false => bf16_cells.join(", "),
        };
        let mut f32_cells = Vec::new();
        for kernel in Kernel::available() {
            let packed = PackedMatrix::from_rows(kernel, &b, k, n, None);
            let g = time(&mut || matmul(&a, k, m, &packed, &mut c, n));
            f32_cells.push(format!("{} {g:.0}", kernel.name()));
        }
        let f32_cells = f32_cells.join(", ");
        println!("| {m} × {k} × {n} | {amx_cell} | {f32_cells} |");
    }
    training_products(reps, &values);
    Ok(())
}

/// GFLOP/s of a dense layer's three training products on one half batch
/// (1632 rows, what each of the CPU trainer's two threads runs), on this
/// thread alone: `Y = X·W`, `dX = dY·Wᵀ` and `dW = Xᵀ·dY`, packing included.
fn training_products(reps: usize, values: &dyn Fn(usize, usize) -> Vec<f32>) {
    use smg_packed::train::products::{nn, nt, tn};
    use smg_packed::train::Precision;
    let rows = 1632;
    println!(
        "\n| d_in × d_out, {rows} rows, one thread | Y = X·W GFLOP/s | dX = dY·Wᵀ | dW = Xᵀ·dY |"
    );
    println!("|---|---|---|---|");
    for (d_in, d_out) in [(256, 768), (256, 1024), (1024, 256), (256, 256)] {
        let x = values(rows * d_in, 7919);
        let w = values(d_in * d_out, 104_729);
        let dy = values(rows * d_out, 15_485_863);
        let (mut y, mut dx, mut dw) = (
            vec![0f32; rows * d_out],
            vec![0f32; rows * d_in],
            vec![0f32; d_in * d_out],
        );
        let flop = 2.0 * (rows * d_in * d_out) as f64;
        let time = |f: &mut dyn FnMut()| gflops(flop, reps, f);
        let p = Precision::F32;
        // One thread, as inside the trainer's half batch (no nested split).
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build();
        let Ok(pool) = pool else {
            println!("| {d_in} × {d_out} | (no thread pool) | | |");
            continue;
        };
        let (g_nn, g_nt, g_tn) = pool.install(|| {
            (
                time(&mut || nn(p, &x, rows, d_in, &w, d_out, &mut y)),
                time(&mut || nt(p, &dy, rows, d_out, &w, d_in, &mut dx)),
                time(&mut || tn(p, &x, rows, d_in, &dy, d_out, &mut dw)),
            )
        });
        println!("| {d_in} × {d_out} | {g_nn:.0} | {g_nt:.0} | {g_tn:.0} |");
    }
}
