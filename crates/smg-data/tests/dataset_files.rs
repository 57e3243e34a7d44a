//! The dataset file: save → load round trip, the split, and rejection of
//! each kind of bad clip with the file, clip and frame named.

use safetensors::SafeTensors;
use smg_data::dataset::{Dataset, DatasetError, Split};
use smg_data::synth::{generate, SynthConfig};

fn small() -> Dataset {
    let clips = generate(
        &SynthConfig {
            frames: 9_000,
            seed: 4,
            players: 16,
        },
        &|_| {},
    );
    Dataset::build(clips, 4, "test".into()).unwrap()
}

/// Overwrites element `index` (of `width` bytes) of tensor `name` in safetensors bytes.
fn patch(bytes: &mut [u8], name: &str, index: usize, value: &[u8]) {
    let (header_len, meta) = SafeTensors::read_metadata(bytes).unwrap();
    let info = meta.info(name).unwrap();
    let start = 8 + header_len + info.data_offsets.0 + index * value.len();
    bytes[start..start + value.len()].copy_from_slice(value);
}

#[test]
fn round_trip_and_split() {
    let ds = small();
    let bytes = ds.to_bytes().unwrap();
    let back = Dataset::from_bytes(&bytes, "mem").unwrap();
    assert_eq!(back.clips.len(), ds.clips.len());
    assert_eq!(back.split, ds.split);
    assert_eq!(back.norm, ds.norm);
    for (a, b) in ds.clips.iter().zip(&back.clips) {
        assert_eq!(a.name, b.name);
        assert_eq!((a.skill, a.trick, a.player), (b.skill, b.trick, b.player));
        assert_eq!(a.skeleton, b.skeleton);
        for (fa, fb) in a.frames.iter().zip(&b.frames) {
            assert_eq!(fa.pose.root, fb.pose.root);
            assert_eq!(fa.ball_position, fb.ball_position);
            assert_eq!(fa.contacts, fb.contacts);
            for (qa, qb) in fa.pose.rotations.iter().zip(&fb.pose.rotations) {
                // The file stores axis-angle: what comes back is the unit rotation.
                let (qa, qb) = (qa.normalize(), qb.normalize());
                assert!(qa.dot(qb).abs() > 1.0 - 1e-6, "{qa:?} vs {qb:?}");
            }
        }
    }
    let test = ds.split.iter().filter(|s| **s == Split::Test).count();
    let share = test as f32 / ds.clips.len() as f32;
    assert!((0.06..0.16).contains(&share), "test share {share}");
    // At least one player appears only in the test split.
    let only_test = ds.clips.iter().map(|c| c.player).any(|p| {
        ds.clips
            .iter()
            .zip(&ds.split)
            .all(|(c, s)| c.player != p || *s == Split::Test)
    });
    assert!(only_test);
    // Normalisation: pads have std 1 and finite stats everywhere.
    assert!(ds.norm.motion.std.iter().all(|s| s.is_finite() && *s > 0.0));
}

#[test]
fn rejects_each_kind_of_bad_clip() {
    let ds = small();
    let good = ds.to_bytes().unwrap();
    let first = ds.clips[0].len();
    let clip1_name = ds.clips[1].name.clone();

    // NaN in clip 1, frame 5.
    let mut b = good.clone();
    patch(
        &mut b,
        "human_trans",
        (first + 5) * 3 + 1,
        &f32::NAN.to_le_bytes(),
    );
    match Dataset::from_bytes(&b, "bad.safetensors") {
        Err(
            e @ DatasetError::NotFinite {
                clip: 1, frame: 5, ..
            },
        ) => {
            let m = e.to_string();
            assert!(
                m.contains("bad.safetensors") && m.contains(&clip1_name) && m.contains("frame 5"),
                "{m}"
            );
        }
        other => panic!("expected NotFinite, got {other:?}"),
    }
    // Infinity in a ball position.
    let mut b = good.clone();
    patch(&mut b, "soccer_pos", 2 * 3, &f32::INFINITY.to_le_bytes());
    assert!(matches!(
        Dataset::from_bytes(&b, "f"),
        Err(DatasetError::NotFinite {
            clip: 0,
            frame: 2,
            ..
        })
    ));
    // Unknown skill label.
    let mut b = good.clone();
    patch(&mut b, "clip_skill", 3, &[9]);
    assert!(matches!(
        Dataset::from_bytes(&b, "f"),
        Err(DatasetError::UnknownLabel {
            clip: 3,
            kind: "skill",
            ..
        })
    ));
    // Unknown trick label.
    let mut b = good.clone();
    patch(&mut b, "clip_trick", 2, &[7]);
    assert!(matches!(
        Dataset::from_bytes(&b, "f"),
        Err(DatasetError::UnknownLabel {
            clip: 2,
            kind: "trick",
            ..
        })
    ));
    // Frame rate other than 30 Hz.
    let mut b = good.clone();
    patch(&mut b, "clip_fps", 4, &60f32.to_le_bytes());
    match Dataset::from_bytes(&b, "f") {
        Err(DatasetError::FrameRate { clip: 4, fps, .. }) => assert_eq!(fps, 60.0),
        other => panic!("expected FrameRate, got {other:?}"),
    }
    // Wrong shape: a file whose poses are N × 69.
    let st = SafeTensors::deserialize(&good).unwrap();
    let mut tensors: Vec<(String, Vec<usize>, safetensors::Dtype, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.shape().to_vec(), t.dtype(), t.data().to_vec()))
        .collect();
    for t in tensors.iter_mut() {
        if t.0 == "human_poses" {
            let n = t.1[0];
            t.1 = vec![n, 69];
            t.3.truncate(n * 69 * 4);
        }
    }
    let (_, meta) = SafeTensors::read_metadata(&good).unwrap();
    let views: Vec<(String, safetensors::tensor::TensorView)> = tensors
        .iter()
        .map(|(n, s, d, b)| {
            (
                n.clone(),
                safetensors::tensor::TensorView::new(*d, s.clone(), b).unwrap(),
            )
        })
        .collect();
    let wrong = safetensors::serialize(views, meta.metadata().clone()).unwrap();
    assert!(
        matches!(Dataset::from_bytes(&wrong, "f"), Err(DatasetError::Shape { ref tensor, .. }) if tensor == "human_poses")
    );
    // Truncated or foreign files.
    assert!(matches!(
        Dataset::from_bytes(&good[..good.len() / 3], "f"),
        Err(DatasetError::Format { .. })
    ));
    assert!(Dataset::from_bytes(b"not a dataset", "f").is_err());
}
