//! Choosing a burn device by name.

use burn::tensor::Device;

/// The device for a backend name: `flex` (CPU), or `wgpu` in a `--features wgpu` build.
pub fn device(name: &str) -> anyhow::Result<Device> {
    match name {
        "flex" | "cpu" => Ok(Device::flex()),
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        #[cfg(feature = "ndarray")]
        #[allow(deprecated)]
        "ndarray" => Ok(Device::ndarray()),
        other => {
            let ndarray = match cfg!(feature = "ndarray") {
                true => ", ndarray",
                false => "",
            };
            let wgpu = match cfg!(feature = "wgpu") {
                true => ", wgpu",
                false => " (rebuild with `--features wgpu` for the GPU backend)",
            };
            anyhow::bail!("unknown backend {other:?}; this build offers: flex{ndarray}{wgpu}")
        }
    }
}
