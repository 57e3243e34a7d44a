//! wasm-bindgen bindings: `Playground.create(tgm, mdm, backend, options)`,
//! `setInput`, `advance`, `stats`, `exportBvh`.

use crate::session::{Session, SessionOptions};
use burn::tensor::Device;
use wasm_bindgen::prelude::*;

/// Installs the panic hook (panics show in the console with a message).
#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

/// The threaded build's pool: `initThreadPool(n)` starts `n` Web Workers
/// that share this module's memory, for the packed engine's row-split
/// products (call it once, after `init`, before the first replan).
#[cfg(target_feature = "atomics")]
pub use wasm_bindgen_rayon::init_thread_pool;

/// The frame contract of [`Playground::contract`].
#[derive(serde::Serialize)]
#[serde(rename_all = "camelCase")]
struct Contract {
    frame_layout: crate::session::FrameLayout,
    parents: Vec<i32>,
    skills: Vec<&'static str>,
}

/// The playground as JavaScript sees it.
#[wasm_bindgen]
pub struct Playground {
    session: Session,
}

/// A handle on the session's replan interrupt, usable while `advance` runs.
#[wasm_bindgen]
pub struct ReplanInterrupt(crate::session::ReplanInterrupt);

#[wasm_bindgen]
impl ReplanInterrupt {
    /// Asks the replan under way to stop at its next denoising step (an input
    /// has arrived that makes it stale; `setInputAt` follows).
    pub fn request(&self) {
        self.0.request();
    }
}

async fn device_for(backend: &str) -> Result<(Device, String), JsError> {
    match backend {
        "cpu" => Ok((Device::flex(), "cpu".into())),
        #[cfg(not(target_feature = "atomics"))]
        "webgpu" => {
            let dev = Device::wgpu_options().init_async().await.map_err(|e| {
                JsError::new(&format!(
                    "WebGPU is not available here ({e:?}); use the CPU backend"
                ))
            })?;
            Ok((dev, "webgpu".into()))
        }
        #[cfg(target_feature = "atomics")]
        "webgpu" => Err(JsError::new(
            "this is the threaded CPU build, which has no WebGPU backend; use the CPU backend",
        )),
        other => Err(JsError::new(&format!(
            "unknown backend {other:?} (cpu or webgpu)"
        ))),
    }
}

#[wasm_bindgen]
impl Playground {
    /// Loads the weights onto `backend` ("cpu" or "webgpu") with options
    /// `{ seed, replanEvery, steps, guidance, gradient, useTgm, tgmSha256, mdmSha256 }`.
    pub async fn create(
        tgm: Vec<u8>,
        mdm: Vec<u8>,
        backend: String,
        options: JsValue,
    ) -> Result<Playground, JsError> {
        let opts: SessionOptions = if options.is_undefined() || options.is_null() {
            SessionOptions::default()
        } else {
            serde_wasm_bindgen::from_value(options)
                .map_err(|e| JsError::new(&format!("options: {e}")))?
        };
        let (device, name) = device_for(&backend).await?;
        let session = Session::new(&tgm, &mdm, &opts, &device, &name)
            .map_err(|e| JsError::new(&e.to_string()))?;
        Ok(Playground { session })
    }

    /// Moves the session to the CPU backend (after the WebGPU device was
    /// lost): the models load again from the same weight bytes; play
    /// continues from the frame it reached.
    #[wasm_bindgen(js_name = switchToCpu)]
    pub fn switch_to_cpu(&mut self, tgm: Vec<u8>, mdm: Vec<u8>) -> Result<(), JsError> {
        self.session
            .switch_backend(&tgm, &mdm, &Device::flex(), "cpu")
            .map_err(|e| JsError::new(&e.to_string()))
    }

    /// Sets the held direction ("up", "up-right", …, or "" for none) and the skill name.
    #[wasm_bindgen(js_name = setInput)]
    pub fn set_input(&mut self, direction: String, skill: String) -> Result<(), JsError> {
        self.session
            .set_input(&direction, &skill)
            .map_err(|e| JsError::new(&e))
    }

    /// Sets the input so that it takes effect just after `shownFrame` (the
    /// frame on screen), replacing the frames generated beyond that: the plan
    /// in play turned towards the new arrows until the new plan's frames
    /// (`Session::set_input_at`); returns the index of the first replaced
    /// frame, or -1 if none was.
    #[wasm_bindgen(js_name = setInputAt)]
    pub fn set_input_at(
        &mut self,
        direction: String,
        skill: String,
        shown_frame: f64,
    ) -> Result<f64, JsError> {
        let shown = if shown_frame.is_finite() && shown_frame >= 0.0 {
            shown_frame as u64
        } else {
            0
        };
        self.session
            .set_input_at(&direction, &skill, shown)
            .map(|first| first.map_or(-1.0, |f| f as f64))
            .map_err(|e| JsError::new(&e))
    }

    /// The handle the worker raises when an input arrives while `advance`
    /// runs (call it once, before any `advance`: during one the playground is
    /// borrowed): the replan under way stops at its next denoising step so
    /// the input can be applied (`session::ReplanInterrupt`).
    #[wasm_bindgen(js_name = replanInterrupt)]
    pub fn replan_interrupt(&self) -> ReplanInterrupt {
        ReplanInterrupt(self.session.interrupt())
    }

    /// Plays `n` frames (replanning when due) and returns them packed in one
    /// `Float64Array`, laid out as `contract().frameLayout` says (`session::FRAME_LAYOUT`).
    pub async fn advance(&mut self, n: u32) -> Result<js_sys::Float64Array, JsError> {
        let frames = self
            .session
            .advance(n.min(300) as usize)
            .await
            .map_err(|e| JsError::new(&e.to_string()))?;
        Ok(js_sys::Float64Array::from(
            crate::session::pack_frames(&frames).as_slice(),
        ))
    }

    /// What the page must agree on with this module, as one object:
    /// `{ frameLayout, parents, skills }` — where each field sits in the
    /// packed frames ([`crate::session::FRAME_LAYOUT`]), each joint's parent
    /// (−1 for the root) and the skill names by index.
    pub fn contract() -> Result<JsValue, JsError> {
        let contract = Contract {
            frame_layout: crate::session::FRAME_LAYOUT,
            parents: smg_core::skeleton::PARENTS.to_vec(),
            skills: smg_core::Skill::ALL.iter().map(|s| s.name()).collect(),
        };
        serde_wasm_bindgen::to_value(&contract).map_err(|e| JsError::new(&e.to_string()))
    }

    /// Backend, counters, last replan timings, median ms per replan, speed, skill, k — as JSON text.
    pub fn stats(&self) -> Result<String, JsError> {
        serde_json::to_string(&self.session.stats()).map_err(|e| JsError::new(&e.to_string()))
    }

    /// One replan thrown away (shader compilation on WebGPU happens here,
    /// not in the first frames); returns its milliseconds.
    #[wasm_bindgen(js_name = warmUp)]
    pub async fn warm_up(&mut self) -> Result<f64, JsError> {
        self.session
            .warm_up()
            .await
            .map_err(|e| JsError::new(&e.to_string()))
    }

    /// Times `reps` replans from the current state (the motion is not
    /// changed), with or without the guided steps; JSON text of
    /// `{ reps, guided, engine, medianMs, p90Ms, tgmMs, stepsMs, readMs }`.
    #[wasm_bindgen(js_name = benchReplan)]
    pub async fn bench_replan(&mut self, reps: u32, guided: bool) -> Result<String, JsError> {
        let report = self
            .session
            .bench_replans(reps as usize, guided)
            .await
            .map_err(|e| JsError::new(&e.to_string()))?;
        serde_json::to_string(&report).map_err(|e| JsError::new(&e.to_string()))
    }

    /// The last `seconds` of play as BVH text.
    #[wasm_bindgen(js_name = exportBvh)]
    pub fn export_bvh(&self, seconds: f32) -> String {
        self.session.export_bvh(seconds)
    }
}
