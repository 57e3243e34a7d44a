//! Soccer-X-compatible motion data for SMGDiff.

pub mod clip;
pub mod dataset;
pub mod events;
pub mod font;
pub mod import;
pub mod lead_in;
pub mod preview;
pub mod quality;
pub mod stats;
pub mod synth;
pub mod windows;

pub use clip::Clip;
