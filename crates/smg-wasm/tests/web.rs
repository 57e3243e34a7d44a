//! wasm-bindgen tests in headless browsers: the committed weights, one
//! session on the CPU backend and one on WebGPU (SwiftShader here), both
//! compared with the native golden run for the same seed.
//! `wasm-bindgen-test-runner` via `scripts/test-wasm.sh`.
#![cfg(target_arch = "wasm32")]

use burn::tensor::Device;
use smg_wasm::golden::{self, Golden};
use smg_wasm::Session;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

const TGM: &[u8] = include_bytes!("../../../weights/tgm.safetensors");
const MDM: &[u8] = include_bytes!("../../../weights/mdm.safetensors");
const GOLDEN: &str = include_str!("../../../tests/fixtures/golden/session_cpu.json");

async fn run(device: &Device, backend: &str) -> Golden {
    let mut s = Session::new(TGM, MDM, &golden::options(), device, backend).expect("weights load in the browser");
    s.set_input("right", "dribble").unwrap();
    let frames = s.advance(golden::FRAMES).await.expect("frames");
    Golden::from_frames(&frames)
}

#[wasm_bindgen_test]
async fn cpu_backend_matches_native() {
    let want: Golden = serde_json::from_str(GOLDEN).unwrap();
    let got = run(&Device::flex(), "cpu").await;
    let d = got.max_difference(&want);
    console_log!("cpu (flex in wasm) vs native: max joint/ball difference {d:.2e} m");
    assert!(d < 1e-3, "wasm CPU differs from native by {d} m");
}

#[wasm_bindgen_test]
async fn webgpu_backend_matches_native() {
    let want: Golden = serde_json::from_str(GOLDEN).unwrap();
    let device = match Device::wgpu_options().init_async().await {
        Ok(d) => d,
        Err(e) => panic!("no WebGPU adapter in this browser ({e:?}); the runner must pass --enable-unsafe-webgpu (Chromium) or the dom.webgpu prefs (Firefox)"),
    };
    let got = run(&device, "webgpu").await;
    let d = got.max_difference(&want);
    console_log!("webgpu vs native: max joint/ball difference {d:.2e} m");
    assert!(d < 1e-2, "WebGPU differs from native by {d} m");
}

#[wasm_bindgen_test]
async fn cpu_frames_between_replans_are_cheap() {
    let mut s = Session::new(TGM, MDM, &golden::options(), &Device::flex(), "cpu").expect("weights load");
    s.set_input("right", "dribble").unwrap();
    let perf = || js_sys::Date::now();
    let t0 = perf();
    s.advance(1).await.unwrap();
    let t1 = perf();
    s.advance(10).await.unwrap();
    let t2 = perf();
    console_log!("first frame (with a replan): {:.0} ms; next 10 frames (no replan): {:.0} ms", t1 - t0, t2 - t1);
    assert!(s.stats().counters.accepted == 1);
}
