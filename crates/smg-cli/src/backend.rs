//! Choosing a burn device by name.

use burn::tensor::Device;

/// The device for a backend name: `flex` (the CPU default), or `wgpu` in a
/// build with `--features wgpu` (a GPU through Vulkan/Metal/DX12, or lavapipe).
pub fn device(name: &str) -> anyhow::Result<Device> {
    match name {
        "flex" | "cpu" => Ok(Device::flex()),
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        #[cfg(feature = "ndarray")]
        #[allow(deprecated)]
        "ndarray" => Ok(Device::ndarray()),
        other => Err(anyhow::anyhow!(
            "unknown backend {other:?}; this build offers: flex{}{}",
            if cfg!(feature = "ndarray") {
                ", ndarray"
            } else {
                ""
            },
            if cfg!(feature = "wgpu") {
                ", wgpu"
            } else {
                " (rebuild with `--features wgpu` for the GPU backend)"
            }
        )),
    }
}
