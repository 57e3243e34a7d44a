//! Conversion of the burn models into the packed CPU engine of `smg-packed`
//! (same weights, same token layout; the engine is what the CPU paths of
//! the planner run).

use crate::{Mdm, Tgm};
use burn::nn::transformer::TransformerEncoder;
use burn::nn::{LayerNorm, Linear, PositionalEncoding};
use burn::tensor::Tensor;
use smg_core::{FUTURE_FRAMES, PAST_FRAMES};
use smg_packed::{
    EncoderLayerWeights, EncoderWeights, Kernel, LinearWeights, MdmWeights, NormWeights,
    PackedError, PackedMdm, PackedTgm, TgmWeights,
};

fn values<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, PackedError> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .map_err(|e| PackedError::Shape(format!("reading a parameter: {e:?}")))
}

fn linear(l: &Linear) -> Result<LinearWeights, PackedError> {
    let w = l.weight.val();
    let [d_in, d_out] = w.dims();
    Ok(LinearWeights {
        d_in,
        d_out,
        weight: values(w)?,
        bias: l.bias.as_ref().map(|b| values(b.val())).transpose()?,
    })
}

fn norm(n: &LayerNorm) -> Result<NormWeights, PackedError> {
    let gamma = values(n.gamma.val())?;
    let beta = match &n.beta {
        Some(b) => values(b.val())?,
        None => vec![0.0; gamma.len()],
    };
    Ok(NormWeights { gamma, beta })
}

fn positions(p: &PositionalEncoding, tokens: usize) -> Result<Vec<f32>, PackedError> {
    let [_, max, d] = p.sinusoids.dims();
    if max < tokens {
        return Err(PackedError::Shape(format!(
            "positional encoding holds {max} tokens, {tokens} needed"
        )));
    }
    values(p.sinusoids.clone().slice([0..1, 0..tokens, 0..d]))
}

fn encoder(e: &TransformerEncoder) -> Result<EncoderWeights, PackedError> {
    let mut layers = Vec::with_capacity(e.layers.len());
    for l in &e.layers {
        if l.norm_first {
            return Err(PackedError::Shape(
                "the engine runs post-norm encoders only".into(),
            ));
        }
        layers.push(EncoderLayerWeights {
            query: linear(&l.mha.query)?,
            key: linear(&l.mha.key)?,
            value: linear(&l.mha.value)?,
            output: linear(&l.mha.output)?,
            ff_inner: linear(&l.pwff.linear_inner)?,
            ff_outer: linear(&l.pwff.linear_outer)?,
            norm_1: norm(&l.norm_1)?,
            norm_2: norm(&l.norm_2)?,
        });
    }
    let heads = e.layers.first().map_or(1, |l| l.mha.n_heads);
    Ok(EncoderWeights {
        d_model: e.d_model,
        d_ff: e.d_ff,
        heads,
        eps: 1e-5,
        layers,
    })
}

impl Tgm {
    /// The weights in the engine's plain layout.
    pub fn packed_weights(&self) -> Result<TgmWeights, PackedError> {
        Ok(TgmWeights {
            skill: linear(&self.skill)?,
            past: linear(&self.past)?,
            goal: linear(&self.goal)?,
            noise: linear(&self.noise)?,
            out: linear(&self.out)?,
            positions: positions(&self.position, Tgm::TOKENS)?,
            encoder: encoder(&self.encoder)?,
            past_frames: PAST_FRAMES,
            future_frames: FUTURE_FRAMES,
        })
    }

    /// The model packed for the engine's `kernel`.
    pub fn to_packed(&self, kernel: Kernel) -> Result<PackedTgm, PackedError> {
        PackedTgm::new(kernel, &self.packed_weights()?)
    }
}

impl Mdm {
    /// The weights in the engine's plain layout.
    pub fn packed_weights(&self) -> Result<MdmWeights, PackedError> {
        Ok(MdmWeights {
            time_in: linear(&self.time_in)?,
            time_out: linear(&self.time_out)?,
            skill: linear(&self.skill)?,
            trajectory: linear(&self.trajectory)?,
            past: linear(&self.past)?,
            noisy: linear(&self.noisy)?,
            out: linear(&self.out)?,
            positions: positions(&self.position, Mdm::TOKENS)?,
            encoder: encoder(&self.encoder)?,
            past_frames: PAST_FRAMES,
            future_frames: FUTURE_FRAMES,
        })
    }

    /// The model packed for the engine's `kernel`.
    pub fn to_packed(&self, kernel: Kernel) -> Result<PackedMdm, PackedError> {
        PackedMdm::new(kernel, &self.packed_weights()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tokens::{one_hot, sinusoid, tensor2, tensor3};
    use crate::weights::load;
    use crate::{MdmCondition, MdmConfig, TgmConfig, TgmInput};
    use burn::tensor::Device;
    use smg_core::frame::NET_FRAME_DIM;
    use smg_core::trajectory::TRAJ_DIM;
    use smg_core::Rng;

    fn weights(name: &str) -> Vec<u8> {
        std::fs::read(format!(
            "{}/../../weights/{name}.safetensors",
            env!("CARGO_MANIFEST_DIR")
        ))
        .expect("committed weights")
    }

    fn noise(rng: &mut Rng, n: usize) -> Vec<f32> {
        (0..n).map(|_| rng.normal()).collect()
    }

    fn max_diff(a: &[f32], b: &[f32]) -> f32 {
        assert_eq!(a.len(), b.len());
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn packed_tgm_matches_burn_on_the_committed_weights() {
        let dev = Device::flex();
        let (tgm, _) = load::<TgmConfig>(&weights("tgm"), None, &dev).unwrap();
        let mut rng = Rng::new(11);
        let (skill, past, goal, z) = (
            one_hot(&[2], 6),
            noise(&mut rng, PAST_FRAMES * TRAJ_DIM),
            noise(&mut rng, TRAJ_DIM),
            noise(&mut rng, FUTURE_FRAMES * TRAJ_DIM),
        );
        let want = values(tgm.forward(TgmInput {
            skill: tensor2(skill.clone(), 1, 6, &dev),
            past: tensor3(past.clone(), 1, PAST_FRAMES, TRAJ_DIM, &dev),
            goal: tensor2(goal.clone(), 1, TRAJ_DIM, &dev),
            noise: tensor3(z.clone(), 1, FUTURE_FRAMES, TRAJ_DIM, &dev),
        }))
        .unwrap();
        for kernel in Kernel::available() {
            let got = tgm
                .to_packed(kernel)
                .unwrap()
                .forward(&skill, &past, &goal, &z)
                .unwrap();
            let diff = max_diff(&got, &want);
            assert!(diff < 1e-4, "{kernel:?}: TGM differs from burn by {diff}");
        }
    }

    #[test]
    fn packed_mdm_matches_burn_on_the_committed_weights() {
        let dev = Device::flex();
        let (mdm, _) = load::<MdmConfig>(&weights("mdm"), None, &dev).unwrap();
        let mut rng = Rng::new(12);
        let (skill, traj, past, x) = (
            one_hot(&[0], 6),
            noise(&mut rng, FUTURE_FRAMES * TRAJ_DIM),
            noise(&mut rng, PAST_FRAMES * NET_FRAME_DIM),
            noise(&mut rng, FUTURE_FRAMES * NET_FRAME_DIM),
        );
        let cond = MdmCondition {
            skill: tensor2(skill.clone(), 1, 6, &dev),
            trajectory: tensor3(traj.clone(), 1, FUTURE_FRAMES, TRAJ_DIM, &dev),
            past: tensor3(past.clone(), 1, PAST_FRAMES, NET_FRAME_DIM, &dev),
        };
        for t in [0usize, 5] {
            let want = values(mdm.forward(
                tensor3(x.clone(), 1, FUTURE_FRAMES, NET_FRAME_DIM, &dev),
                mdm.time_features(&[t], &dev),
                &cond,
            ))
            .unwrap();
            for kernel in Kernel::available() {
                let packed = mdm.to_packed(kernel).unwrap();
                let prepared = packed.prepare(&skill, &traj, &past).unwrap();
                let got = packed
                    .forward(&x, &sinusoid(t as f32, 256), &prepared)
                    .unwrap();
                let diff = max_diff(&got, &want);
                assert!(
                    diff < 1e-4,
                    "{kernel:?}, t = {t}: MDM differs from burn by {diff}"
                );
            }
        }
    }

    #[test]
    fn wrong_input_lengths_are_errors_not_panics() {
        let dev = Device::flex();
        let (mdm, _) = load::<MdmConfig>(&weights("mdm"), None, &dev).unwrap();
        let packed = mdm.to_packed(Kernel::detect()).unwrap();
        assert!(matches!(
            packed.prepare(&[1.0; 5], &[0.0; 360], &[0.0; 1680]),
            Err(PackedError::Input(_))
        ));
        let prepared = packed
            .prepare(&one_hot(&[1], 6), &[0.0; 360], &[0.0; 1680])
            .unwrap();
        assert!(matches!(
            packed.forward(&[0.0; 10], &[0.0; 256], &prepared),
            Err(PackedError::Input(_))
        ));
    }
}
