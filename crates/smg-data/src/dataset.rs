//! The dataset file: one safetensors file holding every clip, its labels,
//! contacts, players, skeletons, the train/test split and normalisation
//! statistics. Python (`safetensors.numpy.load_file`) and burn read it.
//!
//! | tensor | dtype | shape | content |
//! |---|---|---|---|
//! | `human_poses` | F32 | N × 72 | SMPL local joint rotations, axis-angle (Soccer-X layout) |
//! | `human_trans` | F32 | N × 3 | pelvis world position, m (Y up) |
//! | `soccer_pos` | F32 | N × 3 | ball centre, m |
//! | `soccer_vel` | F32 | N × 3 | ball velocity, m/s |
//! | `soccer_ori` | F32 | N × 3 | ball orientation, axis-angle |
//! | `contacts` | U8 | N | contact bits: l/r ankle–ground, l/r foot–ground, l/r foot–ball |
//! | `clip_start` | I64 | C + 1 | first frame of each clip, then N |
//! | `clip_skill` | U8 | C | skill index (dribble, trick, shoot, stand, celebrate, move) |
//! | `clip_trick` | U8 | C | trick index, 255 for none |
//! | `clip_player` | U32 | C | player id |
//! | `clip_split` | U8 | C | 0 train, 1 test |
//! | `clip_fps` | F32 | C | frame rate (must be 30) |
//! | `clip_bones` | F32 | C × 24 × 3 | skeleton rest offsets |
//! | `norm_motion_mean` / `_std` | F32 | 174 | statistics of canonicalised training windows |
//! | `norm_traj_mean` / `_std` | F32 | 8 | the same for trajectory samples |
//!
//! Metadata: `format` = `smg-dataset`, `version`, `fps`, `skills`, `tricks`,
//! `source`, `clip_names` (a JSON array).

use crate::clip::Clip;
use crate::windows::{window, window_starts};
use glam::{Quat, Vec3};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use smg_core::contact::ContactLabels;
use smg_core::frame::FRAME_DIM;
use smg_core::rotation::{quat_from_axis_angle, quat_to_axis_angle};
use smg_core::skeleton::JOINT_COUNT;
use smg_core::trajectory::TRAJ_DIM;
use smg_core::{FrameState, NormStats, Pose, Rng, Skeleton, Skill, Trick, FPS};
use std::collections::HashMap;
use std::path::Path;

/// Format version written into the metadata.
pub const FORMAT_VERSION: &str = "1";

/// Which split a clip belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    /// Training.
    Train = 0,
    /// Held out.
    Test = 1,
}

/// Normalisation statistics of a dataset's training windows.
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetNorm {
    /// Per-number statistics of the 174-number frames.
    pub motion: NormStats,
    /// Per-number statistics of the 8-number trajectory samples.
    pub trajectory: NormStats,
}

/// A loaded dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// The clips.
    pub clips: Vec<Clip>,
    /// Split of each clip.
    pub split: Vec<Split>,
    /// Normalisation statistics.
    pub norm: DatasetNorm,
    /// Where the data came from (generator settings or import source).
    pub source: String,
}

/// Why a dataset could not be read or written. Every variant names the file,
/// and where it applies the clip and frame.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// Reading or writing failed.
    #[error("{file}: {source}")]
    Io {
        /// File.
        file: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Not a readable safetensors dataset.
    #[error("{file}: not a valid dataset file: {message}")]
    Format {
        /// File.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A tensor has the wrong shape or type.
    #[error("{file}: tensor `{tensor}` has shape {got:?} ({dtype}), expected {expected}")]
    Shape {
        /// File.
        file: String,
        /// Tensor name.
        tensor: String,
        /// Shape found.
        got: Vec<usize>,
        /// Dtype found.
        dtype: String,
        /// Shape and dtype expected.
        expected: String,
    },
    /// A NaN or infinite number.
    #[error("{file}: clip {clip} ({name}) frame {frame}: {field} is not finite ({value})")]
    NotFinite {
        /// File.
        file: String,
        /// Clip index.
        clip: usize,
        /// Clip name.
        name: String,
        /// Frame within the clip.
        frame: usize,
        /// Which field.
        field: String,
        /// The value.
        value: f32,
    },
    /// A label outside the known skills or tricks.
    #[error("{file}: clip {clip} ({name}): unknown {kind} label {value}")]
    UnknownLabel {
        /// File.
        file: String,
        /// Clip index.
        clip: usize,
        /// Clip name.
        name: String,
        /// "skill", "trick" or "split".
        kind: &'static str,
        /// The raw value.
        value: String,
    },
    /// A frame rate other than 30 Hz.
    #[error("{file}: clip {clip} ({name}) frame 0: frame rate {fps} Hz, only 30 Hz is supported (resample it first)")]
    FrameRate {
        /// File.
        file: String,
        /// Clip index.
        clip: usize,
        /// Clip name.
        name: String,
        /// The frame rate found.
        fps: f32,
    },
    /// Clip boundaries do not fit the frames.
    #[error("{file}: clip {clip}: frames {start}..{end} do not fit in {frames} frames")]
    ClipBounds {
        /// File.
        file: String,
        /// Clip index.
        clip: usize,
        /// First frame.
        start: i64,
        /// End frame.
        end: i64,
        /// Total frames.
        frames: usize,
    },
    /// Normalisation statistics could not be computed.
    #[error("{file}: normalisation statistics: {source}")]
    Norm {
        /// File.
        file: String,
        /// Cause.
        #[source]
        source: smg_core::normalize::NormError,
    },
}

impl DatasetError {
    fn format(file: &str, message: impl Into<String>) -> Self {
        DatasetError::Format {
            file: file.to_string(),
            message: message.into(),
        }
    }
}

/// Assigns the 9 : 1 split by clip: every clip of the held-out players
/// (about 6 % of players, at least one) and a seeded random share of the other
/// clips go to test, so that about 10 % of clips are test clips.
pub fn assign_split(clips: &[Clip], seed: u64) -> Vec<Split> {
    let mut players: Vec<u32> = clips.iter().map(|c| c.player).collect();
    players.sort_unstable();
    players.dedup();
    let mut rng = Rng::derive(seed, 0x5B117);
    let held_count = if players.len() >= 8 {
        (players.len() as f32 * 0.0625).round().max(1.0) as usize
    } else {
        0
    };
    let mut held: Vec<u32> = Vec::new();
    while held.len() < held_count {
        let p = players[rng.below(players.len())];
        if !held.contains(&p) {
            held.push(p);
        }
    }
    let held_clips = clips.iter().filter(|c| held.contains(&c.player)).count();
    let want = (clips.len() as f32 * 0.1).round() as usize;
    let others = clips.len() - held_clips;
    let p_extra = if others > 0 {
        (want.saturating_sub(held_clips)) as f32 / others as f32
    } else {
        0.0
    };
    clips
        .iter()
        .map(|c| {
            if held.contains(&c.player) || rng.chance(p_extra) {
                Split::Test
            } else {
                Split::Train
            }
        })
        .collect()
}

/// Computes normalisation statistics over the training clips' windows (stride 5).
pub fn compute_norm(
    clips: &[Clip],
    split: &[Split],
    file: &str,
) -> Result<DatasetNorm, DatasetError> {
    let mut motion: Vec<[f32; FRAME_DIM]> = Vec::new();
    let mut traj: Vec<[f32; TRAJ_DIM]> = Vec::new();
    // Training clips first; a tiny dataset with no full training window
    // falls back to every clip, then to clips shorter than a window
    // (relative to their tenth frame).
    for pass in 0..3 {
        for (c, s) in clips.iter().zip(split) {
            if pass == 0 && *s != Split::Train {
                continue;
            }
            if pass < 2 {
                for start in window_starts(c, 5) {
                    if let Some(w) = window(c, start) {
                        motion.extend(w.motion);
                        traj.extend(w.trajectory);
                    }
                }
            } else if let Some(w) = crate::windows::short_window(c) {
                motion.extend(w.motion);
                traj.extend(w.trajectory);
            }
        }
        if !motion.is_empty() {
            break;
        }
    }
    let m =
        NormStats::compute(FRAME_DIM, motion.iter().map(|v| v.as_slice())).map_err(|source| {
            DatasetError::Norm {
                file: file.into(),
                source,
            }
        })?;
    let t = NormStats::compute(TRAJ_DIM, traj.iter().map(|v| v.as_slice())).map_err(|source| {
        DatasetError::Norm {
            file: file.into(),
            source,
        }
    })?;
    Ok(DatasetNorm {
        motion: m,
        trajectory: t,
    })
}

/// Checks that every number of a clip is finite, naming the first bad one.
pub fn validate_clip(clip: &Clip, index: usize, file: &str) -> Result<(), DatasetError> {
    let bad = |frame: usize, field: String, value: f32| DatasetError::NotFinite {
        file: file.into(),
        clip: index,
        name: clip.name.clone(),
        frame,
        field,
        value,
    };
    for (j, o) in clip.skeleton.offsets.iter().enumerate() {
        for v in o.to_array() {
            if !v.is_finite() {
                return Err(bad(0, format!("bone offset of joint {j}"), v));
            }
        }
    }
    for (i, f) in clip.frames.iter().enumerate() {
        for v in f.pose.root.to_array() {
            if !v.is_finite() {
                return Err(bad(i, "root position".into(), v));
            }
        }
        for (j, q) in f.pose.rotations.iter().enumerate() {
            for v in q.to_array() {
                if !v.is_finite() {
                    return Err(bad(
                        i,
                        format!(
                            "rotation of joint {j} ({})",
                            smg_core::skeleton::JOINT_NAMES[j]
                        ),
                        v,
                    ));
                }
            }
        }
        for (name, vec) in [
            ("ball position", f.ball_position),
            ("ball velocity", f.ball_velocity),
        ] {
            for v in vec.to_array() {
                if !v.is_finite() {
                    return Err(bad(i, name.into(), v));
                }
            }
        }
        for v in f.ball_rotation.to_array() {
            if !v.is_finite() {
                return Err(bad(i, "ball rotation".into(), v));
            }
        }
    }
    Ok(())
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Dataset {
    /// Builds a dataset from clips: validates them, assigns the split and
    /// computes the normalisation statistics.
    pub fn build(clips: Vec<Clip>, seed: u64, source: String) -> Result<Self, DatasetError> {
        for (i, c) in clips.iter().enumerate() {
            validate_clip(c, i, "<memory>")?;
        }
        let split = assign_split(&clips, seed);
        let norm = compute_norm(&clips, &split, "<memory>")?;
        Ok(Dataset {
            clips,
            split,
            norm,
            source,
        })
    }

    /// Total frames.
    pub fn frames(&self) -> usize {
        self.clips.iter().map(|c| c.len()).sum()
    }

    /// Clips of one split.
    pub fn clips_in(&self, split: Split) -> impl Iterator<Item = &Clip> {
        self.clips
            .iter()
            .zip(&self.split)
            .filter(move |(_, s)| **s == split)
            .map(|(c, _)| c)
    }

    /// Serialises to safetensors bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, DatasetError> {
        let n = self.frames();
        let c = self.clips.len();
        let mut poses = Vec::with_capacity(n * 72);
        let mut trans = Vec::with_capacity(n * 3);
        let mut bpos = Vec::with_capacity(n * 3);
        let mut bvel = Vec::with_capacity(n * 3);
        let mut bori = Vec::with_capacity(n * 3);
        let mut contacts = Vec::with_capacity(n);
        let mut starts: Vec<i64> = Vec::with_capacity(c + 1);
        let mut bones = Vec::with_capacity(c * 72);
        let mut at = 0i64;
        for clip in &self.clips {
            starts.push(at);
            at += clip.len() as i64;
            for o in &clip.skeleton.offsets {
                bones.extend_from_slice(&o.to_array());
            }
            for f in &clip.frames {
                for q in &f.pose.rotations {
                    poses.extend_from_slice(&quat_to_axis_angle(*q).to_array());
                }
                trans.extend_from_slice(&f.pose.root.to_array());
                bpos.extend_from_slice(&f.ball_position.to_array());
                bvel.extend_from_slice(&f.ball_velocity.to_array());
                bori.extend_from_slice(&quat_to_axis_angle(f.ball_rotation).to_array());
                contacts.push(f.contacts.to_bits());
            }
        }
        starts.push(at);
        let skills: Vec<u8> = self.clips.iter().map(|c| c.skill.index() as u8).collect();
        let tricks: Vec<u8> = self
            .clips
            .iter()
            .map(|c| c.trick.map(|t| t.index() as u8).unwrap_or(255))
            .collect();
        let players: Vec<u8> = self
            .clips
            .iter()
            .flat_map(|c| c.player.to_le_bytes())
            .collect();
        let split: Vec<u8> = self.split.iter().map(|s| *s as u8).collect();
        let fps = f32_bytes(&vec![FPS; c]);
        let owned: Vec<(&str, Dtype, Vec<usize>, Vec<u8>)> = vec![
            ("human_poses", Dtype::F32, vec![n, 72], f32_bytes(&poses)),
            ("human_trans", Dtype::F32, vec![n, 3], f32_bytes(&trans)),
            ("soccer_pos", Dtype::F32, vec![n, 3], f32_bytes(&bpos)),
            ("soccer_vel", Dtype::F32, vec![n, 3], f32_bytes(&bvel)),
            ("soccer_ori", Dtype::F32, vec![n, 3], f32_bytes(&bori)),
            ("contacts", Dtype::U8, vec![n], contacts),
            (
                "clip_start",
                Dtype::I64,
                vec![c + 1],
                starts.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            ("clip_skill", Dtype::U8, vec![c], skills),
            ("clip_trick", Dtype::U8, vec![c], tricks),
            ("clip_player", Dtype::U32, vec![c], players),
            ("clip_split", Dtype::U8, vec![c], split),
            ("clip_fps", Dtype::F32, vec![c], fps),
            (
                "clip_bones",
                Dtype::F32,
                vec![c, JOINT_COUNT, 3],
                f32_bytes(&bones),
            ),
            (
                "norm_motion_mean",
                Dtype::F32,
                vec![FRAME_DIM],
                f32_bytes(&self.norm.motion.mean),
            ),
            (
                "norm_motion_std",
                Dtype::F32,
                vec![FRAME_DIM],
                f32_bytes(&self.norm.motion.std),
            ),
            (
                "norm_traj_mean",
                Dtype::F32,
                vec![TRAJ_DIM],
                f32_bytes(&self.norm.trajectory.mean),
            ),
            (
                "norm_traj_std",
                Dtype::F32,
                vec![TRAJ_DIM],
                f32_bytes(&self.norm.trajectory.std),
            ),
        ];
        let views: Vec<(&str, TensorView)> = owned
            .iter()
            .map(|(name, dt, shape, data)| {
                Ok((
                    *name,
                    TensorView::new(*dt, shape.clone(), data)
                        .map_err(|e| DatasetError::format("<memory>", e.to_string()))?,
                ))
            })
            .collect::<Result<_, DatasetError>>()?;
        let mut meta = HashMap::new();
        meta.insert("format".into(), "smg-dataset".into());
        meta.insert("version".into(), FORMAT_VERSION.into());
        meta.insert("fps".into(), "30".into());
        meta.insert(
            "skills".into(),
            Skill::ALL
                .iter()
                .map(|s| s.name())
                .collect::<Vec<_>>()
                .join(","),
        );
        meta.insert(
            "tricks".into(),
            Trick::ALL
                .iter()
                .map(|s| s.name())
                .collect::<Vec<_>>()
                .join(","),
        );
        meta.insert("source".into(), self.source.clone());
        meta.insert(
            "clip_names".into(),
            serde_json::to_string(
                &self
                    .clips
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>(),
            )
            .unwrap_or_default(),
        );
        safetensors::serialize(views, Some(meta))
            .map_err(|e| DatasetError::format("<memory>", e.to_string()))
    }

    /// Writes the dataset to `path`.
    pub fn save(&self, path: &Path) -> Result<(), DatasetError> {
        let bytes = self.to_bytes()?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| DatasetError::Io {
                file: dir.display().to_string(),
                source,
            })?;
        }
        std::fs::write(path, bytes).map_err(|source| DatasetError::Io {
            file: path.display().to_string(),
            source,
        })
    }

    /// Reads and validates a dataset file.
    pub fn load(path: &Path) -> Result<Self, DatasetError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| DatasetError::Io {
            file: file.clone(),
            source,
        })?;
        Dataset::from_bytes(&bytes, &file)
    }

    /// Parses and validates dataset bytes; `file` names the source in errors.
    pub fn from_bytes(bytes: &[u8], file: &str) -> Result<Self, DatasetError> {
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| DatasetError::format(file, e.to_string()))?;
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| DatasetError::format(file, e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        if meta.get("format").map(|s| s.as_str()) != Some("smg-dataset") {
            return Err(DatasetError::format(
                file,
                "metadata `format` is not `smg-dataset` (is this a weights file?)",
            ));
        }
        if let Some(fps) = meta.get("fps") {
            if fps.trim() != "30" {
                let f: f32 = fps.trim().parse().unwrap_or(f32::NAN);
                return Err(DatasetError::FrameRate {
                    file: file.into(),
                    clip: 0,
                    name: "(all clips)".into(),
                    fps: f,
                });
            }
        }
        let names: Vec<String> = meta
            .get("clip_names")
            .and_then(|s| serde_json::from_str(s).ok())
            .unwrap_or_default();
        let tensor = |name: &str,
                      dtype: Dtype,
                      shape: &[Option<usize>]|
         -> Result<(Vec<usize>, &[u8]), DatasetError> {
            let t = st
                .tensor(name)
                .map_err(|_| DatasetError::format(file, format!("missing tensor `{name}`")))?;
            let ok = t.dtype() == dtype
                && t.shape().len() == shape.len()
                && t.shape()
                    .iter()
                    .zip(shape)
                    .all(|(a, b)| b.map(|b| b == *a).unwrap_or(true));
            if !ok {
                let expected = format!(
                    "{:?} ({dtype:?})",
                    shape
                        .iter()
                        .map(|d| d.map(|d| d.to_string()).unwrap_or("_".into()))
                        .collect::<Vec<_>>()
                );
                return Err(DatasetError::Shape {
                    file: file.into(),
                    tensor: name.into(),
                    got: t.shape().to_vec(),
                    dtype: format!("{:?}", t.dtype()),
                    expected,
                });
            }
            Ok((t.shape().to_vec(), t.data()))
        };
        let f32s = |b: &[u8]| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let (shape, raw) = tensor("human_poses", Dtype::F32, &[None, Some(72)])?;
        let n = shape[0];
        let poses = f32s(raw);
        let trans = f32s(tensor("human_trans", Dtype::F32, &[Some(n), Some(3)])?.1);
        let bpos = f32s(tensor("soccer_pos", Dtype::F32, &[Some(n), Some(3)])?.1);
        let bvel = f32s(tensor("soccer_vel", Dtype::F32, &[Some(n), Some(3)])?.1);
        let bori = f32s(tensor("soccer_ori", Dtype::F32, &[Some(n), Some(3)])?.1);
        let contacts = tensor("contacts", Dtype::U8, &[Some(n)])?.1.to_vec();
        let (sshape, sraw) = tensor("clip_start", Dtype::I64, &[None])?;
        let c = sshape[0]
            .checked_sub(1)
            .ok_or_else(|| DatasetError::format(file, "`clip_start` is empty"))?;
        let starts: Vec<i64> = sraw
            .chunks_exact(8)
            .map(|b| i64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
            .collect();
        let skills = tensor("clip_skill", Dtype::U8, &[Some(c)])?.1.to_vec();
        let tricks = tensor("clip_trick", Dtype::U8, &[Some(c)])?.1.to_vec();
        let players: Vec<u32> = tensor("clip_player", Dtype::U32, &[Some(c)])?
            .1
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        let splits = tensor("clip_split", Dtype::U8, &[Some(c)])?.1.to_vec();
        let fps = f32s(tensor("clip_fps", Dtype::F32, &[Some(c)])?.1);
        let bones = f32s(
            tensor(
                "clip_bones",
                Dtype::F32,
                &[Some(c), Some(JOINT_COUNT), Some(3)],
            )?
            .1,
        );
        let stat = |a: &str, b: &str, d: usize| -> Result<NormStats, DatasetError> {
            Ok(NormStats {
                mean: f32s(tensor(a, Dtype::F32, &[Some(d)])?.1),
                std: f32s(tensor(b, Dtype::F32, &[Some(d)])?.1),
            })
        };
        let norm = DatasetNorm {
            motion: stat("norm_motion_mean", "norm_motion_std", FRAME_DIM)?,
            trajectory: stat("norm_traj_mean", "norm_traj_std", TRAJ_DIM)?,
        };
        for (k, v) in norm
            .motion
            .std
            .iter()
            .chain(&norm.trajectory.std)
            .enumerate()
        {
            if !v.is_finite() || *v <= 0.0 {
                return Err(DatasetError::format(
                    file,
                    format!("normalisation std #{k} is {v}, must be positive"),
                ));
            }
        }
        let mut clips = Vec::with_capacity(c);
        let mut split = Vec::with_capacity(c);
        for k in 0..c {
            let name = names.get(k).cloned().unwrap_or_else(|| format!("clip{k}"));
            let (a, b) = (starts[k], starts[k + 1]);
            if a < 0 || b < a || b as usize > n {
                return Err(DatasetError::ClipBounds {
                    file: file.into(),
                    clip: k,
                    start: a,
                    end: b,
                    frames: n,
                });
            }
            if (fps[k] - FPS).abs() > 1e-3 {
                return Err(DatasetError::FrameRate {
                    file: file.into(),
                    clip: k,
                    name,
                    fps: fps[k],
                });
            }
            let label = |kind: &'static str, value: String| DatasetError::UnknownLabel {
                file: file.into(),
                clip: k,
                name: name.clone(),
                kind,
                value,
            };
            let skill = Skill::from_index(skills[k] as usize)
                .ok_or_else(|| label("skill", skills[k].to_string()))?;
            let trick = match tricks[k] {
                255 => None,
                t => Some(
                    Trick::from_index(t as usize).ok_or_else(|| label("trick", t.to_string()))?,
                ),
            };
            split.push(match splits[k] {
                0 => Split::Train,
                1 => Split::Test,
                s => return Err(label("split", s.to_string())),
            });
            let mut offsets = [Vec3::ZERO; JOINT_COUNT];
            for (j, o) in offsets.iter_mut().enumerate() {
                let i = (k * JOINT_COUNT + j) * 3;
                *o = Vec3::new(bones[i], bones[i + 1], bones[i + 2]);
            }
            let mut frames = Vec::with_capacity((b - a) as usize);
            for i in a as usize..b as usize {
                let v3 = |v: &[f32]| Vec3::new(v[i * 3], v[i * 3 + 1], v[i * 3 + 2]);
                let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
                for (j, r) in rotations.iter_mut().enumerate() {
                    let o = i * 72 + j * 3;
                    *r = quat_from_axis_angle(Vec3::new(poses[o], poses[o + 1], poses[o + 2]));
                }
                frames.push(FrameState {
                    pose: Pose {
                        root: v3(&trans),
                        rotations,
                    },
                    ball_position: v3(&bpos),
                    ball_velocity: v3(&bvel),
                    ball_rotation: quat_from_axis_angle(v3(&bori)),
                    contacts: ContactLabels::from_bits(contacts[i]),
                });
            }
            let clip = Clip {
                name,
                player: players[k],
                skill,
                trick,
                skeleton: Skeleton { offsets },
                frames,
            };
            // Validate the raw numbers (NaN survives the axis-angle conversion).
            for (fi, i) in (a as usize..b as usize).enumerate() {
                let check = |field: &str, vals: &[f32]| -> Result<(), DatasetError> {
                    for v in vals {
                        if !v.is_finite() {
                            return Err(DatasetError::NotFinite {
                                file: file.into(),
                                clip: k,
                                name: clip.name.clone(),
                                frame: fi,
                                field: field.into(),
                                value: *v,
                            });
                        }
                    }
                    Ok(())
                };
                check("human_poses", &poses[i * 72..i * 72 + 72])?;
                check("human_trans", &trans[i * 3..i * 3 + 3])?;
                check("soccer_pos", &bpos[i * 3..i * 3 + 3])?;
                check("soccer_vel", &bvel[i * 3..i * 3 + 3])?;
                check("soccer_ori", &bori[i * 3..i * 3 + 3])?;
            }
            validate_clip(&clip, k, file)?;
            clips.push(clip);
        }
        let source = meta.get("source").cloned().unwrap_or_default();
        Ok(Dataset {
            clips,
            split,
            norm,
            source,
        })
    }
}
