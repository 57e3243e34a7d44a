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
    let mut s = Session::new(TGM, MDM, &golden::options(), device, backend)
        .expect("weights load in the browser");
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

/// The browser's user agent.
fn user_agent() -> String {
    let navigator = js_sys::Reflect::get(&js_sys::global(), &"navigator".into())
        .unwrap_or(wasm_bindgen::JsValue::UNDEFINED);
    js_sys::Reflect::get(&navigator, &"userAgent".into())
        .ok()
        .and_then(|v| v.as_string())
        .unwrap_or_default()
}

#[wasm_bindgen_test]
async fn webgpu_backend_matches_native() {
    let want: Golden = serde_json::from_str(GOLDEN).unwrap();
    let device = match Device::wgpu_options().init_async().await {
        Ok(d) => d,
        // Firefox ESR (140 here) has no WebGPU adapter in headless mode: what
        // the page needs then is a clean error to fall back on, not a hang or
        // a panic. Chromium (with --enable-unsafe-webgpu) must have one.
        Err(e) if !user_agent().contains("Chrome") => {
            console_log!("no WebGPU adapter in {}: {e:?}; the page falls back to the CPU backend (comparison not run)", user_agent());
            return;
        }
        Err(e) => panic!("no WebGPU adapter in this browser ({e:?}); the runner must pass --enable-unsafe-webgpu (Chromium) or the dom.webgpu prefs (Firefox)"),
    };
    let got = run(&device, "webgpu").await;
    let d = got.max_difference(&want);
    console_log!("webgpu vs native: max joint/ball difference {d:.2e} m");
    assert!(d < 1e-2, "WebGPU differs from native by {d} m");
}

#[wasm_bindgen_test]
async fn cpu_frames_between_replans_are_cheap() {
    let mut s =
        Session::new(TGM, MDM, &golden::options(), &Device::flex(), "cpu").expect("weights load");
    s.set_input("right", "dribble").unwrap();
    let perf = || js_sys::Date::now();
    let t0 = perf();
    s.advance(1).await.unwrap();
    let t1 = perf();
    s.advance(10).await.unwrap();
    let t2 = perf();
    console_log!(
        "first frame (with a replan): {:.0} ms; next 10 frames (no replan): {:.0} ms",
        t1 - t0,
        t2 - t1
    );
    assert!(s.stats().counters.accepted == 1);
}

/// Four replans in a row (reported; a build that makes one browser slow
/// shows here: the opt-level "s" build took 40 s per replan in Firefox).
#[wasm_bindgen_test]
async fn cpu_replans_in_a_row() {
    let mut s =
        Session::new(TGM, MDM, &golden::options(), &Device::flex(), "cpu").expect("weights load");
    s.set_input("right", "dribble").unwrap();
    let mut times = Vec::new();
    for _ in 0..4 {
        let t0 = js_sys::Date::now();
        s.advance(15).await.unwrap();
        times.push(js_sys::Date::now() - t0);
    }
    console_log!("four replans of 2 steps (15 frames each): {times:?} ms");
    assert_eq!(s.stats().counters.accepted, 4);
}
