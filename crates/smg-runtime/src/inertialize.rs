//! Inertialization (Bollo, GDC 2016/2018): when a new plan replaces the one
//! playing, the difference between them at the switch (offset x0 and its
//! velocity v0) is faded to zero with a quintic over the blend time, so the
//! pose and its velocity stay continuous. Rotations are offset by their
//! rotation vector; positions by their difference.

use glam::{Quat, Vec3};
use smg_core::fk::Pose;
use smg_core::rotation::{quat_from_axis_angle, quat_to_axis_angle};
use smg_core::JOINT_COUNT;

/// Blend time of CAMDM's runtime, seconds.
pub const BLEND_TIME_S: f32 = 0.2;

/// A 1-D quintic decay from (x0, v0) to 0 with zero velocity and
/// acceleration at the end.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Decay {
    x0: f32,
    v0: f32,
    t1: f32,
}

impl Decay {
    fn new(x0: f32, v0: f32, blend: f32) -> Self {
        // A velocity that pushes the offset away from zero would overshoot: drop it.
        let v0 = if x0 * v0 > 0.0 { 0.0 } else { v0 };
        let mut t1 = blend;
        if v0.abs() > 1e-6 {
            t1 = t1.min((-5.0 * x0 / v0).abs().max(1e-3));
        }
        Decay { x0, v0, t1 }
    }

    fn at(&self, t: f32) -> f32 {
        if t >= self.t1 || self.t1 <= 0.0 {
            return 0.0;
        }
        let (x0, v0, t1) = (self.x0, self.v0, self.t1);
        let a = -(6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t1.powi(5));
        let b = (16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t1.powi(4));
        let c = -(12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t1.powi(3));
        ((((a * t + b) * t + c) * t) * t + v0) * t + x0
    }
}

/// A 3-vector offset fading to zero (one quintic per component).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Decay3([Decay; 3]);

impl Decay3 {
    /// Fades `x0` (moving at `v0` per second) to zero within `blend` seconds.
    pub fn new(x0: Vec3, v0: Vec3, blend: f32) -> Self {
        Decay3([
            Decay::new(x0.x, v0.x, blend),
            Decay::new(x0.y, v0.y, blend),
            Decay::new(x0.z, v0.z, blend),
        ])
    }

    /// The offset `t` seconds after the start.
    pub fn at(&self, t: f32) -> Vec3 {
        Vec3::new(self.0[0].at(t), self.0[1].at(t), self.0[2].at(t))
    }
}

/// What a pose and ball look like for blending.
#[derive(Clone, Debug, PartialEq)]
pub struct BlendState {
    /// The body pose.
    pub pose: Pose,
    /// The ball centre.
    pub ball: Vec3,
}

/// The fading offset between the plan that was playing and the new one.
#[derive(Clone, Debug, PartialEq)]
pub struct Inertializer {
    root: Decay3,
    rotations: [Decay3; JOINT_COUNT],
    ball: Decay3,
    elapsed: f32,
}

impl Default for Inertializer {
    fn default() -> Self {
        Inertializer {
            root: Decay3::default(),
            rotations: [Decay3::default(); JOINT_COUNT],
            ball: Decay3::default(),
            elapsed: f32::INFINITY,
        }
    }
}

fn rot_diff(a: Quat, b: Quat) -> Vec3 {
    let d = a * b.inverse();
    quat_to_axis_angle(if d.w < 0.0 { -d } else { d })
}

impl Inertializer {
    /// Starts a transition: `source` / `source_prev` are what would have been
    /// played now and one frame ago, `target` / `target_prev` the new plan's
    /// frames for the same times; `dt` is the frame time.
    pub fn start(
        source: &BlendState,
        source_prev: &BlendState,
        target: &BlendState,
        target_prev: &BlendState,
        dt: f32,
        blend: f32,
    ) -> Self {
        let vel = |now: Vec3, prev: Vec3| (now - prev) / dt;
        let root = Decay3::new(
            source.pose.root - target.pose.root,
            vel(source.pose.root, source_prev.pose.root)
                - vel(target.pose.root, target_prev.pose.root),
            blend,
        );
        let mut rotations = [Decay3::default(); JOINT_COUNT];
        for (j, r) in rotations.iter_mut().enumerate() {
            let x0 = rot_diff(source.pose.rotations[j], target.pose.rotations[j]);
            let x_prev = rot_diff(source_prev.pose.rotations[j], target_prev.pose.rotations[j]);
            *r = Decay3::new(x0, (x0 - x_prev) / dt, blend);
        }
        let ball = Decay3::new(
            source.ball - target.ball,
            vel(source.ball, source_prev.ball) - vel(target.ball, target_prev.ball),
            blend,
        );
        Inertializer {
            root,
            rotations,
            ball,
            elapsed: 0.0,
        }
    }

    /// Whether an offset is still being faded.
    pub fn active(&self) -> bool {
        self.elapsed < BLEND_TIME_S
    }

    /// Drops the ball's offset: from now on the blend shows the plan's own
    /// ball (when the model takes over a ball the simulator had, the offset
    /// was built from a ball nobody saw).
    pub fn clear_ball(&mut self) {
        self.ball = Decay3::default();
    }

    /// Applies the offset at the current time to a target pose and ball, then advances by `dt`.
    pub fn apply(&mut self, target: &BlendState, dt: f32) -> BlendState {
        let out = self.peek(target);
        self.elapsed += dt;
        out
    }

    /// The offset pose at the current time without advancing.
    pub fn peek(&self, target: &BlendState) -> BlendState {
        if !self.elapsed.is_finite() {
            return target.clone();
        }
        let t = self.elapsed;
        let mut pose = target.pose.clone();
        pose.root += self.root.at(t);
        for (j, r) in pose.rotations.iter_mut().enumerate() {
            *r = (quat_from_axis_angle(self.rotations[j].at(t)) * *r).normalize();
        }
        BlendState {
            pose,
            ball: target.ball + self.ball.at(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_starts_at_the_offset_and_ends_at_zero_smoothly() {
        let d = Decay::new(1.0, -2.0, 0.2);
        assert!((d.at(0.0) - 1.0).abs() < 1e-6);
        let h = 1e-4;
        assert!(
            ((d.at(h) - d.at(0.0)) / h + 2.0).abs() < 0.01,
            "initial velocity kept"
        );
        assert!(d.at(0.2).abs() < 1e-6 && d.at(0.1999).abs() < 1e-4);
        assert_eq!(d.at(1.0), 0.0);
    }

    #[test]
    fn transition_is_continuous_at_the_switch() {
        let mut a = Pose::rest(Vec3::new(0.0, 0.9, 0.0));
        a.rotations[4] = Quat::from_rotation_x(0.6);
        let mut b = Pose::rest(Vec3::new(0.05, 0.9, 0.02));
        b.rotations[4] = Quat::from_rotation_x(0.2);
        let s = BlendState {
            pose: a,
            ball: Vec3::new(0.3, 0.11, 0.4),
        };
        let t = BlendState {
            pose: b,
            ball: Vec3::new(0.35, 0.11, 0.4),
        };
        let mut i = Inertializer::start(&s, &s, &t, &t, 1.0 / 30.0, BLEND_TIME_S);
        let first = i.apply(&t, 1.0 / 30.0);
        assert!((first.pose.root - s.pose.root).length() < 1e-5);
        assert!(first.pose.rotations[4].angle_between(s.pose.rotations[4]) < 1e-4);
        assert!((first.ball - s.ball).length() < 1e-5);
        for _ in 0..6 {
            i.apply(&t, 1.0 / 30.0);
        }
        let end = i.apply(&t, 1.0 / 30.0);
        assert!((end.pose.root - t.pose.root).length() < 1e-5 && !i.active());
    }
}
