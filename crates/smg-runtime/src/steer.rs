//! Steering a stale plan: from the moment the arrows change until a plan made
//! with the new input arrives, the frames still come from a plan made with
//! the old one. Rather than play them as they are (the player runs on for a
//! replan, then turns), the controller turns what is left of that plan about
//! the frame being played, a little every frame, towards the arrows'
//! direction: the turn starts on the next frame, and the next plan starts
//! from a past that already bends (the input smoothing is brought up to the
//! played heading, `InputState::catch_up_heading`). Holden's motion matching
//! adjusts the animated root towards the simulated one the same way.

use crate::plan::Plan;
use glam::{Quat, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use smg_core::frame::BallEstimate;
use smg_core::rotation::wrap_angle;

/// How a stale plan is steered. Each field's default is given in its doc comment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SteerOptions {
    /// Whether stale plans are steered at all. Default on.
    pub enabled: bool,
    /// The fastest the plan is turned, degrees per second. Default 300.
    pub max_rate_deg_per_s: f32,
    /// The most one stale plan is turned in all, degrees (a reversal is the
    /// model's to make: a turn on the spot, not a drift). Default 90.
    pub max_total_deg: f32,
    /// Neither the plan nor the target moving faster than this: no steering
    /// (a standing player must start walking from a plan), m/s. Default 0.6.
    pub min_speed_mps: f32,
    /// Frames ahead over which the plan's own direction of travel is measured. Default 4.
    pub lookahead_frames: usize,
}

impl Default for SteerOptions {
    fn default() -> Self {
        SteerOptions {
            enabled: true,
            max_rate_deg_per_s: 300.0,
            max_total_deg: 90.0,
            min_speed_mps: 0.6,
            lookahead_frames: 4,
        }
    }
}

/// The plan's horizontal velocity over `lookahead` frames from frame `i`, m/s.
pub fn plan_velocity(plan: &Plan, i: usize, lookahead: usize, dt_s: f32) -> Option<Vec2> {
    let a = plan.frames.get(i)?.pose.root;
    let j = (i + lookahead.max(1)).min(plan.frames.len().checked_sub(1)?);
    if j <= i {
        return None;
    }
    let b = plan.frames[j].pose.root;
    Some(Vec2::new(b.x - a.x, b.z - a.z) / ((j - i) as f32 * dt_s))
}

/// The yaw to turn the plan by this frame (radians, counter-clockwise seen
/// from above, as `Quat::from_rotation_y`): the angle from the plan's
/// direction of travel to the target's, at most `max_step_rad` either way;
/// 0 when either moves slower than `min_speed_mps`.
pub fn steer_yaw(
    plan_velocity: Vec2,
    target_velocity: Vec2,
    min_speed_mps: f32,
    max_step_rad: f32,
) -> f32 {
    if plan_velocity.length() < min_speed_mps || target_velocity.length() < min_speed_mps {
        return 0.0;
    }
    // glam's rotation about +y maps (x, z) = (0, 1) to (sin θ, cos θ).
    let from = plan_velocity.x.atan2(plan_velocity.y);
    let to = target_velocity.x.atan2(target_velocity.y);
    wrap_angle(to - from).clamp(-max_step_rad, max_step_rad)
}

/// Turns the plan's frames from `from` on (and the trajectory samples from
/// the same index) by `yaw_rad` about `pivot`: roots, facings, the
/// controlled ball, its velocity and its orientation.
pub fn rotate_plan(plan: &mut Plan, from: usize, pivot: Vec3, yaw_rad: f32) {
    if yaw_rad == 0.0 {
        return;
    }
    let q = Quat::from_rotation_y(yaw_rad);
    let about = |p: Vec3| pivot + q * (p - pivot);
    for f in plan.frames.iter_mut().skip(from) {
        f.pose.root = about(f.pose.root);
        f.pose.rotations[0] = (q * f.pose.rotations[0]).normalize();
        if let BallEstimate::Controlled { position } = &mut f.ball {
            *position = about(*position);
        }
        f.ball_velocity = q * f.ball_velocity;
        f.ball_rotation = (q * f.ball_rotation).normalize();
    }
    for t in plan.trajectory.iter_mut().skip(from) {
        let p = about(Vec3::new(t.position.x, 0.0, t.position.y));
        t.position = Vec2::new(p.x, p.z);
        t.yaw += yaw_rad;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{PlanTimings, PlannedFrame};
    use smg_core::fk::Pose;
    use smg_core::trajectory::TrajSample;

    const DT: f32 = 1.0 / 30.0;

    /// A plan running straight along +z at `speed` m/s.
    fn straight(speed: f32) -> Plan {
        let frames = (0..45)
            .map(|i| PlannedFrame {
                pose: Pose::rest(Vec3::new(0.0, 0.9, i as f32 * speed * DT)),
                ball: BallEstimate::Controlled {
                    position: Vec3::new(0.0, 0.11, i as f32 * speed * DT + 0.4),
                },
                ball_velocity: Vec3::new(0.0, 0.0, speed),
                ball_rotation: Quat::IDENTITY,
                control_weight: 1.0,
            })
            .collect();
        Plan {
            first_frame: 0,
            frames,
            trajectory: (0..45)
                .map(|i| TrajSample {
                    position: Vec2::new(0.0, i as f32 * speed * DT),
                    yaw: 0.0,
                })
                .collect(),
            timings: PlanTimings::default(),
        }
    }

    #[test]
    fn the_yaw_turns_towards_the_target_and_is_limited() {
        let max = 8f32.to_radians();
        let ahead = Vec2::new(0.0, 4.0);
        // +x seen from +z is a turn counter-clockwise about +y.
        assert!((steer_yaw(ahead, Vec2::new(4.0, 0.0), 0.6, max) - max).abs() < 1e-6);
        assert!((steer_yaw(ahead, Vec2::new(-4.0, 0.0), 0.6, max) + max).abs() < 1e-6);
        let small = steer_yaw(ahead, Vec2::new(0.1, 4.0), 0.6, max);
        assert!((small - 0.1f32.atan2(4.0)).abs() < 1e-5);
        assert_eq!(
            steer_yaw(Vec2::new(0.0, 0.3), Vec2::new(4.0, 0.0), 0.6, max),
            0.0
        );
        assert_eq!(steer_yaw(ahead, Vec2::ZERO, 0.6, max), 0.0);
        // Straight behind: the shortest way round, limited.
        assert!(steer_yaw(ahead, Vec2::new(0.0, -4.0), 0.6, max).abs() <= max);
    }

    #[test]
    fn rotating_a_plan_turns_its_travel_and_keeps_the_pivot_frame_in_place() {
        let mut plan = straight(4.0);
        let pivot = plan.frames[10].pose.root;
        let yaw = 90f32.to_radians();
        rotate_plan(&mut plan, 10, pivot, yaw);
        assert_eq!(
            plan.frames[9],
            straight(4.0).frames[9],
            "frames before stay"
        );
        assert!((plan.frames[10].pose.root - pivot).length() < 1e-6);
        let v = plan_velocity(&plan, 10, 4, DT).expect("a velocity");
        // Travel along +z turned 90° about +y runs along +x.
        assert!((v - Vec2::new(4.0, 0.0)).length() < 1e-3, "{v}");
        let ball = match plan.frames[20].ball {
            BallEstimate::Controlled { position } => position,
            BallEstimate::Free => unreachable!("the ball stays controlled"),
        };
        // The ball stays 0.4 m ahead of the root, now along +x.
        let ahead = ball - plan.frames[20].pose.root;
        assert!(
            (ahead - Vec3::new(0.4, 0.11 - 0.9, 0.0)).length() < 1e-4,
            "{ahead}"
        );
        assert!((plan.frames[20].ball_velocity - Vec3::new(4.0, 0.0, 0.0)).length() < 1e-4);
        assert!((plan.trajectory[20].yaw - yaw).abs() < 1e-6);
        let t = plan.trajectory[20].position;
        assert!(
            (Vec3::new(t.x, 0.0, t.y)
                - Vec3::new(
                    plan.frames[20].pose.root.x,
                    0.0,
                    plan.frames[20].pose.root.z
                ))
            .length()
                < 1e-4
        );
    }
}
