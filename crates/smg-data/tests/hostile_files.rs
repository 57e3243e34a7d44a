//! Hostile files: seeded random and mutated inputs (truncations, bit flips,
//! overwritten spans, inserted and random bytes) for the Soccer-X importer
//! (torch zip and its pickle reader) and the dataset loader. Every input
//! must give a value or an error that names the file: never a panic, an
//! abort or a hang. `smg bench fuzz` runs the same with 100 000 cases each.

use smg_core::mutate::{fuzz, NoProbe};
use smg_data::dataset::Dataset;
use smg_data::import::pickle::unpickle;
use smg_data::import::soccer_x::{clip_from_bytes, ImportOptions};
use smg_data::import::torch::pickle_bytes;
use smg_data::synth::{generate, SynthConfig};

const GOOD_CLIP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../tests/fixtures/soccer_x/good/player01/dribble_001.pt"
);

/// Runs `load` on `cases` mutations of `good`: no panic, and (with `file`)
/// every refusal names the file. Prints the distinct errors seen.
fn survive(
    name: &str,
    good: &[u8],
    cases: u64,
    file: Option<&str>,
    load: impl Fn(&[u8]) -> Result<(), String>,
) {
    let r = fuzz(good, 0..cases, 0x0405_711E, Some(512), file, &NoProbe, load);
    println!("{name}: {}", r.summary());
    if let Some(f) = r.failure() {
        panic!("{name}: {f}");
    }
}

#[test]
fn the_importer_survives_mutated_torch_files() {
    let good = std::fs::read(GOOD_CLIP).expect("fixture");
    assert!(clip_from_bytes(&good, "good.pt", 1, &ImportOptions::default()).is_ok());
    survive("torch zip", &good, 400, Some("mutated.pt"), |b| {
        clip_from_bytes(b, "mutated.pt", 1, &ImportOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn the_pickle_reader_survives_mutated_pickles() {
    let good =
        pickle_bytes(&std::fs::read(GOOD_CLIP).expect("fixture")).expect("the fixture's pickle");
    assert!(unpickle(&good).is_ok());
    survive("pickle", &good, 2000, None, |b| {
        unpickle(b).map(|_| ()).map_err(|e| e.to_string())
    });
}

#[test]
fn the_dataset_loader_survives_mutated_files() {
    let clips = generate(
        &SynthConfig {
            frames: 1_500,
            seed: 9,
            players: 4,
        },
        &|_| {},
    );
    let good = Dataset::build(clips, 9, "hostile".into())
        .expect("dataset")
        .to_bytes()
        .expect("bytes");
    assert!(Dataset::from_bytes(&good, "good").is_ok());
    survive("dataset", &good, 300, Some("mutated.safetensors"), |b| {
        Dataset::from_bytes(b, "mutated.safetensors")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}
