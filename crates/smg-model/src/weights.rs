//! Weight files: one safetensors file per model with its parameters (f16 by
//! default), kind, configuration and normalisation. burn-store writes and applies
//! the tensors; this module checks the SHA-256, the kind, finite values and the
//! normalisation. Loading works from bytes, as the browser needs.

use burn::module::{Module, ModuleDisplay, Param};
use burn::store::burn_pack::Tensor as PackTensor;
use burn::store::{
    bridge, ApplyError, ApplyResult, FloatCastAdapter, ModuleAdapter, ModuleContext,
    ModuleSnapshot, ModuleStore, SafetensorsStore, SafetensorsStoreError,
};
use burn::tensor::{DType, Device, Tensor, TensorData};
use safetensors::tensor::SafeTensors;
use serde::{de::DeserializeOwned, Serialize};
use sha2::{Digest, Sha256};
use smg_core::NormStats;
use std::collections::HashMap;

/// Which network a file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// The trajectory generation model.
    Tgm,
    /// The motion diffusion model.
    Mdm,
}

impl ModelKind {
    /// The name written in the file.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Tgm => "tgm",
            ModelKind::Mdm => "mdm",
        }
    }
}

/// Storage precision of the parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// Half precision (the shipped weights).
    F16,
    /// Single precision (checkpoints).
    F32,
}

/// Why a weights file could not be loaded.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WeightsError {
    /// The bytes do not hash to the manifest's SHA-256.
    #[error("weights SHA-256 mismatch: the manifest says {expected}, the file is {actual} (a truncated or replaced download?)")]
    Sha {
        /// From the manifest.
        expected: String,
        /// Of the bytes.
        actual: String,
    },
    /// Not a complete safetensors file.
    #[error("not a valid weights file (truncated or corrupt): {0}")]
    Container(String),
    /// A file of a different model.
    #[error("this is a {found} weights file, expected {expected}")]
    WrongModel {
        /// Expected kind.
        expected: &'static str,
        /// Kind in the file.
        found: String,
    },
    /// The configuration does not parse.
    #[error("the weights' configuration does not parse: {0}")]
    Config(String),
    /// A parameter has the wrong shape.
    #[error("parameter `{name}` has shape {got:?}, the model needs {expected:?}")]
    Shape {
        /// Parameter path.
        name: String,
        /// Shape in the file.
        got: Vec<usize>,
        /// Shape the model needs.
        expected: Vec<usize>,
    },
    /// A parameter is missing from the file.
    #[error("parameter `{0}` is missing from the file")]
    Missing(String),
    /// The file holds parameters the model does not have.
    #[error("the file holds {0} parameters the model does not have (first: `{1}`)")]
    Unused(usize, String),
    /// Normalisation statistics are missing or malformed.
    #[error("normalisation statistics: {0}")]
    Norm(String),
}

/// The SHA-256 of bytes, in lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Every float parameter of a module by path, as f32 host data.
pub fn parameters<M: Module>(module: &M) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    module
        .collect(None, None, false)
        .into_iter()
        .map(|t| {
            let name = t.name.clone();
            let Ok(data) = bridge::into_data(t).map(|d| d.convert::<f32>()) else {
                return (name, Vec::new(), Vec::new());
            };
            let shape = data.shape().to_vec();
            (name, shape, data.try_into_vec::<f32>().unwrap_or_default())
        })
        .collect()
}

/// Overwrites a module's parameters with named host tensors, checking that each is
/// there with its shape and nothing is left over (on the parameters' devices).
pub fn assign<M: Module>(
    mut module: M,
    tensors: HashMap<String, (Vec<usize>, Vec<f32>)>,
    _device: &Device,
) -> Result<M, WeightsError> {
    let tensors = tensors
        .into_iter()
        .map(|(name, (shape, data))| bridge::from_data(TensorData::new(data, shape), name, None))
        .collect();
    checked(module.apply(tensors, None, None, false), "")?;
    Ok(module)
}

/// The first problem an application reports; tensors under `extra` may be left over.
fn checked(result: ApplyResult, extra: &str) -> Result<(), WeightsError> {
    if let Some(e) = result.errors.into_iter().next() {
        return Err(match e {
            ApplyError::ShapeMismatch {
                path,
                expected,
                found,
            } => WeightsError::Shape {
                name: path,
                got: found.to_vec(),
                expected: expected.to_vec(),
            },
            other => WeightsError::Container(other.to_string()),
        });
    }
    if let Some((path, _)) = result.missing.into_iter().min() {
        return Err(WeightsError::Missing(path));
    }
    let unused = result
        .unused
        .iter()
        .filter(|p| extra.is_empty() || !p.starts_with(extra));
    match unused.clone().min() {
        Some(first) => Err(WeightsError::Unused(unused.count(), first.clone())),
        None => Ok(()),
    }
}

/// What a weights file holds besides the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightsMeta<C> {
    /// The model configuration.
    pub config: C,
    /// Normalisation of the model's inputs and outputs (motion frames: 174; trajectories: 8).
    pub motion_norm: NormStats,
    /// Trajectory normalisation.
    pub traj_norm: NormStats,
    /// Free-form provenance (training command, steps).
    pub provenance: String,
}

/// The file's layout: `param.*` (at the chosen precision) and
/// `norm.{motion,traj}.{mean,std}` (f32).
#[derive(Module, Debug)]
struct Stored<M> {
    param: M,
    norm: Option<StoredNorms>,
}

#[derive(Module, Debug)]
struct StoredNorms {
    motion: StoredStats,
    traj: StoredStats,
}

#[derive(Module, Debug)]
struct StoredStats {
    mean: Param<Tensor<1>>,
    std: Param<Tensor<1>>,
}

impl StoredStats {
    fn new(s: &NormStats, device: &Device) -> Self {
        let param = |v: &[f32]| Param::from_data(TensorData::new(v.to_vec(), [v.len()]), device);
        StoredStats {
            mean: param(&s.mean),
            std: param(&s.std),
        }
    }
}

/// Casts the model's parameters (not the normalisation) to the file's precision.
#[derive(Clone)]
struct ParamsTo(DType);

impl ModuleAdapter for ParamsTo {
    fn adapt(&self, tensor: PackTensor, ctx: ModuleContext<'_>) -> PackTensor {
        match tensor.name.starts_with("param.") {
            true => FloatCastAdapter::to(self.0).adapt(tensor, ctx),
            false => tensor,
        }
    }
    fn clone_box(&self) -> Box<dyn ModuleAdapter> {
        Box::new(self.clone())
    }
}

/// Serialises a module with its metadata.
pub fn save<M: Module + ModuleDisplay, C: Serialize>(
    module: &M,
    kind: ModelKind,
    meta: &WeightsMeta<C>,
    precision: Precision,
) -> Result<Vec<u8>, WeightsError> {
    let device = module.devices().into_iter().next().unwrap_or_default();
    let stored = Stored {
        param: module.clone(),
        norm: Some(StoredNorms {
            motion: StoredStats::new(&meta.motion_norm, &device),
            traj: StoredStats::new(&meta.traj_norm, &device),
        }),
    };
    let config =
        serde_json::to_string(&meta.config).map_err(|e| WeightsError::Config(e.to_string()))?;
    let dtype = match precision {
        Precision::F16 => DType::F16,
        Precision::F32 => DType::F32,
    };
    let mut store = SafetensorsStore::from_bytes(None)
        .metadata("format", FORMAT)
        .metadata("model", kind.name())
        .metadata("config", config)
        .metadata("provenance", meta.provenance.clone())
        .with_to_adapter(ParamsTo(dtype));
    let container = |e: SafetensorsStoreError| WeightsError::Container(e.to_string());
    stored.save_into(&mut store).map_err(container)?;
    store.get_bytes().map_err(container)
}

/// The `format` metadata of a weights file.
const FORMAT: &str = "smg-weights";

/// A weights file's metadata and store, checked (SHA-256 when given, container,
/// kind, finite values).
pub fn read<C: DeserializeOwned>(
    bytes: &[u8],
    kind: ModelKind,
    expected_sha: Option<&str>,
) -> Result<(WeightsMeta<C>, SafetensorsStore), WeightsError> {
    if let Some(expected) = expected_sha {
        let actual = sha256_hex(bytes);
        if !actual.eq_ignore_ascii_case(expected.trim()) {
            return Err(WeightsError::Sha {
                expected: expected.to_string(),
                actual,
            });
        }
    }
    let container = |e: &dyn std::fmt::Display| WeightsError::Container(e.to_string());
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| container(&e))?;
    let info = header.metadata().clone().unwrap_or_default();
    if info.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(WeightsError::Container(
            "metadata `format` is not `smg-weights` (a dataset file?)".into(),
        ));
    }
    let found = info.get("model").cloned().unwrap_or_default();
    if found != kind.name() {
        return Err(WeightsError::WrongModel {
            expected: kind.name(),
            found,
        });
    }
    let config: C = serde_json::from_str(info.get("config").map(String::as_str).unwrap_or(""))
        .map_err(|e| WeightsError::Config(e.to_string()))?;
    let mut store = SafetensorsStore::from_bytes(Some(bytes.to_vec()))
        .validate(false)
        .allow_partial(true)
        .with_from_adapter(FloatCastAdapter::to(DType::F32));
    let mut norm: HashMap<String, Vec<f32>> = HashMap::new();
    for (name, t) in store.get_all_tensors().map_err(|e| container(&e))? {
        let data = bridge::to_data(t).map_err(|e| container(&e))?;
        let converted = data.convert::<f32>().try_into_vec::<f32>();
        let values = converted.map_err(|e| container(&format!("{e:?}")))?;
        if values.iter().any(|x| !x.is_finite()) {
            return Err(container(&format!(
                "tensor `{name}` holds NaN or infinite values"
            )));
        }
        if name.starts_with("norm.") {
            norm.insert(name.clone(), values);
        }
    }
    let mut stats = |prefix: &str, dim: usize| -> Result<NormStats, WeightsError> {
        let mut take = |what: &str| {
            norm.remove(&format!("{prefix}.{what}"))
                .ok_or_else(|| WeightsError::Norm(format!("{prefix}.{what} missing")))
        };
        let (mean, std) = (take("mean")?, take("std")?);
        if mean.len() != dim || std.len() != dim || std.iter().any(|s| *s <= 0.0) {
            return Err(WeightsError::Norm(format!(
                "{prefix} must hold {dim} means and positive deviations"
            )));
        }
        Ok(NormStats { mean, std })
    };
    let meta = WeightsMeta {
        motion_norm: stats("norm.motion", smg_core::frame::FRAME_DIM)?,
        traj_norm: stats("norm.traj", smg_core::trajectory::TRAJ_DIM)?,
        config,
        provenance: info.get("provenance").cloned().unwrap_or_default(),
    };
    Ok((meta, store))
}

/// Fills `module`'s parameters (as f32) from a store made by [`read`], checked as [`assign`].
pub fn load_parameters<M: Module + ModuleDisplay>(
    module: M,
    store: &mut SafetensorsStore,
) -> Result<M, WeightsError> {
    let mut stored = Stored {
        param: module,
        norm: None,
    };
    let result = stored
        .load_from(store)
        .map_err(|e| WeightsError::Container(e.to_string()))?;
    checked(result, "norm.")?;
    Ok(stored.param)
}

/// A model configuration that builds its network from a weights file.
pub trait StoredConfig: DeserializeOwned {
    /// The network it builds.
    type Model: Module + ModuleDisplay;
    /// The kind its files are written with.
    const KIND: ModelKind;
    /// Why these sizes cannot be built, if they cannot.
    fn shape_error(&self) -> Option<String>;
    /// A fresh network of these sizes.
    fn build(&self, device: &Device) -> Self::Model;
}

/// Loads a model from weight bytes: `load::<TgmConfig>` for the trajectory
/// model, `load::<MdmConfig>` for the motion model. Checks the file as
/// [`read`] does and its sizes before building the network.
pub fn load<C: StoredConfig>(
    bytes: &[u8],
    expected_sha: Option<&str>,
    device: &Device,
) -> Result<(C::Model, WeightsMeta<C>), WeightsError> {
    let (meta, mut store) = read::<C>(bytes, C::KIND, expected_sha)?;
    if let Some(e) = meta.config.shape_error() {
        return Err(WeightsError::Config(e));
    }
    let model = load_parameters(meta.config.build(device), &mut store)?;
    Ok((model, meta))
}
