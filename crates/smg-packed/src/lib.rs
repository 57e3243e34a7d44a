//! A fixed-shape CPU inference engine for SMGDiff's two transformers.
//!
//! burn's CPU backend runs the models op by op through a generic GEMM that
//! repacks its right-hand side on every call and uses AVX2 at most. For
//! batch-1 inference of these small encoders (57 and 102 tokens, d = 256)
//! that leaves most of the CPU idle. This crate packs each weight matrix
//! once into panels for the best kernel of the machine (AVX-512, AVX2+FMA,
//! wasm SIMD128 or portable), fuses the Q/K/V projections, runs attention
//! through the same GEMM, splits large products over two threads (feature
//! `parallel`), and embeds a replan's condition tokens once for all its
//! denoising steps.
//!
//! The burn models stay the source of truth: `smg-model` converts its
//! trained `Tgm`/`Mdm` into [`PackedTgm`]/[`PackedMdm`], and its tests check the
//! two agree. Results are bit-for-bit repeatable for a given kernel (the
//! thread split is by output columns, so the sums do not change).

pub mod amx;
pub mod encoder;
pub mod gemm;
pub mod kernels;
pub mod models;
pub mod ops;
pub mod team;
pub mod train;

pub use encoder::{Encoder, EncoderLayerWeights, EncoderWeights, LinearWeights, NormWeights};
pub use gemm::{matmul, PackedMatrix};
pub use kernels::Kernel;
pub use models::{MdmPrepared, MdmWeights, PackedMdm, PackedTgm, TgmWeights};

/// Threads the large products are split over: the rayon pool's with the
/// `parallel` feature (natively, and in the page's threaded build), else 1.
pub fn threads() -> usize {
    #[cfg(feature = "parallel")]
    {
        rayon::current_num_threads()
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// Errors of the engine.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PackedError {
    /// Weights of the wrong shape.
    #[error("weights of the wrong shape: {0}")]
    Shape(String),
    /// A weight is NaN or infinite.
    #[error("non-finite weight in {0}")]
    NonFinite(String),
    /// An input of the wrong length.
    #[error("input of the wrong length: {0}")]
    Input(String),
}
