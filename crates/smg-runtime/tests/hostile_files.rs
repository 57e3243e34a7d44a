//! Hostile files for the runtime's loaders: mutated weight files (the page
//! and the CLI load them through `Planner::from_bytes`) and mutated input
//! scripts. Every input gives a planner or an error: never a panic.

use burn::tensor::Device;
use smg_core::mutate::{fuzz, mutate, NoProbe};
use smg_core::Rng;
use smg_runtime::script::InputScript;
use smg_runtime::{Planner, PlannerOptions};
use std::panic::{catch_unwind, AssertUnwindSafe};

fn weights(name: &str) -> Vec<u8> {
    let path = format!("{}/../../weights/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn the_weights_loader_survives_mutated_files() {
    let (tgm, mdm) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let device = Device::flex();
    assert!(
        Planner::from_bytes(&tgm, &mdm, (None, None), &device, PlannerOptions::default()).is_ok()
    );
    let load = |t: &[u8], m: &[u8]| {
        Planner::from_bytes(t, m, (None, None), &device, PlannerOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    // Each file damaged in turn; edits favour the header. A refusal names
    // the model whose file it was.
    let tgm_damaged = fuzz(
        &tgm,
        0..30,
        0x0EE1_6475,
        Some(4096),
        Some("trajectory (tgm)"),
        &NoProbe,
        |b| load(b, &mdm),
    );
    let mdm_damaged = fuzz(
        &mdm,
        0..30,
        0x0EE1_6476,
        Some(4096),
        Some("motion (mdm)"),
        &NoProbe,
        |b| load(&tgm, b),
    );
    for (name, r) in [("tgm", &tgm_damaged), ("mdm", &mdm_damaged)] {
        println!("{name}: {}", r.summary());
        if let Some(f) = r.failure() {
            panic!("{name}: {f}");
        }
    }
    // Most damage is caught (a flipped bit inside a weight can be a valid file).
    let refused = tgm_damaged.refused + mdm_damaged.refused;
    assert!(
        refused >= 30,
        "only {refused} of 60 damaged files were refused"
    );
}

#[test]
fn the_script_parser_survives_mutated_scripts() {
    let path = format!(
        "{}/../../tests/fixtures/rollout/dribble_turn_shoot.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let good = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    assert!(InputScript::from_json(&String::from_utf8_lossy(&good)).is_ok());
    for case in 0..3000u64 {
        let mut rng = Rng::derive(0x005C_41B7, case);
        let text = String::from_utf8_lossy(&mutate(&good, &mut rng, None)).into_owned();
        let r = catch_unwind(AssertUnwindSafe(|| {
            if let Ok(s) = InputScript::from_json(&text) {
                // A script that parses answers every time, finite or not.
                for t in [0.0, 1.0, 1e9, f32::NAN] {
                    let _ = s.input_at(t);
                }
            }
        }));
        assert!(r.is_ok(), "script: case {case} panicked on {text:?}");
    }
}
