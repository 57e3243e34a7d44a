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
use smg_core::{Skill, FPS};

/// CAMDM's position blend exponent (its runtime's 0.4: the synthetic path
/// takes over only near the plan's end).
pub const CAMDM_POSITION_EXPONENT: f32 = 0.4;

/// CAMDM's facing blend exponent.
pub const CAMDM_DIRECTION_EXPONENT: f32 = 2.2;

/// The blend exponents and the idle threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HfteParams {
    /// Position blend exponent: factor 1 − (1 − w)^p. The default, 4, hands
    /// the path to the user's input within the first third of the plan (factor
    /// 0.34 a tenth of the way in, 0.76 at a third) where CAMDM's 0.4
    /// ([`CAMDM_POSITION_EXPONENT`]: 0.04 and 0.15) keeps the trajectory
    /// model's path: with this project's trajectory model that halves the
    /// trajectory error (7.3° → 4.4°) and the frames a turn takes to show
    /// (docs/runtime.md, "Responsiveness"), for 1 % on FID.
    pub position: f32,
    /// Facing blend exponent: factor 1 − (1 − w)^p. The default, 3.5, hands
    /// the facing to the user's input sooner than CAMDM's 2.2
    /// ([`CAMDM_DIRECTION_EXPONENT`]): with this project's trajectory model
    /// that takes the orientation error from 9.7° to 8.9° for 0.1° of
    /// trajectory error (docs/runtime.md, "Responsiveness").
    pub direction: f32,
    /// Idle pull exponent: factor 1 − (1 − w)^p. Default 1.6 (CAMDM's).
    pub idle: f32,
    /// Target speed below which the path is pulled to the idle point, m/s. Default 0.1.
    #[serde(alias = "idle_speed")]
    pub idle_speed_mps: f32,
    /// Position exponent for the skills a player commits to rather than
    /// steers ([`HfteParams::committed`]): their path is the trajectory
    /// model's, skill-shaped (the run-up's slowing to the plant, a
    /// celebration's path), until late in the plan. Default 0.4, CAMDM's:
    /// with it the rolled-out shoot windows are called a shot 6 times of 12
    /// against 2 at the steering exponent (docs/results.md, "Committed skills").
    #[serde(default = "default_committed_position")]
    pub committed_position: f32,
    /// Facing exponent for the committed skills. Default 3.5, the same as
    /// [`HfteParams::direction`].
    #[serde(default = "default_committed_direction")]
    pub committed_direction: f32,
    /// Which skills take [`HfteParams::committed_position`], by
    /// [`Skill::index`]. Default: shoot and celebrate.
    #[serde(default = "default_committed")]
    pub committed: [bool; 6],
    /// Position exponent for the first plan made after the arrows change
    /// (a turn or a stop) of a steering skill: it answers the new input, so
    /// the path leaves the trajectory model's continuation of the past sooner
    /// than at [`HfteParams::position`]; the plans after it blend at the
    /// steering exponent again. Default 12 (factor 0.24 at the plan's first
    /// frame after the start, 0.75 at its fifth): docs/runtime.md, "Answering a change of arrows".
    #[serde(default = "default_input_change_position")]
    pub input_change_position: f32,
    /// How the arrows steer a committed skill's plan. Default
    /// [`CommittedSteering::Model`]: they do not. [`blend`] applies it to
    /// whatever plan it is given; [`HfteParams::for_request`] keeps it for
    /// the committed plans only.
    #[serde(default)]
    pub committed_steering: CommittedSteering,
}

/// How a committed skill's plan (a shot's run-up, a celebration) answers the arrows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommittedSteering {
    /// The trajectory model's path, blended with the target velocity at
    /// [`HfteParams::committed_position`]: the arrows barely steer it.
    #[default]
    Model,
    /// The arrows give the heading and the trajectory model the pace: the
    /// synthetic path runs along the target velocity's direction at the
    /// model's own speed each frame (its slowing into the plant kept), and
    /// is blended at [`HfteParams::committed_position`]. Where the target
    /// velocity is under [`HfteParams::idle_speed_mps`] the model's own
    /// heading is kept.
    InputHeadingModelPace,
}

// The committed flags' length is a literal: a named constant there trips
// rustc 1.95's MIR checks in closures of other crates (an internal error).
const _: () = assert!(Skill::COUNT == 6);

fn default_committed_position() -> f32 {
    CAMDM_POSITION_EXPONENT
}

fn default_committed_direction() -> f32 {
    3.5
}

fn default_input_change_position() -> f32 {
    12.0
}

fn default_committed() -> [bool; 6] {
    let mut c = [false; 6];
    for s in [Skill::Shoot, Skill::Celebrate] {
        c[s.index()] = true;
    }
    c
}

impl HfteParams {
    /// The parameters a plan of `skill` blends with: the committed skills'
    /// exponents for those, [`HfteParams::position`] and
    /// [`HfteParams::direction`] for the rest; a shot struck and still in
    /// flight (`shot_in_flight`) ends the shoot skill's commitment (the player
    /// has kicked and steers again). A steering skill's plan that answers a
    /// change of the arrows (`arrows_changed`) takes
    /// [`HfteParams::input_change_position`] (the larger of it and the
    /// steering exponent). Only a committed plan keeps
    /// [`HfteParams::committed_steering`]; the others take the input's path.
    pub fn for_request(
        &self,
        skill: Skill,
        shot_in_flight: bool,
        arrows_changed: bool,
    ) -> HfteParams {
        let flagged = self.committed.get(skill.index()).copied().unwrap_or(false);
        let committed = flagged && !(skill == Skill::Shoot && shot_in_flight);
        if committed {
            return HfteParams {
                position: self.committed_position,
                direction: self.committed_direction,
                ..*self
            };
        }
        let position = if arrows_changed {
            self.position.max(self.input_change_position)
        } else {
            self.position
        };
        HfteParams {
            position,
            committed_steering: CommittedSteering::Model,
            ..*self
        }
    }
}

impl Default for HfteParams {
    fn default() -> Self {
        HfteParams {
            position: 4.0,
            direction: 3.5,
            idle: 1.6,
            idle_speed_mps: 0.1,
            committed_position: default_committed_position(),
            committed_direction: default_committed_direction(),
            committed: default_committed(),
            input_change_position: default_input_change_position(),
            committed_steering: CommittedSteering::default(),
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

pub use smg_core::trajectory::target_yaw;

/// Blends `predicted` (the model's future, frames 1..=n) with the synthetic
/// path p_syn[i] = p_syn[i−1] + v[i]/30 from the origin: for future index
/// i = 0..n−1, w = i/n (never 1, so the end has no jump: an exponent under 1
/// has an unbounded slope at w = 1), position factor 1 − (1 − w)^p
/// ([`HfteParams::position`]), facing factor
/// 1 − (1 − w)^d ([`HfteParams::direction`], towards v[i]'s direction), and when the last target speed
/// is under 0.1 m/s an extra pull to the idle point (where p_syn stops) with
/// factor 1 − (1 − w)^1.6.
///
/// `velocities` is the smoothed target velocity at each future frame in this
/// ground frame (CAMDM holds one velocity throughout: pass one value); a
/// shorter slice repeats its last value, an empty one is standing still.
pub fn blend(
    predicted: &[TrajSample],
    velocities: &[Vec2],
    params: &HfteParams,
) -> Vec<TrajSample> {
    let n = predicted.len();
    let synthetic = if params.committed_steering == CommittedSteering::InputHeadingModelPace {
        paced_path(predicted, velocities, params.idle_speed_mps)
    } else {
        synthetic_path(velocities, n)
    };
    let last_v = velocity_at(velocities, n.saturating_sub(1));
    let idle_point = synthetic.last().copied().unwrap_or(Vec2::ZERO);
    let idle = last_v.length() < params.idle_speed_mps;
    predicted
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let w = i as f32 / n as f32;
            let fp = 1.0 - (1.0 - w).powf(params.position);
            let fd = 1.0 - (1.0 - w).powf(params.direction);
            let mut position = p.position.lerp(synthetic[i], fp);
            if idle {
                position = position.lerp(idle_point, 1.0 - (1.0 - w).powf(params.idle));
            }
            let facing = target_yaw(velocity_at(velocities, i), 0.0);
            let yaw = wrap_angle(p.yaw + wrap_angle(facing - p.yaw) * fd);
            TrajSample { position, yaw }
        })
        .collect()
}

/// The target velocity at future frame `i`: the slice's, its last past its end.
fn velocity_at(velocities: &[Vec2], i: usize) -> Vec2 {
    velocities
        .get(i)
        .or(velocities.last())
        .copied()
        .unwrap_or(Vec2::ZERO)
}

/// p_syn: `frames` positions integrating the target velocities from the origin.
fn synthetic_path(velocities: &[Vec2], frames: usize) -> Vec<Vec2> {
    let mut at = Vec2::ZERO;
    (0..frames)
        .map(|i| {
            at += velocity_at(velocities, i) / FPS;
            at
        })
        .collect()
}

/// The synthetic path of [`CommittedSteering::InputHeadingModelPace`]: from
/// the origin, each step as long as the model's own step between its samples
/// (the first from the origin) and along the target velocity's direction, or
/// along the model's step where the target is slower than `idle_speed_mps`.
fn paced_path(predicted: &[TrajSample], velocities: &[Vec2], idle_speed_mps: f32) -> Vec<Vec2> {
    let mut at = Vec2::ZERO;
    let mut before = Vec2::ZERO;
    predicted
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let step = p.position - before;
            before = p.position;
            let v = velocity_at(velocities, i);
            at += if v.length() < idle_speed_mps || !step.is_finite() {
                step
            } else {
                v.normalize() * step.length()
            };
            at
        })
        .collect()
}

/// A straight-line path of `frames` samples along the target velocities from
/// the origin (as in [`blend`], a shorter slice repeats its last value),
/// turning the facing to each velocity's direction over the first half second
/// (no model).
pub fn straight_line(velocities: &[Vec2], frames: usize) -> Vec<TrajSample> {
    let path = synthetic_path(velocities, frames);
    path.iter()
        .enumerate()
        .map(|(i, position)| {
            let turn = ((i + 1) as f32 / 15.0).min(1.0);
            TrajSample {
                position: *position,
                yaw: wrap_angle(target_yaw(velocity_at(velocities, i), 0.0) * turn),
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
    fn committed_skills_keep_the_trajectory_models_path_longer() {
        let p = curve();
        let v = Vec2::new(3.0, 0.0);
        let params = HfteParams::default();
        let steer = params.for_request(Skill::Dribble, false, false);
        let shot = params.for_request(Skill::Shoot, false, false);
        assert_eq!(steer.position, params.position);
        assert_eq!(shot.position, params.committed_position);
        assert_eq!(shot.direction, params.committed_direction);
        // A third of the way in, the shot's path is still nearer the prediction.
        let (a, b) = (blend(&p, &[v], &steer), blend(&p, &[v], &shot));
        let off = |s: &[TrajSample]| (s[15].position - p[15].position).length();
        assert!(off(&b) < 0.5 * off(&a), "{} vs {}", off(&b), off(&a));
        // No skill committed: every skill steers.
        let none = HfteParams {
            committed: [false; 6],
            ..params
        };
        assert_eq!(
            none.for_request(Skill::Shoot, false, false).position,
            params.position
        );
        // Once the shot is away, the shoot skill steers again; a celebration does not.
        assert_eq!(
            params.for_request(Skill::Shoot, true, false).position,
            params.position
        );
        assert_eq!(
            params.for_request(Skill::Celebrate, true, false).position,
            params.committed_position
        );
    }

    #[test]
    fn input_heading_steers_a_committed_plan_at_the_models_pace() {
        // A run-up along +Z that slows to a plant.
        let slowing: Vec<TrajSample> = (0..45)
            .scan(0.0f32, |z, i| {
                *z += 0.1 * (1.0 - i as f32 / 45.0);
                Some(TrajSample {
                    position: Vec2::new(0.0, *z),
                    yaw: 0.0,
                })
            })
            .collect();
        let right = Vec2::new(3.0, 0.0);
        let params = HfteParams {
            committed_steering: CommittedSteering::InputHeadingModelPace,
            committed_position: 4.0,
            ..HfteParams::default()
        };
        let shot = params.for_request(Skill::Shoot, false, false);
        let model_pace =
            |p: HfteParams| p.committed_steering == CommittedSteering::InputHeadingModelPace;
        assert!(model_pace(shot));
        // Steering skills and a shot in flight keep the input's pace.
        assert!(!model_pace(params.for_request(
            Skill::Dribble,
            false,
            false
        )));
        assert!(!model_pace(params.for_request(Skill::Shoot, true, false)));
        let path = blend(&slowing, &[right], &shot);
        // Late in the plan the path heads where the arrows point...
        let late = path[44].position - path[38].position;
        assert!(late.x > 20.0 * late.y.abs(), "{late}");
        // ...at the model's pace (its last 6 steps cover 0.1 m; the input's 0.6 m).
        let model = slowing[44].position - slowing[38].position;
        let pace = late.length() / model.length();
        assert!((pace - 1.0).abs() < 0.05, "{pace}");
        // With no arrows held the model's own heading is kept.
        let still = blend(&slowing, &[Vec2::ZERO], &shot);
        assert!(still[44].position.x.abs() < 1e-4, "{}", still[44].position);
    }

    #[test]
    fn a_plan_that_answers_the_arrows_leaves_the_prediction_sooner() {
        let params = HfteParams::default();
        let answering = params.for_request(Skill::Dribble, false, true);
        assert_eq!(answering.position, params.input_change_position);
        assert!(answering.position > params.position);
        // Committed skills keep their commitment when the arrows change.
        let shot = params.for_request(Skill::Shoot, false, true);
        assert_eq!(shot.position, params.committed_position);
        // Never below the steering exponent.
        let low = HfteParams {
            input_change_position: 1.0,
            ..params
        };
        assert_eq!(
            low.for_request(Skill::Move, false, true).position,
            params.position
        );
        // Five frames in, the answering plan is nearer the target path.
        let p = curve();
        let v = Vec2::new(3.0, 0.0);
        let synthetic = synthetic_path(&[v], p.len());
        let off = |s: &[TrajSample]| (s[5].position - synthetic[5]).length();
        let steady = blend(&p, &[v], &params.for_request(Skill::Dribble, false, false));
        let answer = blend(&p, &[v], &answering);
        assert!(
            off(&answer) < 0.5 * off(&steady),
            "{} vs {}",
            off(&answer),
            off(&steady)
        );
    }

    #[test]
    fn blend_starts_on_the_prediction_and_ends_on_the_target() {
        let p = curve();
        let v = Vec2::new(3.0, 0.0);
        let b = blend(&p, &[v], &HfteParams::default());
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
            let b = blend(&p, &[v], &HfteParams::default());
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
        let b = blend(&p, &[Vec2::ZERO], &HfteParams::default());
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
        let s = straight_line(&[Vec2::new(0.0, 3.0)], 45);
        assert!((s[44].position - Vec2::new(0.0, 4.5)).length() < 1e-4);
        assert!(s.iter().all(|t| t.yaw.abs() < 1e-6));
    }

    /// Velocities turning from +Z to +X over the plan (a right turn as the
    /// input smoothing makes it).
    fn turning(n: usize) -> Vec<Vec2> {
        (0..n)
            .map(|i| {
                let a = (i as f32 / 20.0).min(1.0) * std::f32::consts::FRAC_PI_2;
                Vec2::new(a.sin(), a.cos()) * 4.0
            })
            .collect()
    }

    #[test]
    fn anticipated_velocities_bend_the_synthetic_path_and_the_facing() {
        let v = turning(45);
        let line = straight_line(&v, v.len());
        // The path bends: it ends far out along +X, and faces +X.
        assert!(line[44].position.x > 3.0, "{:?}", line[44].position);
        assert!((line[44].yaw - std::f32::consts::FRAC_PI_2).abs() < 0.01);
        // HFTE with the turning velocities ends near the bent synthetic path,
        // where one constant velocity would have gone straight on.
        let p: Vec<TrajSample> = (0..45)
            .map(|i| TrajSample {
                position: Vec2::new(0.0, (i + 1) as f32 * 4.0 / FPS),
                yaw: 0.0,
            })
            .collect();
        let bent = blend(&p, &v, &HfteParams::default());
        let straight = blend(&p, &v[..1], &HfteParams::default());
        assert!(bent[44].position.x > 2.0 && straight[44].position.x.abs() < 1e-4);
        assert!((bent[44].yaw - std::f32::consts::FRAC_PI_2).abs() < 0.3);
    }

    #[test]
    fn a_stop_pulls_the_path_to_where_the_slowing_velocity_ends() {
        let v: Vec<Vec2> = (0..45)
            .map(|i| Vec2::new(0.0, (3.0 - i as f32 * 0.2).max(0.0)))
            .collect();
        let end: f32 = v.iter().map(|v| v.y / FPS).sum();
        let p = curve();
        let b = blend(&p, &v, &HfteParams::default());
        assert!((b[44].position - Vec2::new(0.0, end)).length() < 0.05 * p[44].position.length());
    }
}
