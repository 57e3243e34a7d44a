//! Hostile files: seeded random and mutated inputs (truncations, bit flips,
//! overwritten spans, inserted and random bytes) for the Soccer-X importer
//! (torch zip and its pickle reader) and the dataset loader. Every input
//! must give a value or an error: never a panic, an abort or a hang.

use smg_core::mutate::mutate;
use smg_core::Rng;
use smg_data::dataset::Dataset;
use smg_data::import::pickle::unpickle;
use smg_data::import::soccer_x::{clip_from_bytes, ImportOptions};
use smg_data::synth::{generate, SynthConfig};
use std::io::Read;
use std::panic::{catch_unwind, AssertUnwindSafe};

const GOOD_CLIP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../tests/fixtures/soccer_x/good/player01/dribble_001.pt"
);

/// Runs `f` on `cases` mutations of `good`; fails on the first panic with
/// the case's seed, so it can be replayed.
fn survive(name: &str, good: &[u8], cases: u64, f: impl Fn(&[u8])) {
    for case in 0..cases {
        let mut rng = Rng::derive(0x0405_711E, case);
        let input = mutate(good, &mut rng, Some(512));
        let r = catch_unwind(AssertUnwindSafe(|| f(&input)));
        assert!(
            r.is_ok(),
            "{name}: case {case} ({} bytes) panicked",
            input.len()
        );
    }
}

fn pickle_of(torch_zip: &[u8]) -> Vec<u8> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(torch_zip)).expect("fixture zip");
    for i in 0..zip.len() {
        let mut f = zip.by_index(i).expect("entry");
        if f.name().is_ok_and(|n| n.ends_with("data.pkl")) {
            let mut out = Vec::new();
            f.read_to_end(&mut out).expect("read pickle");
            return out;
        }
    }
    panic!("the fixture has no data.pkl");
}

#[test]
fn the_importer_survives_mutated_torch_files() {
    let good = std::fs::read(GOOD_CLIP).expect("fixture");
    assert!(clip_from_bytes(&good, "good.pt", 1, &ImportOptions::default()).is_ok());
    survive("torch zip", &good, 400, |b| {
        let _ = clip_from_bytes(b, "mutated.pt", 1, &ImportOptions::default());
    });
}

#[test]
fn the_pickle_reader_survives_mutated_pickles() {
    let good = pickle_of(&std::fs::read(GOOD_CLIP).expect("fixture"));
    assert!(unpickle(&good).is_ok());
    survive("pickle", &good, 2000, |b| {
        let _ = unpickle(b);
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
    survive("dataset", &good, 300, |b| {
        let _ = Dataset::from_bytes(b, "mutated");
    });
}
