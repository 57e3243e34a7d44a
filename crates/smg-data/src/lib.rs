//! Soccer-X-compatible motion data for SMGDiff.

pub mod clip;
pub mod quality;
pub mod synth;

pub use clip::Clip;
