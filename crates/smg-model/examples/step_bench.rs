use burn::tensor::Device;
use smg_model::batch::{make_batch, WindowIndex};
use smg_model::train::*;
use smg_model::*;
use smg_model::losses::*;
use smg_core::Rng;
use burn::optim::{AdamWConfig, GradientsParams};
use std::time::Instant;
fn main() {
    let ds = smg_data::dataset::Dataset::load(std::path::Path::new("data/synth.safetensors")).unwrap();
    let idx = WindowIndex::new(&ds, smg_data::dataset::Split::Train, 3);
    println!("train windows {}", idx.len());
    let bs: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(32);
    let dev = Device::flex();
    let ad = dev.clone().autodiff();
    let mut rng = Rng::new(1);
    let tcfg = TgmConfig::default();
    let mut tgm = tcfg.init(&ad);
    let mut opt = AdamWConfig::new().init();
    for i in 0..4 {
        let b = make_batch(&ds, &idx.sample(&mut rng, bs));
        let t0 = Instant::now();
        let (l, _) = tgm_batch_loss(&tgm, &b, &mut rng, &ad);
        let g = GradientsParams::from_grads(l.backward(), &tgm);
        tgm = opt.step(1e-4, tgm, g);
        println!("tgm step {i}: {:.3}s ({:.1} samples/s)", t0.elapsed().as_secs_f32(), bs as f32 / t0.elapsed().as_secs_f32());
    }
    let mcfg = MdmTrainConfig { model: MdmConfig::default(), optim: Schedule2 { steps: 1, batch_size: bs, lr: 5e-4, weight_decay: 0.0, warmup: 1, ema_decay: 0.999, epoch_steps: 1, eval_windows: 8, stride: 3, seed: 1, grad_clip: 1.0 }, loss: MdmLossWeights::official() };
    let mut mdm = mcfg.model.init(&ad);
    let sched = Schedule::cosine(8).unwrap();
    let norm = norm_tensors(&ds.norm.motion, 168, &ad);
    let skel = smg_core::Skeleton::reference();
    let mut opt = AdamWConfig::new().init();
    for i in 0..4 {
        let b = make_batch(&ds, &idx.sample(&mut rng, bs));
        let t0 = Instant::now();
        let (l, terms) = mdm_batch_loss(&mdm, &mcfg, &sched, &norm, &skel, &b, &mut rng, true, None, &ad);
        let g = GradientsParams::from_grads(l.backward(), &mdm);
        mdm = opt.step(5e-4, mdm, g);
        println!("mdm step {i}: {:.3}s ({:.1} samples/s) {:?}", t0.elapsed().as_secs_f32(), bs as f32 / t0.elapsed().as_secs_f32(), terms.into_iter().map(|(n, t)| (n, t.into_scalar::<f32>())).collect::<Vec<_>>());
    }
}
