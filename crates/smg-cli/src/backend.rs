//! Choosing a burn device by name.

use burn::tensor::Device;

/// The device for a backend name: `flex` (the CPU default) or `wgpu` where built in.
pub fn device(name: &str) -> Result<Device, String> {
    match name {
        "flex" | "cpu" => Ok(Device::flex()),
        other => Err(format!("unknown backend {other:?}; this build offers: flex")),
    }
}
