//! Importers for real motion data.

pub mod pickle;
pub mod soccer_x;
pub mod torch;
