//! Weight files: one safetensors file per model with every parameter (f16
//! by default), the model kind and configuration, and the normalisation
//! statistics it was trained with. Loading from a byte slice (for wasm)
//! validates the SHA-256 (when the manifest's is given), the container, the
//! model kind, and every parameter's presence and shape.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{DType, Device, Tensor, TensorData};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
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

struct Collect {
    path: Vec<String>,
    out: Vec<(String, TensorData)>,
}

impl ModuleVisitor for Collect {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.out.push((
            self.path.join("."),
            param.transform_for_save().val().into_data(),
        ));
    }
}

/// Every float parameter of a module by path, as f32 host data.
pub fn parameters<M: Module>(module: &M) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    let mut c = Collect {
        path: Vec::new(),
        out: Vec::new(),
    };
    module.visit(&mut c);
    c.out
        .into_iter()
        .map(|(p, d)| {
            let shape = d.shape().to_vec();
            let data = d.convert::<f32>().try_to_vec::<f32>().unwrap_or_default();
            (p, shape, data)
        })
        .collect()
}

struct Assign<'a> {
    path: Vec<String>,
    tensors: HashMap<String, (Vec<usize>, Vec<f32>)>,
    device: &'a Device,
    error: Option<WeightsError>,
}

impl ModuleMapper for Assign<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let name = self.path.join(".");
        let expected = param.lazy_shape().to_vec();
        match self.tensors.remove(&name) {
            None => {
                self.error.get_or_insert(WeightsError::Missing(name));
                param
            }
            Some((shape, _)) if shape != expected => {
                self.error.get_or_insert(WeightsError::Shape {
                    name,
                    got: shape,
                    expected,
                });
                param
            }
            Some((shape, data)) => {
                let t =
                    Tensor::<D>::from_data(TensorData::new(data, shape), (self.device, DType::F32));
                let id = param.id;
                param.transform_for_load(t, id)
            }
        }
    }
}

/// Overwrites a module's parameters with named host tensors, checking that
/// every parameter is present with the right shape and nothing is left over.
pub fn assign<M: Module>(
    module: M,
    tensors: HashMap<String, (Vec<usize>, Vec<f32>)>,
    device: &Device,
) -> Result<M, WeightsError> {
    let mut a = Assign {
        path: Vec::new(),
        tensors,
        device,
        error: None,
    };
    let m = module.map(&mut a);
    if let Some(e) = a.error {
        return Err(e);
    }
    if let Some(first) = a.tensors.keys().min().cloned() {
        return Err(WeightsError::Unused(a.tensors.len(), first));
    }
    Ok(m)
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

fn f16_bytes(v: &[f32]) -> Vec<u8> {
    v.iter()
        .flat_map(|x| half::f16::from_f32(*x).to_le_bytes())
        .collect()
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Serialises a module with its metadata.
pub fn save<M: Module, C: Serialize>(
    module: &M,
    kind: ModelKind,
    meta: &WeightsMeta<C>,
    precision: Precision,
) -> Result<Vec<u8>, WeightsError> {
    let params = parameters(module);
    let mut owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = params
        .into_iter()
        .map(|(p, shape, data)| match precision {
            Precision::F16 => (format!("param.{p}"), Dtype::F16, shape, f16_bytes(&data)),
            Precision::F32 => (format!("param.{p}"), Dtype::F32, shape, f32_bytes(&data)),
        })
        .collect();
    for (name, s) in [
        ("norm.motion", &meta.motion_norm),
        ("norm.traj", &meta.traj_norm),
    ] {
        owned.push((
            format!("{name}.mean"),
            Dtype::F32,
            vec![s.mean.len()],
            f32_bytes(&s.mean),
        ));
        owned.push((
            format!("{name}.std"),
            Dtype::F32,
            vec![s.std.len()],
            f32_bytes(&s.std),
        ));
    }
    let views: Vec<(String, TensorView)> = owned
        .iter()
        .map(|(n, d, s, b)| {
            TensorView::new(*d, s.clone(), b)
                .map(|v| (n.clone(), v))
                .map_err(|e| WeightsError::Container(e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    let mut info = HashMap::new();
    info.insert("format".to_string(), "smg-weights".to_string());
    info.insert("model".to_string(), kind.name().to_string());
    info.insert(
        "config".to_string(),
        serde_json::to_string(&meta.config).map_err(|e| WeightsError::Config(e.to_string()))?,
    );
    info.insert("provenance".to_string(), meta.provenance.clone());
    safetensors::serialize(views, Some(info)).map_err(|e| WeightsError::Container(e.to_string()))
}

/// A parsed weights file: metadata and named parameters (f32 on the host).
pub struct Parsed<C> {
    /// Metadata.
    pub meta: WeightsMeta<C>,
    /// Parameters by path.
    pub params: HashMap<String, (Vec<usize>, Vec<f32>)>,
}

/// Parses and validates a weights file of `kind`; with `expected_sha` the
/// bytes must hash to it first.
pub fn parse<C: DeserializeOwned>(
    bytes: &[u8],
    kind: ModelKind,
    expected_sha: Option<&str>,
) -> Result<Parsed<C>, WeightsError> {
    if let Some(expected) = expected_sha {
        let actual = sha256_hex(bytes);
        if !actual.eq_ignore_ascii_case(expected.trim()) {
            return Err(WeightsError::Sha {
                expected: expected.to_string(),
                actual,
            });
        }
    }
    let st = SafeTensors::deserialize(bytes).map_err(|e| WeightsError::Container(e.to_string()))?;
    let (_, header) =
        SafeTensors::read_metadata(bytes).map_err(|e| WeightsError::Container(e.to_string()))?;
    let info = header.metadata().clone().unwrap_or_default();
    if info.get("format").map(String::as_str) != Some("smg-weights") {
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
    let mut params = HashMap::new();
    let mut norm: HashMap<String, Vec<f32>> = HashMap::new();
    for (name, t) in st.tensors() {
        let data: Vec<f32> = match t.dtype() {
            Dtype::F16 => t
                .data()
                .chunks_exact(2)
                .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect(),
            Dtype::F32 => t
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
            other => {
                return Err(WeightsError::Container(format!(
                    "tensor `{name}` has unsupported dtype {other:?}"
                )))
            }
        };
        if data.iter().any(|x| !x.is_finite()) {
            return Err(WeightsError::Container(format!(
                "tensor `{name}` holds NaN or infinite values"
            )));
        }
        if let Some(p) = name.strip_prefix("param.") {
            params.insert(p.to_string(), (t.shape().to_vec(), data));
        } else {
            norm.insert(name, data);
        }
    }
    let mut stats = |prefix: &str, dim: usize| -> Result<NormStats, WeightsError> {
        let mean = norm
            .remove(&format!("{prefix}.mean"))
            .ok_or_else(|| WeightsError::Norm(format!("{prefix}.mean missing")))?;
        let std = norm
            .remove(&format!("{prefix}.std"))
            .ok_or_else(|| WeightsError::Norm(format!("{prefix}.std missing")))?;
        if mean.len() != dim || std.len() != dim || std.iter().any(|s| *s <= 0.0) {
            return Err(WeightsError::Norm(format!(
                "{prefix} must hold {dim} means and positive deviations"
            )));
        }
        Ok(NormStats { mean, std })
    };
    let motion_norm = stats("norm.motion", smg_core::frame::FRAME_DIM)?;
    let traj_norm = stats("norm.traj", smg_core::trajectory::TRAJ_DIM)?;
    Ok(Parsed {
        meta: WeightsMeta {
            config,
            motion_norm,
            traj_norm,
            provenance: info.get("provenance").cloned().unwrap_or_default(),
        },
        params,
    })
}

/// Loads a trajectory model from weight bytes.
pub fn load_tgm(
    bytes: &[u8],
    expected_sha: Option<&str>,
    device: &Device,
) -> Result<(crate::Tgm, WeightsMeta<crate::TgmConfig>), WeightsError> {
    let kind = ModelKind::Tgm;
    load(
        bytes,
        kind,
        expected_sha,
        device,
        crate::TgmConfig::shape_error,
        crate::TgmConfig::init,
    )
}

/// Loads a motion diffusion model from weight bytes.
pub fn load_mdm(
    bytes: &[u8],
    expected_sha: Option<&str>,
    device: &Device,
) -> Result<(crate::Mdm, WeightsMeta<crate::MdmConfig>), WeightsError> {
    let kind = ModelKind::Mdm;
    load(
        bytes,
        kind,
        expected_sha,
        device,
        crate::MdmConfig::shape_error,
        crate::MdmConfig::init,
    )
}

/// Parses a file of `kind`, checks its configuration and fills a fresh model.
fn load<C: DeserializeOwned, M: Module>(
    bytes: &[u8],
    kind: ModelKind,
    expected_sha: Option<&str>,
    device: &Device,
    shape_error: fn(&C) -> Option<String>,
    init: fn(&C, &Device) -> M,
) -> Result<(M, WeightsMeta<C>), WeightsError> {
    let p: Parsed<C> = parse(bytes, kind, expected_sha)?;
    if let Some(e) = shape_error(&p.meta.config) {
        return Err(WeightsError::Config(e));
    }
    let model = assign(init(&p.meta.config, device), p.params, device)?;
    Ok((model, p.meta))
}
