//! Reading `torch.save` files (the zip format of PyTorch ≥ 1.6): the pickled
//! object in `*/data.pkl` and tensor storages in `*/data/<key>`. Tensors and
//! NumPy arrays come out as [`Array`]s of f64; other values stay [`Value`]s.

use super::pickle::{unpickle, PickleError, Value};
use std::io::Read;

/// A dense array in row-major order.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    /// Shape.
    pub shape: Vec<usize>,
    /// Elements.
    pub data: Vec<f64>,
}

/// Errors reading a torch file.
#[derive(Debug, thiserror::Error)]
pub enum TorchError {
    /// Not a zip archive (legacy, pre-1.6 `torch.save` files are not supported).
    #[error(
        "not a PyTorch zip archive ({0}); re-save it with torch ≥ 1.6 (`torch.save(obj, path)`)"
    )]
    Zip(String),
    /// No `data.pkl` inside.
    #[error("the archive has no */data.pkl entry")]
    NoPickle,
    /// The pickle is malformed or uses unsupported features.
    #[error("pickle: {0}")]
    Pickle(#[from] PickleError),
    /// A storage the pickle names is missing or short.
    #[error("tensor storage `{0}` is missing or shorter than its tensor needs")]
    Storage(String),
    /// A tensor of an unsupported element type.
    #[error("unsupported tensor element type {0}")]
    Dtype(String),
    /// A tensor description that does not parse.
    #[error("malformed tensor: {0}")]
    Tensor(String),
}

/// The pickle (`data.pkl`) of a torch zip archive, unparsed.
pub fn pickle_bytes(bytes: &[u8]) -> Result<Vec<u8>, TorchError> {
    read_archive(bytes)?.0.ok_or(TorchError::NoPickle)
}

/// The archive's pickle (if any) and its storages by name.
#[allow(clippy::type_complexity)]
fn read_archive(
    bytes: &[u8],
) -> Result<(Option<Vec<u8>>, std::collections::HashMap<String, Vec<u8>>), TorchError> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| TorchError::Zip(e.to_string()))?;
    let mut pickle = None;
    let mut storages = std::collections::HashMap::new();
    for i in 0..zip.len() {
        let mut f = zip
            .by_index(i)
            .map_err(|e| TorchError::Zip(e.to_string()))?;
        let name = f
            .name()
            .map_err(|e| TorchError::Zip(e.to_string()))?
            .to_string();
        let mut buf = Vec::new();
        f.read_to_end(&mut buf)
            .map_err(|e| TorchError::Zip(e.to_string()))?;
        if name.ends_with("/data.pkl") || name == "data.pkl" {
            pickle = Some(buf);
        } else if let Some(pos) = name.find("/data/") {
            storages.insert(name[pos + 6..].to_string(), buf);
        }
    }
    Ok((pickle, storages))
}

/// A torch file: its top-level object and its storages.
pub struct TorchFile {
    /// The unpickled object.
    pub root: Value,
    storages: std::collections::HashMap<String, Vec<u8>>,
}

impl TorchFile {
    /// Opens a torch zip archive from bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, TorchError> {
        let (pickle, storages) = read_archive(bytes)?;
        let root = unpickle(&pickle.ok_or(TorchError::NoPickle)?)?;
        Ok(TorchFile { root, storages })
    }

    /// Converts a value to an array if it is a tensor or a NumPy array.
    pub fn array(&self, v: &Value) -> Result<Option<Array>, TorchError> {
        let Value::Object {
            callable,
            args,
            state,
        } = v
        else {
            return Ok(None);
        };
        let Value::Global(m, n) = callable.as_ref() else {
            return Ok(None);
        };
        if m == "torch._utils" && n == "_rebuild_tensor_v2" {
            return self.tensor(args).map(Some);
        }
        if (m == "numpy.core.multiarray" || m == "numpy._core.multiarray") && n == "_reconstruct" {
            return numpy_array(state.as_deref()).map(Some);
        }
        Ok(None)
    }

    fn tensor(&self, args: &Value) -> Result<Array, TorchError> {
        let bad = |m: &str| TorchError::Tensor(m.to_string());
        let a = args
            .items()
            .ok_or_else(|| bad("arguments are not a tuple"))?;
        let Some(Value::Persistent(pid)) = a.first() else {
            return Err(bad("no storage"));
        };
        let p = pid
            .items()
            .ok_or_else(|| bad("storage id is not a tuple"))?;
        let dtype = match p.get(1) {
            Some(Value::Global(_, name)) => name.clone(),
            _ => return Err(bad("storage type missing")),
        };
        let key = match p.get(2) {
            Some(Value::Str(k)) => k.clone(),
            _ => return Err(bad("storage key missing")),
        };
        let offset = a
            .get(1)
            .and_then(|v| v.as_int())
            .ok_or_else(|| bad("offset"))? as usize;
        let size: Vec<usize> = a
            .get(2)
            .and_then(|v| v.items())
            .ok_or_else(|| bad("size"))?
            .iter()
            .map(|v| v.as_int().unwrap_or(0).max(0) as usize)
            .collect();
        let stride: Vec<usize> = a
            .get(3)
            .and_then(|v| v.items())
            .ok_or_else(|| bad("stride"))?
            .iter()
            .map(|v| v.as_int().unwrap_or(0).max(0) as usize)
            .collect();
        let raw = self
            .storages
            .get(&key)
            .ok_or_else(|| TorchError::Storage(key.clone()))?;
        let (width, read): (usize, fn(&[u8]) -> f64) = match dtype.as_str() {
            "FloatStorage" => (4, |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            "DoubleStorage" => (8, |b| {
                f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
            }),
            "HalfStorage" => (2, |b| half_to_f32(u16::from_le_bytes([b[0], b[1]])) as f64),
            "LongStorage" => (8, |b| {
                i64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f64
            }),
            "IntStorage" => (4, |b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            "ByteStorage" => (1, |b| b[0] as f64),
            "BoolStorage" => (1, |b| (b[0] != 0) as u8 as f64),
            other => return Err(TorchError::Dtype(other.to_string())),
        };
        let count: usize = size.iter().product();
        let mut data = Vec::with_capacity(count);
        let mut idx = vec![0usize; size.len()];
        for _ in 0..count {
            let e = offset + idx.iter().zip(&stride).map(|(i, s)| i * s).sum::<usize>();
            let b = raw
                .get(e * width..(e + 1) * width)
                .ok_or_else(|| TorchError::Storage(key.clone()))?;
            data.push(read(b));
            for d in (0..idx.len()).rev() {
                idx[d] += 1;
                if idx[d] < size[d] {
                    break;
                }
                idx[d] = 0;
            }
        }
        Ok(Array { shape: size, data })
    }
}

fn numpy_array(state: Option<&Value>) -> Result<Array, TorchError> {
    let bad = |m: &str| TorchError::Tensor(format!("numpy array: {m}"));
    let s = state
        .and_then(|s| s.items())
        .ok_or_else(|| bad("no state"))?;
    let shape: Vec<usize> = s
        .get(1)
        .and_then(|v| v.items())
        .ok_or_else(|| bad("shape"))?
        .iter()
        .map(|v| v.as_int().unwrap_or(0).max(0) as usize)
        .collect();
    let code = match s.get(2) {
        Some(Value::Object { args, .. }) => match args.items().and_then(|a| a.first()) {
            Some(Value::Str(c)) => c.clone(),
            _ => return Err(bad("dtype")),
        },
        _ => return Err(bad("dtype")),
    };
    if matches!(s.get(3), Some(Value::Bool(true))) {
        return Err(bad("Fortran-ordered arrays are not supported"));
    }
    let raw = match s.get(4) {
        Some(Value::Bytes(b)) => b.clone(),
        Some(Value::Str(t)) => t.chars().map(|c| c as u32 as u8).collect(),
        _ => return Err(bad("data")),
    };
    let data: Vec<f64> = match code.as_str() {
        "f4" => raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64)
            .collect(),
        "f8" => raw
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
            .collect(),
        "i8" => raw
            .chunks_exact(8)
            .map(|b| i64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f64)
            .collect(),
        "i4" => raw
            .chunks_exact(4)
            .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64)
            .collect(),
        other => return Err(TorchError::Dtype(format!("numpy {other}"))),
    };
    if data.len() != shape.iter().product::<usize>() {
        return Err(bad("data length does not match the shape"));
    }
    Ok(Array { shape, data })
}

/// IEEE half → f32.
pub fn half_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) & 1) as u32;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = if exp == 0 {
        if frac == 0 {
            sign << 31
        } else {
            let mut e = 127 - 15 + 1;
            let mut f = frac;
            while f & 0x400 == 0 {
                f <<= 1;
                e -= 1;
            }
            (sign << 31) | (e << 23) | ((f & 0x3ff) << 13)
        }
    } else if exp == 31 {
        (sign << 31) | (0xff << 23) | (frac << 13)
    } else {
        (sign << 31) | ((exp + 127 - 15) << 23) | (frac << 13)
    };
    f32::from_bits(bits)
}
