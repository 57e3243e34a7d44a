//! The paper's metrics (§4, CAMDM's evaluation code) and a missed-contact
//! rate, on sequences of joint positions at 30 Hz (metres, Y up).
//!
//! Every function documents its exact definition; the unit tests check them
//! on crafted motions whose answer is known.

use glam::{Vec2, Vec3};
use smg_core::rotation::wrap_angle;
use smg_core::skeleton::joint;
use smg_core::{FPS, JOINT_COUNT};

/// Joint positions of one frame.
pub type Joints = [Vec3; JOINT_COUNT];

/// Toe height under which a toe counts as in contact (CAMDM: 5 cm).
pub const TOE_CONTACT_HEIGHT: f32 = 0.05;

/// The horizontal (x, z) part of a position.
pub(crate) fn ground(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.z)
}

/// Foot sliding as CAMDM computes it: over consecutive frames where a toe
/// (joints 10, 11) is under 5 cm, the mean horizontal toe displacement per
/// frame, divided by the mean horizontal root displacement per frame of the
/// whole sequence. Returns (ratio, toe cm per contact frame).
pub fn foot_sliding(frames: &[Joints]) -> (f32, f32) {
    let (mut slide, mut n, mut root) = (0.0f32, 0usize, 0.0f32);
    for w in frames.windows(2) {
        root += (ground(w[1][0]) - ground(w[0][0])).length();
        for j in [joint::L_FOOT, joint::R_FOOT] {
            if w[1][j].y < TOE_CONTACT_HEIGHT && w[0][j].y < TOE_CONTACT_HEIGHT {
                slide += (ground(w[1][j]) - ground(w[0][j])).length();
                n += 1;
            }
        }
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let per = slide / n as f32;
    let root_per = root / (frames.len().saturating_sub(1)).max(1) as f32;
    (per / root_per.max(1e-3), per * 100.0)
}

/// Mean per-joint acceleration magnitude, |p[t+1] − 2p[t] + p[t−1]| · 30², in cm/s².
pub fn acceleration(frames: &[Joints]) -> f32 {
    let (mut sum, mut n) = (0.0f32, 0usize);
    for w in frames.windows(3) {
        for j in 0..JOINT_COUNT {
            sum += (w[2][j] - w[1][j] * 2.0 + w[0][j]).length() * FPS * FPS * 100.0;
            n += 1;
        }
    }
    sum / n.max(1) as f32
}

/// Diversity: for motions generated with the same controls and different
/// seeds (all the same length), the variance across seeds of each joint's
/// position (summed over x, y, z), averaged over joints and frames; metres².
pub fn diversity(runs: &[Vec<Joints>]) -> f32 {
    let k = runs.len();
    if k < 2 {
        return 0.0;
    }
    let len = runs.iter().map(|r| r.len()).min().unwrap_or(0);
    let (mut sum, mut n) = (0.0f32, 0usize);
    for t in 0..len {
        for j in 0..JOINT_COUNT {
            let mean = runs.iter().map(|r| r[t][j]).fold(Vec3::ZERO, |a, b| a + b) / k as f32;
            let var = runs
                .iter()
                .map(|r| (r[t][j] - mean).length_squared())
                .sum::<f32>()
                / (k - 1) as f32;
            sum += var;
            n += 1;
        }
    }
    sum / n.max(1) as f32
}

/// Trajectory error: the mean absolute wrapped angle (degrees) between the
/// commanded ground velocity and the realised root velocity, over frames
/// where both move faster than `min_speed` m/s. Commands are per frame;
/// the realised velocity is a centred difference over ±`half` frames.
pub fn trajectory_error(
    roots: &[Vec3],
    commands: &[Vec2],
    min_speed: f32,
    half: usize,
) -> Option<f32> {
    let (mut sum, mut n) = (0.0f32, 0usize);
    for t in half..roots.len().saturating_sub(half) {
        let v = (ground(roots[t + half]) - ground(roots[t - half])) * FPS / (2 * half) as f32;
        let c = commands.get(t).copied().unwrap_or(Vec2::ZERO);
        if v.length() < min_speed || c.length() < min_speed {
            continue;
        }
        sum += wrap_angle(c.y.atan2(c.x) - v.y.atan2(v.x))
            .abs()
            .to_degrees();
        n += 1;
    }
    (n > 0).then(|| sum / n as f32)
}

/// Orientation error: the mean absolute wrapped difference (degrees) between
/// the commanded facing yaw and the realised facing yaw, per frame.
pub fn orientation_error(yaws: &[f32], commanded: &[f32]) -> Option<f32> {
    let n = yaws.len().min(commanded.len());
    (n > 0).then(|| {
        (0..n)
            .map(|t| wrap_angle(commanded[t] - yaws[t]).abs().to_degrees())
            .sum::<f32>()
            / n as f32
    })
}

/// Missed contacts: the fraction of frames (of those with a ball) where the
/// ball's ground direction turns by more than 30° between the frame before
/// and the frame after while no foot joint (ankles, toes) is within 0.15 m
/// of the ball centre. Balls slower than 0.3 m/s have no direction and are skipped.
pub fn missed_contact_rate(frames: &[Joints], balls: &[Option<Vec3>]) -> (f32, usize) {
    let (mut missed, mut turns, mut counted) = (0usize, 0usize, 0usize);
    for t in 1..frames.len().min(balls.len()).saturating_sub(1) {
        let (Some(a), Some(b), Some(c)) = (balls[t - 1], balls[t], balls[t + 1]) else {
            continue;
        };
        counted += 1;
        let (v0, v1) = (ground(b - a), ground(c - b));
        if v0.length() * FPS < 0.3 || v1.length() * FPS < 0.3 {
            continue;
        }
        if v0.angle_to(v1).abs().to_degrees() <= 30.0 {
            continue;
        }
        turns += 1;
        let near = [joint::L_ANKLE, joint::R_ANKLE, joint::L_FOOT, joint::R_FOOT]
            .iter()
            .any(|&j| (frames[t][j] - b).length() < 0.15);
        if !near {
            missed += 1;
        }
    }
    (missed as f32 / counted.max(1) as f32, turns)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walker(frames: usize, speed: f32, toe_slide: f32) -> Vec<Joints> {
        (0..frames)
            .map(|t| {
                let mut j = [Vec3::new(0.0, 0.9, 0.0); JOINT_COUNT];
                let x = t as f32 * speed / FPS;
                for (k, p) in j.iter_mut().enumerate() {
                    *p = Vec3::new(x, 0.9 - k as f32 * 0.03, 0.0);
                }
                j[joint::L_FOOT] = Vec3::new(t as f32 * toe_slide, 0.02, 0.1);
                j[joint::R_FOOT] = Vec3::new(x, 0.3, -0.1);
                j
            })
            .collect()
    }

    #[test]
    fn foot_sliding_is_toe_slide_over_root_motion() {
        let (ratio, cm) = foot_sliding(&walker(31, 3.0, 0.01));
        assert!((cm - 1.0).abs() < 1e-4, "{cm}");
        assert!((ratio - 0.01 / 0.1).abs() < 1e-3, "{ratio}");
        assert_eq!(foot_sliding(&walker(31, 3.0, 0.0)).1, 0.0);
    }

    #[test]
    fn acceleration_of_uniform_motion_is_zero_and_of_a_parabola_is_known() {
        assert!(acceleration(&walker(20, 2.0, 0.0)) < 1e-2);
        let falling: Vec<Joints> = (0..20)
            .map(|t| [Vec3::new(0.0, -0.5 * 9.81 * (t as f32 / FPS).powi(2), 0.0); JOINT_COUNT])
            .collect();
        assert!((acceleration(&falling) - 981.0).abs() < 2.0);
    }

    #[test]
    fn diversity_is_the_variance_across_seeds() {
        let a = vec![[Vec3::ZERO; JOINT_COUNT]; 5];
        let b = vec![[Vec3::new(0.2, 0.0, 0.0); JOINT_COUNT]; 5];
        assert!((diversity(&[a.clone(), b]) - 0.02).abs() < 1e-6);
        assert_eq!(diversity(&[a.clone(), a]), 0.0);
    }

    #[test]
    fn trajectory_error_is_the_absolute_wrapped_angle() {
        let roots: Vec<Vec3> = (0..30)
            .map(|t| Vec3::new(t as f32 * 0.1, 0.9, 0.0))
            .collect();
        let along = vec![Vec2::new(3.0, 0.0); 30];
        assert!(trajectory_error(&roots, &along, 0.5, 2).unwrap() < 1e-3);
        let side = vec![Vec2::new(0.0, 3.0); 30];
        assert!((trajectory_error(&roots, &side, 0.5, 2).unwrap() - 90.0).abs() < 1e-3);
        let behind = vec![Vec2::new(-3.0, -0.001); 30];
        assert!((trajectory_error(&roots, &behind, 0.5, 2).unwrap() - 180.0).abs() < 0.1);
        assert!(trajectory_error(&roots[..3], &along, 0.5, 2).is_none());
        // Errors of opposite sign do not cancel.
        assert!(
            (orientation_error(&[0.5, -0.5], &[0.0, 0.0]).unwrap() - 0.5f32.to_degrees()).abs()
                < 1e-3
        );
        assert!(
            (orientation_error(&[3.1], &[-3.1]).unwrap()
                - (std::f32::consts::TAU - 6.2).to_degrees())
            .abs()
                < 1e-2
        );
    }

    #[test]
    fn a_turn_without_a_foot_is_a_missed_contact() {
        let frames = vec![[Vec3::new(5.0, 0.5, 5.0); JOINT_COUNT]; 5];
        let balls: Vec<Option<Vec3>> = [0.0, 0.1, 0.2]
            .iter()
            .map(|x| Some(Vec3::new(*x, 0.11, 0.0)))
            .chain([
                Some(Vec3::new(0.2, 0.11, 0.1)),
                Some(Vec3::new(0.2, 0.11, 0.2)),
            ])
            .collect();
        let (rate, turns) = missed_contact_rate(&frames, &balls);
        assert_eq!(turns, 1);
        assert!((rate - 1.0 / 3.0).abs() < 1e-6);
        let mut touched = frames.clone();
        touched[2][joint::R_FOOT] = Vec3::new(0.25, 0.11, 0.0);
        assert_eq!(missed_contact_rate(&touched, &balls).0, 0.0);
    }
}
