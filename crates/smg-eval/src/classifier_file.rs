//! The classifier's weight file: f16 safetensors with a `format` tag.

use crate::classifier::{init, SkillClassifier};
use burn::tensor::Device;
use safetensors::tensor::{Dtype, TensorView};
use std::collections::HashMap;

/// Errors reading a classifier file.
#[derive(Debug, thiserror::Error)]
pub enum ClassifierFileError {
    /// Not a safetensors file, or not a classifier's.
    #[error("classifier weights: {0}")]
    Format(String),
    /// Parameters do not fit the network.
    #[error("classifier weights: {0}")]
    Weights(#[from] smg_model::weights::WeightsError),
}

/// Serialises the classifier (f16) with free-form metadata.
pub fn save(
    model: &SkillClassifier,
    metadata: &[(&str, String)],
) -> Result<Vec<u8>, ClassifierFileError> {
    let params = smg_model::weights::parameters(model);
    let owned: Vec<(String, Vec<usize>, Vec<u8>)> = params
        .into_iter()
        .map(|(n, s, d)| {
            (
                n,
                s,
                d.iter()
                    .flat_map(|x| half::f16::from_f32(*x).to_le_bytes())
                    .collect(),
            )
        })
        .collect();
    let views: Vec<(String, TensorView)> = owned
        .iter()
        .map(|(n, s, b)| {
            Ok((
                n.clone(),
                TensorView::new(Dtype::F16, s.clone(), b)
                    .map_err(|e| ClassifierFileError::Format(e.to_string()))?,
            ))
        })
        .collect::<Result<_, ClassifierFileError>>()?;
    let mut meta: HashMap<String, String> = metadata
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    meta.insert("format".into(), "smg-classifier".into());
    safetensors::serialize(views, Some(meta))
        .map_err(|e| ClassifierFileError::Format(e.to_string()))
}

/// Loads a classifier file onto `device`.
pub fn load(bytes: &[u8], device: &Device) -> Result<SkillClassifier, ClassifierFileError> {
    let (_, header) = safetensors::SafeTensors::read_metadata(bytes)
        .map_err(|e| ClassifierFileError::Format(e.to_string()))?;
    if header
        .metadata()
        .as_ref()
        .and_then(|m| m.get("format"))
        .map(String::as_str)
        != Some("smg-classifier")
    {
        return Err(ClassifierFileError::Format(
            "not a skill-classifier file (format tag missing)".into(),
        ));
    }
    let st = safetensors::SafeTensors::deserialize(bytes)
        .map_err(|e| ClassifierFileError::Format(e.to_string()))?;
    let mut params = HashMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F16 {
            return Err(ClassifierFileError::Format(format!("{name}: expected f16")));
        }
        let data: Vec<f32> = view
            .data()
            .chunks_exact(2)
            .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
            .collect();
        params.insert(name, (view.shape().to_vec(), data));
    }
    Ok(smg_model::weights::assign(init(device), params, device)?)
}
