//! Importing real Soccer-X clips: the published `.pt` dicts with
//! `human_poses` (T × 72 SMPL axis-angle), `human_trans` (T × 3),
//! `soccer_pos` (T × 3), `soccer_ori` (T × 3 axis-angle), `motion_label`
//! and `frames`. Contacts are labelled by the official threshold rule, ball
//! velocities by central differences. SMPL body shapes are not used (the
//! model file is licensed); the skeleton comes from a body height.

use super::torch::{Array, TorchError, TorchFile};
use crate::clip::Clip;
use glam::{Quat, Vec3};
use smg_core::contact::ContactThresholds;
use smg_core::fk::forward_kinematics;
use smg_core::rotation::quat_from_axis_angle;
use smg_core::skeleton::JOINT_COUNT;
use smg_core::{BodyProportions, FrameState, Pose, Skeleton, Skill, FPS};
use std::path::{Path, PathBuf};

/// Soccer-X's eight `motion_label`s in its own index order, for files that store the label as a number.
pub const SOCCER_X_LABELS: [&str; 8] = [
    "beat",
    "celebrate",
    "dribble",
    "fancy",
    "move",
    "shoot",
    "stand",
    "stop",
];

/// How to read the clips.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// Body height for the skeleton, m.
    pub height: f32,
    /// The files are Z-up (converted to this project's Y-up).
    pub z_up: bool,
    /// Added to `human_trans` to get the pelvis position (SMPL's `transl`
    /// excludes the shape-dependent pelvis offset), m.
    pub trans_offset: Vec3,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            height: Skeleton::REFERENCE_HEIGHT,
            z_up: false,
            trans_offset: Vec3::ZERO,
        }
    }
}

/// Why a file could not be imported; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// Reading failed.
    #[error("{file}: {source}")]
    Io {
        /// File.
        file: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Not a readable torch file.
    #[error("{file}: {source}")]
    Torch {
        /// File.
        file: String,
        /// Cause.
        source: TorchError,
    },
    /// The top-level object is not a dict or lacks a key.
    #[error("{file}: missing `{key}` (expected a dict with human_poses, human_trans, soccer_pos, soccer_ori, motion_label)")]
    Missing {
        /// File.
        file: String,
        /// Key.
        key: String,
    },
    /// An array of the wrong shape.
    #[error("{file}: `{key}` has shape {got:?}, expected {expected}")]
    Shape {
        /// File.
        file: String,
        /// Key.
        key: String,
        /// Shape found.
        got: Vec<usize>,
        /// Expected shape.
        expected: String,
    },
    /// A NaN or infinite number.
    #[error("{file}: `{key}` frame {frame} holds a non-finite value ({value})")]
    NotFinite {
        /// File.
        file: String,
        /// Key.
        key: String,
        /// Frame.
        frame: usize,
        /// Value.
        value: f64,
    },
    /// A label that is not a Soccer-X label.
    #[error("{file}: unknown motion_label {label:?} (expected one of {SOCCER_X_LABELS:?})")]
    Label {
        /// File.
        file: String,
        /// Label.
        label: String,
    },
    /// A frame rate other than 30 Hz.
    #[error("{file}: frame rate {fps} Hz; only 30 Hz clips are supported")]
    FrameRate {
        /// File.
        file: String,
        /// Rate.
        fps: f64,
    },
    /// `frames` disagrees with the arrays.
    #[error("{file}: `frames` says {frames} but the arrays hold {arrays} frames")]
    FrameCount {
        /// File.
        file: String,
        /// Declared frames.
        frames: i64,
        /// Array frames.
        arrays: usize,
    },
}

fn array(tf: &TorchFile, file: &str, key: &str, width: usize) -> Result<Array, ImportError> {
    let v = tf.root.get(key).ok_or_else(|| ImportError::Missing {
        file: file.into(),
        key: key.into(),
    })?;
    let a = tf
        .array(v)
        .map_err(|source| ImportError::Torch {
            file: file.into(),
            source,
        })?
        .ok_or_else(|| ImportError::Shape {
            file: file.into(),
            key: key.into(),
            got: vec![],
            expected: format!("a T × {width} tensor or array"),
        })?;
    if a.shape.len() != 2 || a.shape[1] != width {
        return Err(ImportError::Shape {
            file: file.into(),
            key: key.into(),
            got: a.shape.clone(),
            expected: format!("T × {width}"),
        });
    }
    for (i, v) in a.data.iter().enumerate() {
        if !v.is_finite() {
            return Err(ImportError::NotFinite {
                file: file.into(),
                key: key.into(),
                frame: i / width,
                value: *v,
            });
        }
    }
    Ok(a)
}

/// Converts one torch file into a clip.
pub fn clip_from_bytes(
    bytes: &[u8],
    file: &str,
    player: u32,
    opts: &ImportOptions,
) -> Result<Clip, ImportError> {
    let tf = TorchFile::from_bytes(bytes).map_err(|source| ImportError::Torch {
        file: file.into(),
        source,
    })?;
    if !matches!(tf.root, super::pickle::Value::Dict(_)) {
        return Err(ImportError::Missing {
            file: file.into(),
            key: "human_poses".into(),
        });
    }
    let poses = array(&tf, file, "human_poses", 72)?;
    let t = poses.shape[0];
    let trans = array(&tf, file, "human_trans", 3)?;
    let bpos = array(&tf, file, "soccer_pos", 3)?;
    let bori = array(&tf, file, "soccer_ori", 3)?;
    for (key, a) in [
        ("human_trans", &trans),
        ("soccer_pos", &bpos),
        ("soccer_ori", &bori),
    ] {
        if a.shape[0] != t {
            return Err(ImportError::Shape {
                file: file.into(),
                key: key.into(),
                got: a.shape.clone(),
                expected: format!("{t} × 3 (as human_poses)"),
            });
        }
    }
    for key in ["fps", "frame_rate", "framerate"] {
        if let Some(v) = tf.root.get(key) {
            let fps = match v {
                super::pickle::Value::Int(i) => *i as f64,
                super::pickle::Value::Float(f) => *f,
                _ => f64::NAN,
            };
            if (fps - FPS as f64).abs() > 1e-3 {
                return Err(ImportError::FrameRate {
                    file: file.into(),
                    fps,
                });
            }
        }
    }
    if let Some(frames) = tf.root.get("frames").and_then(|v| v.as_int()) {
        if frames as usize != t {
            return Err(ImportError::FrameCount {
                file: file.into(),
                frames,
                arrays: t,
            });
        }
    }
    let label = match tf.root.get("motion_label") {
        Some(super::pickle::Value::Str(s)) => s.clone(),
        Some(super::pickle::Value::Int(i)) => SOCCER_X_LABELS
            .get(*i as usize)
            .map(|s| s.to_string())
            .unwrap_or_else(|| i.to_string()),
        Some(other) => format!("{other:?}"),
        None => {
            return Err(ImportError::Missing {
                file: file.into(),
                key: "motion_label".into(),
            })
        }
    };
    let skill = Skill::from_soccer_x_label(&label).ok_or_else(|| ImportError::Label {
        file: file.into(),
        label: label.clone(),
    })?;
    let up = if opts.z_up {
        Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2)
    } else {
        Quat::IDENTITY
    };
    let v3 = |a: &Array, i: usize| {
        Vec3::new(
            a.data[i * 3] as f32,
            a.data[i * 3 + 1] as f32,
            a.data[i * 3 + 2] as f32,
        )
    };
    let skeleton = Skeleton::from_height(opts.height, &BodyProportions::default());
    let mut frames: Vec<FrameState> = (0..t)
        .map(|i| {
            let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
            for (j, r) in rotations.iter_mut().enumerate() {
                let o = i * 72 + j * 3;
                *r = quat_from_axis_angle(Vec3::new(
                    poses.data[o] as f32,
                    poses.data[o + 1] as f32,
                    poses.data[o + 2] as f32,
                ));
            }
            rotations[0] = up * rotations[0];
            FrameState {
                pose: Pose {
                    root: up * v3(&trans, i) + opts.trans_offset,
                    rotations,
                },
                ball_position: up * v3(&bpos, i),
                ball_velocity: Vec3::ZERO,
                ball_rotation: up * quat_from_axis_angle(v3(&bori, i)),
                contacts: Default::default(),
            }
        })
        .collect();
    for i in 0..t {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(t - 1));
        if b > a {
            frames[i].ball_velocity =
                (frames[b].ball_position - frames[a].ball_position) * FPS / (b - a) as f32;
        }
    }
    let positions: Vec<[Vec3; JOINT_COUNT]> = frames
        .iter()
        .map(|f| forward_kinematics(&skeleton, &f.pose).positions)
        .collect();
    let balls: Vec<Option<Vec3>> = frames.iter().map(|f| Some(f.ball_position)).collect();
    for (f, c) in frames
        .iter_mut()
        .zip(ContactThresholds::default().label_sequence(&positions, &balls))
    {
        f.contacts = c;
    }
    let name = Path::new(file)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| file.to_string());
    Ok(Clip {
        name: format!("soccer-x/{name}"),
        player,
        skill,
        trick: None,
        skeleton,
        frames,
    })
}

/// Every `.pt` file under `dir`, sorted.
pub fn find_clips(dir: &Path) -> Result<Vec<PathBuf>, ImportError> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d).map_err(|source| ImportError::Io {
            file: d.display().to_string(),
            source,
        })?;
        for e in entries {
            let e = e.map_err(|source| ImportError::Io {
                file: d.display().to_string(),
                source,
            })?;
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .extension()
                .map(|x| x == "pt" || x == "pth")
                .unwrap_or(false)
            {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Player id of a file: the number in a `player<N>`/`P<N>`/`subject<N>` path
/// component if there is one, otherwise the index of its parent folder.
pub fn player_of(path: &Path, folders: &mut Vec<PathBuf>) -> u32 {
    for comp in path.iter().rev().skip(1) {
        let s = comp.to_string_lossy().to_ascii_lowercase();
        for prefix in ["player", "subject", "p"] {
            if let Some(rest) = s.strip_prefix(prefix) {
                if let Ok(n) = rest.trim_start_matches(['_', '-']).parse::<u32>() {
                    return n;
                }
            }
        }
    }
    let parent = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    match folders.iter().position(|f| *f == parent) {
        Some(i) => i as u32,
        None => {
            folders.push(parent);
            (folders.len() - 1) as u32
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(rel: &str) -> (Vec<u8>, String) {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../tests/fixtures/soccer_x")
            .join(rel);
        (
            std::fs::read(&p)
                .expect("fixture exists (python3 tests/fixtures/soccer_x/make_fixtures.py)"),
            p.display().to_string(),
        )
    }

    fn expected_pose(i: usize, k: usize) -> f32 {
        (0.3 * (0.2 * i as f64 + 0.7 * k as f64).sin() * if k < 3 { 1.0 } else { 0.5 }) as f32
    }

    #[test]
    fn reads_real_torch_files_float32_numpy_and_float64() {
        for (rel, t, skill) in [
            ("good/player01/dribble_001.pt", 40, Skill::Dribble),
            ("good/player02/fancy_002.pt", 35, Skill::Trick),
            ("good/player02/shoot_003.pt", 30, Skill::Shoot),
        ] {
            let (bytes, file) = fixture(rel);
            let c = clip_from_bytes(&bytes, &file, 7, &ImportOptions::default()).unwrap();
            assert_eq!(c.len(), t, "{rel}");
            assert_eq!(c.skill, skill);
            // Values round-trip through the reader: compare axis-angle of joint 5 at frame 9.
            let aa = smg_core::rotation::quat_to_axis_angle(c.frames[9].pose.rotations[5]);
            let want = Vec3::new(
                expected_pose(9, 15),
                expected_pose(9, 16),
                expected_pose(9, 17),
            );
            assert!((aa - want).length() < 1e-5, "{rel}: {aa:?} vs {want:?}");
            assert!((c.frames[12].pose.root - Vec3::new(0.6, 0.95, 0.24)).length() < 1e-5);
            // Ball velocity by differences: 0.05 m/frame in x = 1.5 m/s.
            assert!((c.frames[5].ball_velocity.x - 1.5).abs() < 1e-3);
        }
    }

    #[test]
    fn rejects_bad_files_naming_them() {
        let opts = ImportOptions::default();
        let err = |rel: &str| {
            let (b, f) = fixture(rel);
            clip_from_bytes(&b, &f, 0, &opts).unwrap_err()
        };
        let e = err("bad/nan.pt");
        assert!(
            matches!(e, ImportError::NotFinite { ref key, frame: 7, .. } if key == "human_trans"),
            "{e}"
        );
        assert!(e.to_string().contains("nan.pt"));
        assert!(
            matches!(err("bad/label.pt"), ImportError::Label { ref label, .. } if label == "juggle")
        );
        assert!(
            matches!(err("bad/shape.pt"), ImportError::Shape { ref key, .. } if key == "human_poses")
        );
        assert!(matches!(err("bad/fps.pt"), ImportError::FrameRate { fps, .. } if fps == 60.0));
        let legacy = err("bad/legacy.pt");
        assert!(
            matches!(
                legacy,
                ImportError::Torch {
                    source: TorchError::Zip(_),
                    ..
                }
            ),
            "{legacy}"
        );
        // Truncated archives fail cleanly too.
        let (b, f) = fixture("good/player01/dribble_001.pt");
        assert!(clip_from_bytes(&b[..b.len() / 2], &f, 0, &opts).is_err());
    }

    #[test]
    fn players_come_from_folder_names() {
        let mut folders = Vec::new();
        assert_eq!(player_of(Path::new("/x/player07/a.pt"), &mut folders), 7);
        assert_eq!(player_of(Path::new("/x/P12/a.pt"), &mut folders), 12);
        assert_eq!(player_of(Path::new("/x/alice/a.pt"), &mut folders), 0);
        assert_eq!(player_of(Path::new("/x/bob/a.pt"), &mut folders), 1);
        assert_eq!(player_of(Path::new("/x/alice/b.pt"), &mut folders), 0);
    }
}
