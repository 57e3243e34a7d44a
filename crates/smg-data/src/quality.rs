//! Quality measures of motion clips: foot sliding (the paper's metric and the
//! stance-label version), ground penetration, agreement of contact labels
//! with the official threshold rule, and ball velocity changes that no foot
//! or ground explains.

use crate::clip::Clip;
use glam::Vec3;
use smg_core::contact::ContactThresholds;
use smg_core::skeleton::joint::{L_FOOT, R_FOOT};
use smg_core::{BALL_RADIUS, FPS};

/// Toe height under which the paper's foot-sliding metric counts a toe as in contact.
pub const SLIDE_TOE_HEIGHT: f32 = 0.05;

fn xz(v: Vec3) -> glam::Vec2 {
    glam::Vec2::new(v.x, v.z)
}

/// Sums for the paper's foot-sliding metric over one clip: (toe slide sum,
/// contact toe-frames, root displacement sum, root frames). Combine several
/// clips by adding the sums, then [`FootSlideSums::value`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootSlideSums {
    /// Σ horizontal toe displacement over contact frames, m.
    pub slide: f64,
    /// Number of toe contact frames.
    pub contact_frames: usize,
    /// Σ horizontal root displacement, m.
    pub root: f64,
    /// Number of root displacement frames.
    pub root_frames: usize,
}

impl FootSlideSums {
    /// Adds another clip's sums.
    pub fn add(&mut self, o: &FootSlideSums) {
        self.slide += o.slide;
        self.contact_frames += o.contact_frames;
        self.root += o.root;
        self.root_frames += o.root_frames;
    }

    /// Mean toe displacement per contact frame / mean root displacement per frame.
    pub fn value(&self) -> f64 {
        if self.contact_frames == 0 || self.root_frames == 0 {
            return 0.0;
        }
        let toe = self.slide / self.contact_frames as f64;
        let root = (self.root / self.root_frames as f64).max(1e-4);
        toe / root
    }

    /// Mean toe displacement per contact frame, in cm.
    pub fn toe_cm_per_frame(&self) -> f64 {
        if self.contact_frames == 0 {
            0.0
        } else {
            100.0 * self.slide / self.contact_frames as f64
        }
    }
}

/// The paper's (CAMDM's) foot sliding over joint positions: toes count as in
/// contact when below [`SLIDE_TOE_HEIGHT`] in both frames.
pub fn foot_slide_sums(positions: &[[Vec3; 24]]) -> FootSlideSums {
    let mut s = FootSlideSums::default();
    for w in positions.windows(2) {
        s.root += (xz(w[1][0]) - xz(w[0][0])).length() as f64;
        s.root_frames += 1;
        for j in [L_FOOT, R_FOOT] {
            if w[0][j].y < SLIDE_TOE_HEIGHT && w[1][j].y < SLIDE_TOE_HEIGHT {
                s.slide += (xz(w[1][j]) - xz(w[0][j])).length() as f64;
                s.contact_frames += 1;
            }
        }
    }
    s
}

/// Quality summary of one clip.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ClipQuality {
    /// Paper foot-sliding sums.
    pub slide: FootSlideSums,
    /// Largest displacement of a toe between two frames labelled in ground contact, m.
    pub max_stance_slide: f32,
    /// Toe-contact frame pairs whose toe moves more than 1 cm.
    pub stance_slips: usize,
    /// Toe-contact frame pairs.
    pub stance_pairs: usize,
    /// Mean displacement of toes labelled in ground contact, m per frame.
    pub mean_stance_slide: f32,
    /// Deepest joint below the ground (0 if none), m.
    pub penetration: f32,
    /// Per contact slot: share of frames where the event label equals the threshold rule.
    pub agreement: [f32; 6],
    /// Ball-contact frames (event labels).
    pub ball_contact_frames: usize,
    /// Ball-contact events whose foot is within 0.15 m of the ball.
    pub ball_contacts_within_reach: usize,
    /// Frames where the ball's velocity jumps (> 2 m/s² horizontally) with no touch, hold or bounce near.
    pub unexplained_ball_changes: usize,
    /// Frames.
    pub frames: usize,
}

/// Measures one clip.
pub fn measure(clip: &Clip) -> ClipQuality {
    let poses = clip.global_poses();
    let pos: Vec<[Vec3; 24]> = poses.iter().map(|g| g.positions).collect();
    let mut q = ClipQuality {
        slide: foot_slide_sums(&pos),
        frames: clip.len(),
        ..Default::default()
    };
    let mut stance = Vec::new();
    for i in 1..clip.len() {
        let (a, b) = (&clip.frames[i - 1].contacts, &clip.frames[i].contacts);
        for (k, j) in [(2, L_FOOT), (3, R_FOOT)] {
            if a.ground[k] && b.ground[k] {
                stance.push((xz(pos[i][j]) - xz(pos[i - 1][j])).length());
            }
        }
    }
    q.max_stance_slide = stance.iter().copied().fold(0.0, f32::max);
    q.stance_slips = stance.iter().filter(|d| **d > 0.01).count();
    q.stance_pairs = stance.len();
    q.mean_stance_slide = if stance.is_empty() {
        0.0
    } else {
        stance.iter().sum::<f32>() / stance.len() as f32
    };
    q.penetration = pos
        .iter()
        .flat_map(|p| p.iter())
        .map(|p| (-p.y).max(0.0))
        .fold(0.0, f32::max);
    let has_ball = clip.skill.has_ball();
    let balls: Vec<Option<Vec3>> = clip
        .frames
        .iter()
        .map(|f| has_ball.then_some(f.ball_position))
        .collect();
    let rule = ContactThresholds::default().label_sequence(&pos, &balls);
    let mut agree = [0usize; 6];
    for (f, r) in clip.frames.iter().zip(&rule) {
        let (e, r) = (f.contacts.to_array(), r.to_array());
        for k in 0..6 {
            if (e[k] > 0.5) == (r[k] > 0.5) {
                agree[k] += 1;
            }
        }
    }
    let n = clip.len().max(1) as f32;
    q.agreement = agree.map(|a| a as f32 / n);
    for (i, f) in clip.frames.iter().enumerate() {
        for (k, j) in [(0, L_FOOT), (1, R_FOOT)] {
            if f.contacts.ball[k] {
                q.ball_contact_frames += 1;
                if (pos[i][j] - f.ball_position).length() < 0.15 + 1e-3 {
                    q.ball_contacts_within_reach += 1;
                }
            }
        }
    }
    // Ball velocity changes the simulator does not explain: from each frame's
    // state, one free step of the physics must give the next frame's velocity
    // unless a foot touches the ball or it meets the ground around then.
    let params = smg_physics::BallParams::grass();
    for i in 0..clip.len().saturating_sub(1) {
        let (a, b) = (&clip.frames[i], &clip.frames[i + 1]);
        let on_ground = a.ball_position.y <= params.radius + 1e-3;
        let spin = if on_ground {
            smg_physics::rolling_spin(a.ball_velocity, params.radius)
        } else {
            Vec3::ZERO
        };
        let mut sim = smg_physics::BallSim::new(
            params,
            smg_physics::BallState {
                position: a.ball_position,
                velocity: a.ball_velocity,
                spin,
                rotation: a.ball_rotation,
            },
        );
        sim.advance(1.0 / FPS);
        let dv = b.ball_velocity - sim.state.velocity;
        if glam::Vec2::new(dv.x, dv.z).length() <= 0.25 {
            continue;
        }
        let window = i.saturating_sub(1)..(i + 3).min(clip.len());
        let touched = window.clone().any(|k| clip.frames[k].contacts.any_ball());
        // Landing: the ground's normal and friction impulses (and the slip
        // after a bounce, whose spin the frames do not store) act for a while.
        let landing = (i.saturating_sub(15)..(i + 3).min(clip.len()))
            .any(|k| clip.frames[k].ball_position.y > BALL_RADIUS + 0.02);
        let grounded = landing
            && window
                .clone()
                .any(|k| clip.frames[k].ball_position.y <= BALL_RADIUS + 0.02);
        if !touched && !grounded {
            q.unexplained_ball_changes += 1;
        }
    }
    q
}
