//! User input: eight arrow directions, a speed that grows with how long a
//! direction is held, the six skills, and the smoothed target velocity that
//! the trajectory stage follows.
//!
//! Axes follow the playground's camera: ArrowRight is world +X, ArrowUp is
//! world −Z (away from the camera), so "up-right" is (+X, −Z).

use glam::Vec2;
use serde::{Deserialize, Serialize};
use smg_core::Skill;

/// One of the eight arrow-key directions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Direction8 {
    /// −Z.
    Up,
    /// +X −Z.
    UpRight,
    /// +X.
    Right,
    /// +X +Z.
    DownRight,
    /// +Z.
    Down,
    /// −X +Z.
    DownLeft,
    /// −X.
    Left,
    /// −X −Z.
    UpLeft,
}

impl Direction8 {
    /// All eight, clockwise from Up.
    pub const ALL: [Direction8; 8] = [
        Direction8::Up,
        Direction8::UpRight,
        Direction8::Right,
        Direction8::DownRight,
        Direction8::Down,
        Direction8::DownLeft,
        Direction8::Left,
        Direction8::UpLeft,
    ];

    /// Unit ground vector (x, z).
    pub fn vector(self) -> Vec2 {
        let i = Direction8::ALL.iter().position(|d| *d == self).unwrap_or(0) as f32;
        let a = i * std::f32::consts::FRAC_PI_4;
        Vec2::new(a.sin(), -a.cos())
    }

    /// The direction of held arrow keys (opposite keys cancel), or `None`.
    pub fn from_keys(up: bool, down: bool, left: bool, right: bool) -> Option<Direction8> {
        let x = right as i32 - left as i32;
        let z = down as i32 - up as i32;
        Direction8::from_vector(Vec2::new(x as f32, z as f32))
    }

    /// The nearest of the eight directions to a ground vector (a gamepad
    /// stick), or `None` for a vector shorter than 0.2.
    pub fn from_vector(v: Vec2) -> Option<Direction8> {
        if !v.is_finite() || v.length() < 0.2 {
            return None;
        }
        let a = v.x.atan2(-v.y);
        let i = ((a / std::f32::consts::FRAC_PI_4).round() as i32).rem_euclid(8) as usize;
        Some(Direction8::ALL[i])
    }
}

/// How speed grows with hold time: `min + (max − min)(1 − e^(−h/τ))`, from
/// the first frame a direction is held; it resets when the keys are released.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeedCurve {
    /// Speed on the first frame of a press, m/s.
    pub min: f32,
    /// Speed after a long hold (a sprint), m/s.
    pub max: f32,
    /// Time constant τ, seconds (95 % of `max` after 3τ).
    pub tau: f32,
}

impl SpeedCurve {
    /// Speed after holding for `held` seconds.
    pub fn speed(&self, held: f32) -> f32 {
        let h = held.clamp(0.0, 60.0);
        self.min + (self.max - self.min) * (1.0 - (-h / self.tau.max(1e-3)).exp())
    }

    /// The curve of a skill, from the speed ranges in the training data:
    /// dribbling 1.2 → 5.5 m/s, off-the-ball runs 1.2 → 6 m/s, tricks and
    /// standing turn on the spot (≤ 1.5 m/s), shots run up at 1.5 → 3.5 m/s,
    /// celebrations run at up to 4 m/s.
    pub fn for_skill(skill: Skill) -> SpeedCurve {
        let (min, max) = match skill {
            Skill::Dribble => (1.2, 5.5),
            Skill::Trick => (0.4, 1.5),
            Skill::Shoot => (1.5, 3.5),
            Skill::Stand => (0.0, 0.6),
            Skill::Celebrate => (1.0, 4.0),
            Skill::Move => (1.2, 6.0),
        };
        SpeedCurve { min, max, tau: 1.0 }
    }
}

/// What the user asks for on one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControlInput {
    /// The held direction, if any.
    pub direction: Option<Direction8>,
    /// The selected skill.
    pub skill: Skill,
}

impl Default for ControlInput {
    fn default() -> Self {
        ControlInput {
            direction: None,
            skill: Skill::Stand,
        }
    }
}

/// CAMDM's target-velocity smoothing: each frame the velocity moves a
/// fraction `gain` of the way to the command, and at least `decay` × the
/// command's top speed (so it settles in finite time); its direction turns by
/// at most `max_turn_deg_per_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Smoothing {
    /// Fraction of the gap closed per frame (0.112).
    pub gain: f32,
    /// Minimum speed change per frame, as a fraction of the command speed or 1 m/s (0.017).
    pub decay: f32,
    /// Largest turn of the velocity direction, degrees per second (270: a
    /// 90° cut in a third of a second; CAMDM's runtime turned at 145, which
    /// put 1–2 frames on every turn's response: docs/runtime.md,
    /// "Answering a change of arrows").
    pub max_turn_deg_per_s: f32,
}

impl Default for Smoothing {
    fn default() -> Self {
        Smoothing {
            gain: 0.112,
            decay: 0.017,
            max_turn_deg_per_s: 270.0,
        }
    }
}

/// Tracks hold time and the smoothed target velocity from per-frame input.
#[derive(Clone, Debug, PartialEq)]
pub struct InputState {
    /// Smoothing parameters.
    pub smoothing: Smoothing,
    held: f32,
    last: Option<Direction8>,
    skill: Skill,
    command: Vec2,
    velocity: Vec2,
}

impl Default for InputState {
    fn default() -> Self {
        InputState {
            smoothing: Smoothing::default(),
            held: 0.0,
            last: None,
            skill: Skill::Stand,
            command: Vec2::ZERO,
            velocity: Vec2::ZERO,
        }
    }
}

impl InputState {
    /// Advances by one frame of `dt` seconds with the user's current input.
    pub fn update(&mut self, input: &ControlInput, dt: f32) {
        let dt = if dt.is_finite() {
            dt.clamp(0.0, 0.25)
        } else {
            0.0
        };
        self.skill = input.skill;
        match input.direction {
            Some(d) => {
                // Holding any direction keeps the hold time (changing
                // direction at speed does not drop back to a jog).
                self.held = if self.last.is_some() {
                    (self.held + dt).min(60.0)
                } else {
                    0.0
                };
                self.command = d.vector() * SpeedCurve::for_skill(input.skill).speed(self.held);
            }
            None => {
                self.held = 0.0;
                self.command = Vec2::ZERO;
            }
        }
        self.last = input.direction;
        self.velocity = self.smooth_step(self.velocity, self.command, dt);
    }

    fn smooth_step(&self, v: Vec2, target: Vec2, dt: f32) -> Vec2 {
        let s = &self.smoothing;
        let frames = dt * smg_core::FPS;
        let (speed, want) = (v.length(), target.length());
        let step_min = s.decay * want.max(1.0) * frames;
        let gap = want - speed;
        let change = gap * (1.0 - (1.0 - s.gain).powf(frames));
        let change = if gap.abs() <= step_min {
            gap
        } else {
            change.signum() * change.abs().max(step_min)
        };
        let new_speed = (speed + change).max(0.0);
        let dir_now = if speed > 1e-3 {
            v / speed
        } else if want > 1e-3 {
            target / want
        } else {
            return Vec2::ZERO;
        };
        let dir_want = if want > 1e-3 { target / want } else { dir_now };
        let max_turn = s.max_turn_deg_per_s.to_radians() * dt;
        let angle = dir_now.angle_to(dir_want);
        let turn = angle.clamp(-max_turn, max_turn);
        let dir = Vec2::from_angle(turn).rotate(dir_now);
        dir * new_speed
    }

    /// The smoothed target velocity after each of the next `frames` frames
    /// of `dt` seconds if `input` stays as it is (world x/z, m/s): where the
    /// smoothing is taking the velocity, so a plan made the frame a key goes
    /// down already holds the whole turn.
    pub fn preview_velocities(&self, input: &ControlInput, frames: usize, dt: f32) -> Vec<Vec2> {
        let mut state = self.clone();
        (0..frames)
            .map(|_| {
                state.update(input, dt);
                state.velocity
            })
            .collect()
    }

    /// Turns the smoothed velocity to `heading` (a ground direction, x/z)
    /// when that lies nearer the commanded direction, keeping its speed:
    /// once the controller has turned the played motion faster than the
    /// smoothing turns (`crate::steer`), the trajectory asked for starts
    /// from where the player is headed rather than swinging back.
    pub fn catch_up_heading(&mut self, heading: Vec2) {
        let (speed, want) = (self.velocity.length(), self.command.length());
        if speed < 1e-3 || want < 1e-3 || !heading.is_finite() || heading.length() < 1e-3 {
            return;
        }
        let (h, c) = (heading.normalize(), self.command / want);
        if h.angle_to(c).abs() < (self.velocity / speed).angle_to(c).abs() {
            self.velocity = h * speed;
        }
    }

    /// The commanded velocity (unsmoothed), world x/z, m/s.
    pub fn command(&self) -> Vec2 {
        self.command
    }

    /// The smoothed target velocity, world x/z, m/s.
    pub fn velocity(&self) -> Vec2 {
        self.velocity
    }

    /// The selected skill.
    pub fn skill(&self) -> Skill {
        self.skill
    }

    /// Seconds the current direction has been held.
    pub fn held(&self) -> f32 {
        self.held
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrows_map_to_the_documented_axes() {
        assert!((Direction8::Right.vector() - Vec2::new(1.0, 0.0)).length() < 1e-6);
        assert!((Direction8::Up.vector() - Vec2::new(0.0, -1.0)).length() < 1e-6);
        assert_eq!(
            Direction8::from_keys(true, false, false, true),
            Some(Direction8::UpRight)
        );
        assert_eq!(Direction8::from_keys(true, true, false, false), None);
        for d in Direction8::ALL {
            assert_eq!(Direction8::from_vector(d.vector() * 0.7), Some(d));
        }
        assert_eq!(Direction8::from_vector(Vec2::new(f32::NAN, 0.0)), None);
    }

    #[test]
    fn speed_grows_with_hold_time_and_saturates() {
        let c = SpeedCurve::for_skill(Skill::Dribble);
        assert_eq!(c.speed(0.0), 1.2);
        assert!(c.speed(1.0) > 2.5 && c.speed(1.0) < 4.5);
        assert!((c.speed(3600.0) - 5.5).abs() < 1e-4);
        assert!(c.speed(f32::INFINITY).is_finite());
    }

    #[test]
    fn smoothed_velocity_follows_turns_at_a_bounded_rate_and_stops() {
        let mut s = InputState::default();
        let right = ControlInput {
            direction: Some(Direction8::Right),
            skill: Skill::Dribble,
        };
        for _ in 0..90 {
            s.update(&right, 1.0 / 30.0);
        }
        assert!(s.velocity().x > 3.0, "{:?}", s.velocity());
        let left = ControlInput {
            direction: Some(Direction8::Left),
            skill: Skill::Dribble,
        };
        let mut prev = s.velocity();
        for _ in 0..30 {
            s.update(&left, 1.0 / 30.0);
            let v = s.velocity();
            if v.length() > 0.1 && prev.length() > 0.1 {
                assert!(
                    prev.angle_to(v).abs().to_degrees()
                        <= Smoothing::default().max_turn_deg_per_s / 30.0 + 1e-3
                );
            }
            prev = v;
        }
        let idle = ControlInput {
            direction: None,
            skill: Skill::Dribble,
        };
        for _ in 0..120 {
            s.update(&idle, 1.0 / 30.0);
        }
        assert_eq!(s.velocity(), Vec2::ZERO);
    }

    /// Two seconds of dribbling up, and the input that turns right.
    fn dribbling_up() -> (InputState, ControlInput) {
        let mut state = InputState::default();
        let up = ControlInput {
            direction: Some(Direction8::Up),
            skill: Skill::Dribble,
        };
        for _ in 0..60 {
            state.update(&up, 1.0 / 30.0);
        }
        let right = ControlInput {
            direction: Some(Direction8::Right),
            ..up
        };
        (state, right)
    }

    #[test]
    fn the_preview_is_the_velocity_the_next_frames_will_have() {
        let (mut state, right) = dribbling_up();
        let preview = state.preview_velocities(&right, 45, 1.0 / 30.0);
        assert_eq!(preview.len(), 45);
        let before = state.velocity();
        for v in &preview {
            state.update(&right, 1.0 / 30.0);
            assert_eq!(*v, state.velocity());
        }
        // The preview turns from up towards right at the bounded rate.
        let turned = before.angle_to(preview[44]).to_degrees().abs();
        assert!(turned > 80.0, "turned {turned}°");
        let first = before.angle_to(preview[0]).to_degrees().abs();
        let per_frame = Smoothing::default().max_turn_deg_per_s / 30.0;
        assert!(first <= per_frame + 1e-3, "first frame turned {first}°");
    }

    #[test]
    fn holding_for_minutes_stays_finite() {
        let mut s = InputState::default();
        let hold = ControlInput {
            direction: Some(Direction8::Down),
            skill: Skill::Move,
        };
        for _ in 0..30 * 600 {
            s.update(&hold, 1.0 / 30.0);
        }
        assert!(s.velocity().is_finite() && (s.velocity().length() - 6.0).abs() < 0.01);
        assert!(s.held() <= 60.0);
    }

    #[test]
    fn the_smoothing_catches_up_with_a_heading_nearer_the_command_only() {
        let (mut s, right) = dribbling_up();
        s.update(&right, 1.0 / 30.0);
        let speed = s.velocity().length();
        // Further from the command than the smoothing: ignored.
        let before = s.velocity();
        s.catch_up_heading(Vec2::new(-1.0, -1.0));
        assert_eq!(s.velocity(), before);
        // Nearer: taken, at the same speed.
        s.catch_up_heading(Vec2::new(1.0, -1.0));
        let v = s.velocity();
        assert!((v.length() - speed).abs() < 1e-5);
        assert!((v.normalize() - Vec2::new(1.0, -1.0).normalize()).length() < 1e-5);
        s.catch_up_heading(Vec2::new(f32::NAN, 0.0));
        assert_eq!(s.velocity(), v);
    }
}
