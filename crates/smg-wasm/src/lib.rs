//! The SMGDiff playground in the browser. [`session`] is the platform-free
//! core; [`bindings`] (wasm32 only) exposes it to JavaScript as
//! `Playground`, on WebGPU or on the CPU backend.

pub mod golden;
pub mod pacing;
pub mod session;

#[cfg(target_arch = "wasm32")]
pub mod bindings;

pub use session::{FrameOut, Session, SessionError, SessionOptions, SessionStats};
