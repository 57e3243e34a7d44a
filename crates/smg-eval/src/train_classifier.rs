//! Training the skill classifier on the training split and measuring its
//! held-out accuracy; its weights are saved as f16 safetensors.

use crate::classifier::{batch, init, window_input, SkillClassifier, WINDOW};
use burn::module::Module;
use burn::nn::loss::CrossEntropyLossConfig;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Int, Tensor, TensorData};
use smg_core::{forward_kinematics, GroundFrame, Rng};
use smg_data::dataset::{Dataset, Split};

/// Labelled classifier inputs.
pub struct Windows {
    /// Inputs (72 × 60 each).
    pub inputs: Vec<Vec<f32>>,
    /// Skill indices.
    pub labels: Vec<usize>,
}

/// 60-frame windows of a split with `stride`.
pub fn windows(ds: &Dataset, split: Split, stride: usize) -> Windows {
    let mut w = Windows {
        inputs: Vec::new(),
        labels: Vec::new(),
    };
    for (c, clip) in ds.clips.iter().enumerate() {
        if ds.split[c] != split || clip.len() < WINDOW {
            continue;
        }
        let joints: Vec<_> = clip
            .frames
            .iter()
            .map(|f| forward_kinematics(&clip.skeleton, &f.pose).positions)
            .collect();
        for s in (0..=clip.len() - WINDOW).step_by(stride.max(1)) {
            let g =
                GroundFrame::from_root(clip.frames[s].pose.root, clip.frames[s].pose.rotations[0]);
            w.inputs.push(window_input(&joints[s..s + WINDOW], &g));
            w.labels.push(clip.skill.index());
        }
    }
    w
}

/// Accuracy of `model` on windows.
pub fn accuracy(model: &SkillClassifier, w: &Windows, device: &Device) -> f32 {
    let mut right = 0usize;
    for (chunk, labels) in w.inputs.chunks(128).zip(w.labels.chunks(128)) {
        let logits = model.forward(batch(chunk, device));
        let pred = logits
            .argmax(1)
            .into_data()
            .convert::<i64>()
            .try_to_vec::<i64>()
            .unwrap_or_default();
        right += pred
            .iter()
            .zip(labels)
            .filter(|(p, l)| **p as usize == **l)
            .count();
    }
    right as f32 / w.labels.len().max(1) as f32
}

/// Trains for `steps` batches of 64; returns the model and (train loss, held-out accuracy) per 50 steps.
pub fn train(
    ds: &Dataset,
    steps: usize,
    seed: u64,
    device: &Device,
) -> (SkillClassifier, Vec<(usize, f32, f32)>) {
    let ad = device.clone().autodiff();
    ad.seed(seed);
    let train = windows(ds, Split::Train, 10);
    let test = windows(ds, Split::Test, 15);
    let mut model = init(&ad);
    let mut optim = AdamWConfig::new().with_weight_decay(1e-4).init();
    let loss_fn = CrossEntropyLossConfig::new().init(&ad);
    let mut rng = Rng::new(seed);
    let mut log = Vec::new();
    let mut acc_loss = 0.0f32;
    for step in 0..steps {
        let idx: Vec<usize> = (0..64).map(|_| rng.below(train.inputs.len())).collect();
        let x: Vec<Vec<f32>> = idx.iter().map(|&i| train.inputs[i].clone()).collect();
        let y: Vec<i64> = idx.iter().map(|&i| train.labels[i] as i64).collect();
        let logits = model.forward(batch(&x, &ad));
        let target = Tensor::<1, Int>::from_data(TensorData::new(y, [64]), &ad);
        let loss = loss_fn.forward(logits, target);
        acc_loss += loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        let lr = 1e-3 * (0.5 * (1.0 + (std::f64::consts::PI * step as f64 / steps as f64).cos()));
        model = optim.step(lr, model, grads);
        if (step + 1) % 50 == 0 || step + 1 == steps {
            let a = accuracy(&model.valid(), &test, device);
            log.push((step + 1, acc_loss / 50.0, a));
            eprintln!(
                "classifier step {}: loss {:.3}, held-out accuracy {:.1} %",
                step + 1,
                acc_loss / 50.0,
                a * 100.0
            );
            acc_loss = 0.0;
        }
    }
    (model.valid(), log)
}
