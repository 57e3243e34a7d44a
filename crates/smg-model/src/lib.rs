//! SMGDiff's networks in burn 0.22 (device-agnostic: the same code runs on
//! the CPU backends, on wgpu natively and on WebGPU in wasm).

#[cfg(feature = "train")]
pub mod batch;
pub mod config;
pub mod fk;
#[cfg(feature = "train")]
pub mod losses;
pub mod mdm;
#[cfg(feature = "train")]
pub mod own_past;
pub mod packed;
#[cfg(feature = "train")]
pub mod packed_train;
pub mod schedule;
pub mod tgm;
pub mod tokens;
#[cfg(feature = "train")]
pub mod train;
pub mod weights;

pub use config::{MdmConfig, TgmConfig};
pub use mdm::{Mdm, MdmCondition, MdmPrepared};
pub use schedule::Schedule;
pub use tgm::{Tgm, TgmInput};
