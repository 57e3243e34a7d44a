//! Soccer-X-compatible motion data for SMGDiff.

pub mod clip;
pub mod font;
pub mod preview;
pub mod quality;
pub mod synth;

pub use clip::Clip;
