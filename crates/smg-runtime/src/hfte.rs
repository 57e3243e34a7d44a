//! HFTE: blending the trajectory model's 45-frame path with the user's
//! smoothed target velocity (CAMDM's runtime), plus the straight-line path
//! used when the trajectory model is switched off (the "w/o TGM" ablation).
//!
//! Everything here is in the ground frame of the last played frame: the
//! player stands at the origin facing +Z (yaw 0).

use glam::Vec2;
use serde::{Deserialize, Serialize};
use smg_core::rotation::wrap_angle;
use smg_core::trajectory::TrajSample;
use smg_core::FPS;

/// The blend exponents and the idle threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HfteParams {
    /// Position blend exponent: factor 1 − (1 − w)^0.4.
    pub position: f32,
    /// Facing blend exponent: factor 1 − (1 − w)^2.2.
    pub direction: f32,
    /// Idle pull exponent: factor 1 − (1 − w)^1.6.
    pub idle: f32,
    /// Target speed below which the path is pulled to the idle point, m/s.
    pub idle_speed: f32,
}

impl Default for HfteParams {
    fn default() -> Self {
        HfteParams {
            position: 0.4,
            direction: 2.2,
            idle: 1.6,
            idle_speed: 0.1,
        }
    }
}

/// Extends a path by `extra` samples with a point reflection about its last
/// sample: p[n−1+k] = 2·p[n−1] − p[n−1−k] (facing likewise).
pub fn extend_by_reflection(path: &[TrajSample], extra: usize) -> Vec<TrajSample> {
    let mut out = path.to_vec();
    let n = path.len();
    if n == 0 {
        return out;
    }
    let last = path[n - 1];
    for k in 1..=extra {
        let mirror = path[n - 1 - k.min(n - 1)];
        out.push(TrajSample {
            position: last.position * 2.0 - mirror.position,
            yaw: wrap_angle(last.yaw + wrap_angle(last.yaw - mirror.yaw)),
        });
    }
    out
}

/// Continuity correction of a predicted path: the offset between its first
/// sample and the continuation of the past (the last past step repeated) is
/// faded out over the path with weight (1 − i/(n−1))², so the plan leaves
/// the played motion without a jump. `prev` is the second-to-last past
/// sample in this ground frame (the last one is the origin).
pub fn continue_from_past(predicted: &[TrajSample], prev: TrajSample) -> Vec<TrajSample> {
    let n = predicted.len();
    let Some(first) = predicted.first() else {
        return Vec::new();
    };
    let expected = TrajSample {
        position: -prev.position,
        yaw: wrap_angle(-prev.yaw),
    };
    let dp = expected.position - first.position;
    let dy = wrap_angle(expected.yaw - first.yaw);
    predicted
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let f = (1.0 - i as f32 / (n.max(2) - 1) as f32).powi(2);
            TrajSample {
                position: p.position + dp * f,
                yaw: wrap_angle(p.yaw + dy * f),
            }
        })
        .collect()
}

/// The facing a target velocity asks for: its direction when moving, else
/// the current one.
pub fn target_yaw(velocity: Vec2, current: f32) -> f32 {
    if velocity.length() > 0.3 {
        velocity.x.atan2(velocity.y)
    } else {
        current
    }
}

/// Blends `predicted` (the model's future, frames 1..=n) with the synthetic
/// path p_syn[i] = p_syn[i−1] + v/30 from the origin: for future index
/// i = 0..n−1, w = i/n (never 1, so the end has no jump: the 0.4 exponent's
/// slope is unbounded at w = 1), position factor 1 − (1 − w)^0.4, facing factor
/// 1 − (1 − w)^2.2, and with a target speed under 0.1 m/s an extra pull to
/// the idle point (the origin) with factor 1 − (1 − w)^1.6.
///
/// `velocity` is the smoothed target velocity in this ground frame.
pub fn blend(predicted: &[TrajSample], velocity: Vec2, params: &HfteParams) -> Vec<TrajSample> {
    let n = predicted.len();
    let facing = target_yaw(velocity, 0.0);
    let idle = velocity.length() < params.idle_speed;
    let mut synthetic = Vec2::ZERO;
    predicted
        .iter()
        .enumerate()
        .map(|(i, p)| {
            synthetic += velocity / FPS;
            let w = i as f32 / n as f32;
            let fp = 1.0 - (1.0 - w).powf(params.position);
            let fd = 1.0 - (1.0 - w).powf(params.direction);
            let mut position = p.position.lerp(synthetic, fp);
            if idle {
                position = position.lerp(Vec2::ZERO, 1.0 - (1.0 - w).powf(params.idle));
            }
            let yaw = wrap_angle(p.yaw + wrap_angle(facing - p.yaw) * fd);
            TrajSample { position, yaw }
        })
        .collect()
}

/// A straight-line path at `velocity` from the origin, turning the facing to
/// the velocity's direction over the first half second (no model).
pub fn straight_line(velocity: Vec2, frames: usize) -> Vec<TrajSample> {
    let facing = target_yaw(velocity, 0.0);
    (0..frames)
        .map(|i| {
            let turn = ((i + 1) as f32 / 15.0).min(1.0);
            TrajSample {
                position: velocity * ((i + 1) as f32 / FPS),
                yaw: wrap_angle(facing * turn),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve() -> Vec<TrajSample> {
        (0..45)
            .map(|i| TrajSample {
                position: Vec2::new((i as f32 * 0.05).sin(), i as f32 * 0.06),
                yaw: i as f32 * 0.01,
            })
            .collect()
    }

    #[test]
    fn blend_starts_on_the_prediction_and_ends_on_the_target() {
        let p = curve();
        let v = Vec2::new(3.0, 0.0);
        let b = blend(&p, v, &HfteParams::default());
        assert_eq!(b.len(), 45);
        assert!(
            (b[0].position - p[0].position).length() < 0.02,
            "first sample stays on the prediction"
        );
        let end = v * 45.0 / FPS;
        assert!(
            (b[44].position - end).length() < 0.25 * (p[44].position - end).length(),
            "the end is pulled most of the way to the target"
        );
        assert!((b[44].yaw - std::f32::consts::FRAC_PI_2).abs() < 0.01);
    }

    #[test]
    fn blend_is_continuous() {
        for v in [Vec2::ZERO, Vec2::new(0.0, 5.5), Vec2::new(-4.0, -2.0)] {
            // A prediction in the target's ballpark: 70 % of its speed, with a wobble.
            let p: Vec<TrajSample> = (0..45)
                .map(|i| TrajSample {
                    position: v * 0.7 * ((i + 1) as f32 / FPS)
                        + Vec2::new((i as f32 * 0.2).sin() * 0.1, 0.0),
                    yaw: 0.0,
                })
                .collect();
            let b = blend(&p, v, &HfteParams::default());
            let mut prev = TrajSample {
                position: Vec2::ZERO,
                yaw: 0.0,
            };
            let limit = v.length() / FPS * 1.6 + 0.05;
            for s in &b {
                assert!(
                    (s.position - prev.position).length() < limit,
                    "{v:?}: jump {} > {limit}",
                    (s.position - prev.position).length()
                );
                assert!(wrap_angle(s.yaw - prev.yaw).abs() < 0.5);
                prev = *s;
            }
        }
    }

    #[test]
    fn idle_pulls_the_path_home() {
        let p = curve();
        let b = blend(&p, Vec2::ZERO, &HfteParams::default());
        assert!(b[44].position.length() < 0.01 * p[44].position.length());
        assert!(b[22].position.length() < p[22].position.length());
    }

    #[test]
    fn reflection_continues_the_path_through_its_end() {
        let p: Vec<TrajSample> = (0..45)
            .map(|i| TrajSample {
                position: Vec2::new(0.0, i as f32 * 0.1),
                yaw: 0.2,
            })
            .collect();
        let e = extend_by_reflection(&p, 10);
        assert_eq!(e.len(), 55);
        for (i, s) in e.iter().enumerate() {
            assert!((s.position.y - i as f32 * 0.1).abs() < 1e-4);
            assert!((s.yaw - 0.2).abs() < 1e-6);
        }
    }

    #[test]
    fn continuity_correction_starts_where_the_past_leads_and_keeps_the_end() {
        let p = curve();
        let prev = TrajSample {
            position: Vec2::new(0.0, -0.1),
            yaw: -0.02,
        };
        let c = continue_from_past(&p, prev);
        assert!((c[0].position - Vec2::new(0.0, 0.1)).length() < 1e-5);
        assert!((c[0].yaw - 0.02).abs() < 1e-5);
        assert!((c[44].position - p[44].position).length() < 1e-6);
    }

    #[test]
    fn straight_line_runs_at_the_commanded_velocity() {
        let s = straight_line(Vec2::new(0.0, 3.0), 45);
        assert!((s[44].position - Vec2::new(0.0, 4.5)).length() < 1e-4);
        assert!(s.iter().all(|t| t.yaw.abs() < 1e-6));
    }
}
