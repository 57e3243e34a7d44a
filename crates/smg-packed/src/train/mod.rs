//! Training on the CPU without burn: a forward pass that keeps its
//! activations, a backward pass to every parameter, AdamW and the weight
//! average, for the token networks both SMGDiff models are.
//!
//! The products run in f32 on the SIMD kernels or, where the CPU has AMX,
//! in bf16 with f32 sums ([`Precision`]); master weights, moments, norms,
//! softmax and activations stay f32. `smg-model` builds a [`TokenNet`] from
//! its burn models, computes the loss and its gradient with respect to the
//! network's output in burn, and checks these gradients against burn
//! autodiff.

pub mod layers;
pub mod network;
pub mod optim;
pub mod products;
pub mod scratch;

pub use network::{seeded_values, Dense, Embed, Group, Layer, Tape, TokenNet};
pub use optim::{ema_update, AdamW, AdamWSettings};
pub use products::Precision;
