//! The ball of a generated frame, from the two numbers that both say where it is.
//!
//! A frame stores the ball twice over: b' = w_b·(ball − root) and the control
//! weight w_b = 1 − d/R, where d is the ball's horizontal distance from the root
//! and R the 2 m control radius ([`crate::frame::control_weight`]). So
//! |b'_xz| = d − d²/R, and in the data the two always agree. A network's two
//! outputs need not: the shipped MDM's w_b sits near 0.19 whatever its b' says
//! (its ball-acceleration loss divided by the predicted w_b, clamped at 0.2, and
//! training found the clamp), and dividing b' by that w_b puts a ball that is at
//! the feet 2 m ahead of them.
//!
//! [`settle_ball`] replaces the pair by the consistent one nearest to it. It
//! weighs |b'_xz| (which the network predicts well) above w_b, and it weighs the
//! previous frame's distance, because one |b'_xz| allows two distances, d and
//! R − d, on either side of R/2; the ball moves between them only through R/2.
//! Near R/2, where |b'_xz| cannot tell the sides apart, the previous frame
//! outweighs w_b: a ball crosses to the other side only where w_b clearly puts
//! it there, so with a w_b as far off as the shipped model's a dribbled ball
//! that rolls out to 1 m comes back to the feet rather than running off. (A
//! ball that does leave, a shot, is the simulator's by then.)
//! [`settle_plan`] does it frame after frame from the last played frame, for
//! plans whose w_b mostly disagrees with b' (a plan that agrees is exact as it is).

use crate::frame::{BALL_REL, CONTROL_WEIGHT, FRAME_DIM};
use crate::CONTROL_RADIUS;
use glam::Vec2;

/// How far |b'_xz| may be from the consistent value, m (its weight in the fit).
pub const OFFSET_TOLERANCE_M: f32 = 0.05;
/// How far the predicted w_b may be from the consistent value (its weight in
/// the fit: loose, the network's w_b is the unreliable number).
pub const WEIGHT_TOLERANCE: f32 = 1.0;
/// How far the ball's distance from the root moves in one frame, m (its weight in the fit).
pub const STEP_TOLERANCE_M: f32 = 0.3;
/// A frame's |b'_xz| within this of w_b·d(w_b), m, agrees with its w_b.
pub const AGREEMENT_M: f32 = 0.03;
/// The share of a plan's frames that must agree for its w_b to be trusted.
pub const TRUSTED_SHARE: f32 = 0.8;
/// Candidate distances tried between 0 and the control radius.
const CANDIDATES: usize = 200;

/// The ball's horizontal distance from the root in an encoded frame whose b'
/// and w_b agree (an encoded played or data frame), m; R when the ball is free.
pub fn encoded_distance_m(v: &[f32; FRAME_DIM]) -> f32 {
    let w = v[CONTROL_WEIGHT].clamp(0.0, 1.0);
    CONTROL_RADIUS * (1.0 - w)
}

/// Makes frame `v`'s b'_xz and w_b agree (denormalised numbers), choosing the
/// distance that best fits |b'_xz|, w_b and `previous_m` (the previous frame's
/// distance, m); b'_y keeps its value. Returns the chosen distance, m.
pub fn settle_ball(v: &mut [f32; FRAME_DIM], previous_m: f32) -> f32 {
    let offset = Vec2::new(v[BALL_REL], v[BALL_REL + 2]);
    let (m, w) = (offset.length(), v[CONTROL_WEIGHT]);
    if !(m.is_finite() && w.is_finite()) {
        return previous_m;
    }
    let previous_m = previous_m.clamp(0.0, CONTROL_RADIUS);
    let cost = |d: f32| {
        let wd = 1.0 - d / CONTROL_RADIUS;
        ((m - wd * d) / OFFSET_TOLERANCE_M).powi(2)
            + ((w - wd) / WEIGHT_TOLERANCE).powi(2)
            + ((d - previous_m) / STEP_TOLERANCE_M).powi(2)
    };
    let d = (0..=CANDIDATES)
        .map(|i| {
            let d = CONTROL_RADIUS * i as f32 / CANDIDATES as f32;
            (cost(d), d)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(previous_m, |(_, d)| d);
    let wd = 1.0 - d / CONTROL_RADIUS;
    if let Some(dir) = offset.try_normalize() {
        v[BALL_REL] = dir.x * wd * d;
        v[BALL_REL + 2] = dir.y * wd * d;
    }
    v[CONTROL_WEIGHT] = wd;
    d
}

/// The w_b that agrees with an offset b' whose ball is on the near side
/// (d ≤ R/2): (1 + √(1 − 4|b'_xz|/R)) / 2, held at [`NEAR_SIDE_MIN_WEIGHT`] or
/// more. Contact guidance divides by it, not by the predicted w_b: the balls it
/// guides are at the feet. (Towards d = R/2 the distance grows without bound
/// per unit of b', so a loss over it would jump; the floor keeps it smooth.)
pub fn near_side_weight(offset_xz_m: f32) -> f32 {
    let s = (1.0 - 4.0 * offset_xz_m.max(0.0) / CONTROL_RADIUS).max(0.0);
    (0.5 * (1.0 + s.sqrt())).max(NEAR_SIDE_MIN_WEIGHT)
}

/// The least [`near_side_weight`]: that of a ball 0.8 m out (R = 2 m).
pub const NEAR_SIDE_MIN_WEIGHT: f32 = 0.6;

/// Whether a frame's b'_xz and w_b agree to [`AGREEMENT_M`].
pub fn agrees(v: &[f32; FRAME_DIM]) -> bool {
    let w = v[CONTROL_WEIGHT].clamp(0.0, 1.0);
    let m = Vec2::new(v[BALL_REL], v[BALL_REL + 2]).length();
    (m - w * encoded_distance_m(v)).abs() < AGREEMENT_M
}

/// The most a trusted plan's ball distance from the root may change in one
/// frame, m: a 32 m/s strike moves it 1.07 m. (One |b'_xz| fits a distance on
/// either side of R/2, so a w_b that "agrees" can still put the ball on the
/// other side from one frame to the next.)
pub const MAX_TRUSTED_STEP_M: f32 = 1.2;

/// Whether the distances a plan's w_b give ([`encoded_distance_m`]) run on from
/// `start_m` without a step over [`MAX_TRUSTED_STEP_M`].
fn continuous(rows: &[[f32; FRAME_DIM]], start_m: f32) -> bool {
    let mut previous = start_m;
    rows.iter().all(|v| {
        let d = encoded_distance_m(v);
        let ok = (d - previous).abs() <= MAX_TRUSTED_STEP_M;
        previous = d;
        ok
    })
}

/// Settles a plan's balls. A plan whose b' and w_b agree in at least
/// [`TRUSTED_SHARE`] of its frames (the data, a network that learned w_b), and
/// whose ball runs on from `start_m` without jumping from one side of R/2 to
/// the other, is left as it is: b' / w_b is then exact, a shot's ball
/// included, which a fit that weighs the previous frame would hold back.
/// Otherwise [`settle_ball`] runs on each frame in turn, the first continuing
/// from `start_m` (the last played frame's distance, [`encoded_distance_m`]).
/// Returns whether it settled.
pub fn settle_plan(rows: &mut [[f32; FRAME_DIM]], start_m: f32) -> bool {
    let agreeing = rows.iter().filter(|v| agrees(v)).count();
    if agreeing as f32 >= TRUSTED_SHARE * rows.len() as f32 && continuous(rows, start_m) {
        return false;
    }
    let mut previous = start_m;
    for row in rows.iter_mut() {
        previous = settle_ball(row, previous);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{control_weight, decode, encode, BallEstimate, FrameState};
    use crate::trajectory::GroundFrame;
    use crate::{ContactLabels, Pose, JOINT_COUNT};
    use glam::{Quat, Vec3};

    fn frame_with_ball_at(d: f32) -> FrameState {
        FrameState {
            pose: Pose {
                root: Vec3::new(1.0, 0.9, -2.0),
                rotations: [Quat::IDENTITY; JOINT_COUNT],
            },
            ball_position: Vec3::new(1.0 + 0.6 * d, 0.11, -2.0 + 0.8 * d),
            ball_velocity: Vec3::ZERO,
            ball_rotation: Quat::IDENTITY,
            contacts: ContactLabels::default(),
        }
    }

    #[test]
    fn a_consistent_frame_keeps_its_ball() {
        for d in [0.1f32, 0.4, 0.9, 1.3, 1.8] {
            let f = frame_with_ball_at(d);
            let mut v = encode(&f, &GroundFrame::WORLD, true);
            let before = v;
            let got = settle_ball(&mut v, d);
            assert!((got - d).abs() <= 0.011, "distance {d}: settled at {got}");
            for k in [BALL_REL, BALL_REL + 2, CONTROL_WEIGHT] {
                assert!((v[k] - before[k]).abs() < 0.01, "distance {d}, slot {k}");
            }
        }
    }

    #[test]
    fn a_wrong_weight_no_longer_throws_the_ball_away() {
        // b' of a ball 0.4 m ahead, with the shipped model's stuck w_b of 0.19.
        let f = frame_with_ball_at(0.4);
        let mut v = encode(&f, &GroundFrame::WORLD, true);
        v[CONTROL_WEIGHT] = 0.19;
        let naive = match decode(&v, &GroundFrame::WORLD).ball {
            BallEstimate::Controlled { position } => position,
            BallEstimate::Free => panic!("controlled"),
        };
        let naive_d = Vec2::new(naive.x - 1.0, naive.z + 2.0).length();
        assert!(naive_d > 1.5, "the division alone puts it at {naive_d} m");
        let got = settle_ball(&mut v, 0.35);
        assert!((got - 0.4).abs() < 0.03, "settled at {got} m");
        let BallEstimate::Controlled { position } = decode(&v, &GroundFrame::WORLD).ball else {
            panic!("controlled");
        };
        assert!(
            position.distance(f.ball_position) < 0.05,
            "{position} vs {}",
            f.ball_position
        );
    }

    #[test]
    fn the_far_side_is_kept_while_the_ball_is_far_and_a_free_ball_stays_free() {
        // A ball 1.6 m out: |b'| = 0.32 also fits 0.4 m; the previous frame decides.
        let mut v = encode(&frame_with_ball_at(1.6), &GroundFrame::WORLD, true);
        v[CONTROL_WEIGHT] = 0.6; // a wrong weight pointing at the near side
        assert!((settle_ball(&mut v, 1.55) - 1.6).abs() < 0.05);
        let mut free = encode(&frame_with_ball_at(5.0), &GroundFrame::WORLD, true);
        assert_eq!(control_weight(Vec3::ZERO, Vec3::new(5.0, 0.0, 0.0)), 0.0);
        settle_ball(&mut free, CONTROL_RADIUS);
        assert_eq!(decode(&free, &GroundFrame::WORLD).ball, BallEstimate::Free);
    }

    #[test]
    fn a_ball_leaves_through_the_middle_when_its_weight_says_so() {
        // From the middle (1 m) to 1.4 m, 1.7 m, 1.9 m, each w_b right.
        let mut rows: Vec<[f32; FRAME_DIM]> = [1.4f32, 1.7, 1.9]
            .iter()
            .map(|&d| encode(&frame_with_ball_at(d), &GroundFrame::WORLD, true))
            .collect();
        settle_plan(&mut rows, 1.0);
        for (row, want) in rows.iter().zip([1.4f32, 1.7, 1.9]) {
            let got = encoded_distance_m(row);
            assert!((got - want).abs() < 0.1, "{got} m, want {want} m");
        }
    }

    #[test]
    fn a_ball_that_comes_back_through_the_middle_stays_near_with_a_stuck_weight() {
        // Out to 0.95 m and back, w_b stuck at 0.19 (the far side's value).
        let ds: Vec<f32> = (0..=26)
            .map(|i| 0.95 - (0.05 * (i as f32 - 13.0)).abs())
            .collect();
        let mut rows: Vec<[f32; FRAME_DIM]> = ds
            .iter()
            .map(|&d| {
                let mut v = encode(&frame_with_ball_at(d), &GroundFrame::WORLD, true);
                v[CONTROL_WEIGHT] = 0.19;
                v
            })
            .collect();
        settle_plan(&mut rows, 0.3);
        for (row, want) in rows.iter().zip(&ds) {
            let got = encoded_distance_m(row);
            assert!((got - want).abs() < 0.12, "{got} m, want {want} m");
        }
    }

    #[test]
    fn the_near_side_weight_inverts_the_offset() {
        for d in [0.0f32, 0.2, 0.5, 0.8] {
            let w = 1.0 - d / CONTROL_RADIUS;
            assert!((near_side_weight(w * d) - w).abs() < 1e-3, "distance {d}");
        }
        assert_eq!(near_side_weight(0.7), NEAR_SIDE_MIN_WEIGHT);
    }

    #[test]
    fn a_plan_that_agrees_is_left_as_it_is_a_shot_included() {
        // The ball leaves the feet at 0.3 m, 1.0 m, 1.9 m, then is free.
        let mut rows: Vec<[f32; FRAME_DIM]> = [0.3f32, 0.3, 0.3, 1.0, 1.9, 5.0, 9.0]
            .iter()
            .map(|&d| encode(&frame_with_ball_at(d), &GroundFrame::WORLD, true))
            .collect();
        let before = rows.clone();
        assert!(!settle_plan(&mut rows, 0.3));
        assert_eq!(rows, before);
    }

    #[test]
    fn a_plan_that_agrees_on_the_other_side_of_the_middle_is_settled() {
        // A ball at 0.38 m whose stuck w_b (0.19) "agrees" with |b'| = 0.31 at
        // 1.62 m: every frame agrees, but w_b alone would move the played ball
        // (0.35 m out) to 1.62 m in one frame.
        let mut rows: Vec<[f32; FRAME_DIM]> = (0..10)
            .map(|_| {
                let mut v = encode(&frame_with_ball_at(0.38), &GroundFrame::WORLD, true);
                v[CONTROL_WEIGHT] = 0.19;
                v
            })
            .collect();
        assert!(rows.iter().all(agrees));
        assert!(settle_plan(&mut rows, 0.35));
        for row in &rows {
            let got = encoded_distance_m(row);
            assert!((got - 0.38).abs() < 0.05, "settled at {got} m");
        }
    }

    #[test]
    fn non_finite_numbers_leave_the_frame_alone() {
        let mut v = [0.0f32; FRAME_DIM];
        v[BALL_REL] = f32::NAN;
        assert_eq!(settle_ball(&mut v, 0.5), 0.5);
        assert!(v[BALL_REL].is_nan());
    }
}
