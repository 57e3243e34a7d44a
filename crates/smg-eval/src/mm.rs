//! A motion-matching controller in the style of Daniel Holden's open demo,
//! over the same training clips, behind the same interface as the diffusion
//! planner: it turns a [`PlanRequest`] into a [`Plan`], so the controller's
//! replanning, inertialization, ball handoff and recording are shared.
//!
//! Features per database frame, in that frame's ground frame: left/right
//! toe positions (weight 0.75) and velocities (1), hip velocity (1), future
//! ground positions (1) and facing directions (1.5) 10, 20 and 30 frames
//! ahead. Each group is normalised by its mean and its average standard
//! deviation. The search is brute force over the frames of the requested
//! skill's clips, run at every replan (every 3 frames = 0.1 s).

use glam::{Vec2, Vec3};
use smg_core::frame::BallEstimate;
use smg_core::skeleton::joint;
use smg_core::trajectory::TrajSample;
use smg_core::{forward_kinematics, GroundFrame, Skeleton, Skill, FPS, JOINT_COUNT};
use smg_data::clip::Clip;
use smg_runtime::hfte::target_yaw;
use smg_runtime::plan::{Plan, PlanTimings, PlannedFrame};
use smg_runtime::PlanRequest;

const HORIZONS: [usize; 3] = [10, 20, 30];
/// Feature length.
pub const DIM: usize = 6 + 6 + 3 + 6 + 6;
const GROUPS: [(usize, usize, f32); 5] = [
    (0, 6, 0.75),
    (6, 12, 1.0),
    (12, 15, 1.0),
    (15, 21, 1.0),
    (21, 27, 1.5),
];
/// Frames a match must have after it.
pub const MIN_FUTURE: usize = 31;

struct Entry {
    clip: usize,
    frame: usize,
}

/// The matcher: the database, its normalised features and the skeleton.
pub struct MotionMatcher {
    clips: Vec<Clip>,
    entries: Vec<Entry>,
    skills: Vec<Skill>,
    features: Vec<[f32; DIM]>,
    mean: [f32; DIM],
    scale: [f32; DIM],
    skeleton: Skeleton,
}

/// Pose features (toes, hip velocity) from two consecutive frames' joints, in `frame`.
fn pose_features(
    now: &[Vec3; JOINT_COUNT],
    prev: &[Vec3; JOINT_COUNT],
    frame: &GroundFrame,
    out: &mut [f32; DIM],
) {
    for (k, j) in [joint::L_FOOT, joint::R_FOOT].into_iter().enumerate() {
        let p = frame.to_local_point(now[j]);
        let v = frame.to_local_vector((now[j] - prev[j]) * FPS);
        out[k * 3..k * 3 + 3].copy_from_slice(&p.to_array());
        out[6 + k * 3..6 + k * 3 + 3].copy_from_slice(&v.to_array());
    }
    out[12..15].copy_from_slice(&frame.to_local_vector((now[0] - prev[0]) * FPS).to_array());
}

impl MotionMatcher {
    /// Builds the database from clips (the training split) and normalises the features.
    pub fn new(clips: Vec<Clip>) -> Self {
        let skeleton = Skeleton::reference();
        let mut entries = Vec::new();
        let mut features = Vec::new();
        let mut skills = Vec::new();
        for (c, clip) in clips.iter().enumerate() {
            let joints: Vec<_> = clip
                .frames
                .iter()
                .map(|f| forward_kinematics(&skeleton, &f.pose).positions)
                .collect();
            for i in 1..clip.len().saturating_sub(MIN_FUTURE) {
                let frame = GroundFrame::from_root(
                    clip.frames[i].pose.root,
                    clip.frames[i].pose.rotations[0],
                );
                let mut f = [0.0f32; DIM];
                pose_features(&joints[i], &joints[i - 1], &frame, &mut f);
                for (h, &d) in HORIZONS.iter().enumerate() {
                    let g = frame.to_local_frame(&GroundFrame::from_root(
                        clip.frames[i + d].pose.root,
                        clip.frames[i + d].pose.rotations[0],
                    ));
                    f[15 + h * 2..15 + h * 2 + 2].copy_from_slice(&[g.origin.x, g.origin.y]);
                    f[21 + h * 2..21 + h * 2 + 2].copy_from_slice(&[g.yaw.sin(), g.yaw.cos()]);
                }
                entries.push(Entry { clip: c, frame: i });
                features.push(f);
                skills.push(clip.skill);
            }
        }
        let n = features.len().max(1) as f32;
        let mut mean = [0.0f32; DIM];
        for f in &features {
            for k in 0..DIM {
                mean[k] += f[k] / n;
            }
        }
        let mut scale = [1.0f32; DIM];
        for &(a, b, w) in &GROUPS {
            let mut sd = 0.0f32;
            for k in a..b {
                let var = features
                    .iter()
                    .map(|f| (f[k] - mean[k]).powi(2))
                    .sum::<f32>()
                    / n;
                sd += var.sqrt() / (b - a) as f32;
            }
            for s in scale.iter_mut().take(b).skip(a) {
                *s = w / sd.max(1e-4);
            }
        }
        for f in features.iter_mut() {
            for k in 0..DIM {
                f[k] = (f[k] - mean[k]) * scale[k];
            }
        }
        MotionMatcher {
            clips,
            entries,
            skills,
            features,
            mean,
            scale,
            skeleton,
        }
    }

    /// Database frames.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the database is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The skeleton poses are played on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The query of a request: pose features from its last two played frames,
    /// trajectory features from its target velocity.
    pub fn query(&self, req: &PlanRequest) -> [f32; DIM] {
        let n = req.past.len();
        let (now, prev) = (&req.past[n - 1], &req.past[n.saturating_sub(2)]);
        let frame = GroundFrame::from_root(now.pose.root, now.pose.rotations[0]);
        let jn = forward_kinematics(&self.skeleton, &now.pose).positions;
        let jp = forward_kinematics(&self.skeleton, &prev.pose).positions;
        let mut q = [0.0f32; DIM];
        pose_features(&jn, &jp, &frame, &mut q);
        let v = frame.to_local_vector(Vec3::new(req.target_velocity.x, 0.0, req.target_velocity.y));
        let v = Vec2::new(v.x, v.z);
        let yaw = target_yaw(v, 0.0);
        for (h, &d) in HORIZONS.iter().enumerate() {
            let p = v * (d as f32 / FPS);
            let turn = (d as f32 / 15.0).min(1.0);
            q[15 + h * 2..15 + h * 2 + 2].copy_from_slice(&[p.x, p.y]);
            q[21 + h * 2..21 + h * 2 + 2]
                .copy_from_slice(&[(yaw * turn).sin(), (yaw * turn).cos()]);
        }
        for k in 0..DIM {
            q[k] = (q[k] - self.mean[k]) * self.scale[k];
        }
        q
    }

    /// The best database frame for a query among the skill's frames (any skill if it has none).
    pub fn search(&self, q: &[f32; DIM], skill: Skill) -> Option<usize> {
        let mut best: Option<(usize, f32)> = None;
        let any = !self.skills.contains(&skill);
        for (i, f) in self.features.iter().enumerate() {
            if !any && self.skills[i] != skill {
                continue;
            }
            let mut d = 0.0f32;
            for k in 0..DIM {
                d += (f[k] - q[k]) * (f[k] - q[k]);
                if best.is_some_and(|(_, b)| d >= b) {
                    break;
                }
            }
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((i, d));
            }
        }
        best.map(|(i, _)| i)
    }

    /// A plan: the frames after the best match, moved so the match lies on the last played frame.
    pub fn plan(&self, req: &PlanRequest) -> Option<Plan> {
        let t0 = std::time::Instant::now();
        let q = self.query(req);
        let e = &self.entries[self.search(&q, req.skill)?];
        let clip = &self.clips[e.clip];
        let last = req.past.last()?;
        let here = GroundFrame::from_root(last.pose.root, last.pose.rotations[0]);
        let there = GroundFrame::from_root(
            clip.frames[e.frame].pose.root,
            clip.frames[e.frame].pose.rotations[0],
        );
        let has_ball = req.skill.has_ball() && clip.skill.has_ball();
        let frames: Vec<PlannedFrame> = clip.frames[e.frame + 1..(e.frame + 46).min(clip.len())]
            .iter()
            .map(|f| {
                let mut pose = f.pose.clone();
                pose.root = here.to_world_point(there.to_local_point(f.pose.root));
                pose.rotations[0] =
                    here.to_world_rotation(there.to_local_rotation(f.pose.rotations[0]));
                let w = smg_core::frame::control_weight(f.pose.root, f.ball_position);
                let ball = if has_ball && w > 0.0 {
                    BallEstimate::Controlled {
                        position: here.to_world_point(there.to_local_point(f.ball_position)),
                    }
                } else {
                    BallEstimate::Free
                };
                PlannedFrame {
                    pose,
                    ball,
                    ball_velocity: here.to_world_vector(there.to_local_vector(f.ball_velocity)),
                    ball_rotation: f.ball_rotation,
                    control_weight: if has_ball { w } else { 0.0 },
                }
            })
            .collect();
        let trajectory = frames
            .iter()
            .map(|f| {
                TrajSample::from_frame(&GroundFrame::from_root(f.pose.root, f.pose.rotations[0]))
            })
            .collect();
        let ms = t0.elapsed().as_secs_f64() * 1000.0;
        Some(Plan {
            first_frame: req.first_frame,
            frames,
            trajectory,
            timings: PlanTimings {
                total_ms: ms,
                ..Default::default()
            },
        })
    }
}
