//! Contact labels and the official code's threshold rule.

use crate::skeleton::joint::{L_ANKLE, L_FOOT, R_ANKLE, R_FOOT};
use crate::skeleton::JOINT_COUNT;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Joints with a foot–ground label, in slot order: l_ankle, r_ankle, l_foot, r_foot.
pub const GROUND_JOINTS: [usize; 4] = [L_ANKLE, R_ANKLE, L_FOOT, R_FOOT];
/// Joints with a foot–ball label, in slot order: l_foot, r_foot.
pub const BALL_JOINTS: [usize; 2] = [L_FOOT, R_FOOT];

/// The six binary contacts of a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ContactLabels {
    /// Foot–ground for l_ankle, r_ankle, l_foot, r_foot.
    pub ground: [bool; 4],
    /// Foot–ball for l_foot, r_foot.
    pub ball: [bool; 2],
}

impl ContactLabels {
    /// As six 0/1 numbers in slot order.
    pub fn to_array(&self) -> [f32; 6] {
        let b = |x: bool| if x { 1.0 } else { 0.0 };
        [
            b(self.ground[0]),
            b(self.ground[1]),
            b(self.ground[2]),
            b(self.ground[3]),
            b(self.ball[0]),
            b(self.ball[1]),
        ]
    }

    /// From six numbers, thresholded at 0.5.
    pub fn from_array(v: &[f32; 6]) -> Self {
        ContactLabels {
            ground: [v[0] > 0.5, v[1] > 0.5, v[2] > 0.5, v[3] > 0.5],
            ball: [v[4] > 0.5, v[5] > 0.5],
        }
    }

    /// As six bits (bit k = slot k), for compact storage.
    pub fn to_bits(&self) -> u8 {
        self.to_array()
            .iter()
            .enumerate()
            .map(|(k, x)| if *x > 0.5 { 1u8 << k } else { 0 })
            .sum()
    }

    /// From six bits.
    pub fn from_bits(bits: u8) -> Self {
        let mut v = [0.0; 6];
        for (k, x) in v.iter_mut().enumerate() {
            *x = ((bits >> k) & 1) as f32;
        }
        ContactLabels::from_array(&v)
    }

    /// Whether either foot touches the ball.
    pub fn any_ball(&self) -> bool {
        self.ball[0] || self.ball[1]
    }
}

/// The official code's contact thresholds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactThresholds {
    /// Ankle height below which the ankle may touch the ground, m. Default 0.10.
    #[serde(alias = "ankle_height")]
    pub ankle_height_m: f32,
    /// Foot-joint (toe) height below which the foot may touch the ground, m. Default 0.05.
    #[serde(alias = "foot_height")]
    pub foot_height_m: f32,
    /// Speed below which a low joint is in contact, m per frame. Default 0.01.
    #[serde(alias = "speed_per_frame")]
    pub speed_m_per_frame: f32,
    /// Foot–ball distance for contact, m. Default 0.15.
    #[serde(alias = "ball_distance")]
    pub ball_distance_m: f32,
    /// Foot–ball distance for contact when the foot is lifted, m. Default 0.3.
    #[serde(alias = "lifted_ball_distance")]
    pub lifted_ball_distance_m: f32,
}

impl Default for ContactThresholds {
    fn default() -> Self {
        ContactThresholds {
            ankle_height_m: 0.10,
            foot_height_m: 0.05,
            speed_m_per_frame: 0.01,
            ball_distance_m: 0.15,
            lifted_ball_distance_m: 0.3,
        }
    }
}

impl ContactThresholds {
    /// Labels one frame from joint positions, the same joints one frame away
    /// (previous, or next for the first frame) and the ball centre (`None`
    /// when there is no ball).
    pub fn label(
        &self,
        joints: &[Vec3; JOINT_COUNT],
        neighbour: &[Vec3; JOINT_COUNT],
        ball: Option<Vec3>,
    ) -> ContactLabels {
        let mut out = ContactLabels::default();
        for (k, &j) in GROUND_JOINTS.iter().enumerate() {
            let limit = if k < 2 {
                self.ankle_height_m
            } else {
                self.foot_height_m
            };
            let speed = (joints[j] - neighbour[j]).length();
            out.ground[k] = joints[j].y < limit && speed < self.speed_m_per_frame;
        }
        if let Some(ball) = ball {
            for (k, &j) in BALL_JOINTS.iter().enumerate() {
                let ankle = if k == 0 { L_ANKLE } else { R_ANKLE };
                let lifted =
                    joints[ankle].y > self.ankle_height_m && joints[j].y > self.foot_height_m;
                let d = (joints[j] - ball).length();
                out.ball[k] =
                    d < self.ball_distance_m || (lifted && d < self.lifted_ball_distance_m);
            }
        }
        out
    }

    /// Labels every frame of a sequence of joint positions and ball centres.
    pub fn label_sequence(
        &self,
        joints: &[[Vec3; JOINT_COUNT]],
        balls: &[Option<Vec3>],
    ) -> Vec<ContactLabels> {
        (0..joints.len())
            .map(|i| {
                let n = if i > 0 {
                    i - 1
                } else {
                    (i + 1).min(joints.len() - 1)
                };
                self.label(&joints[i], &joints[n], balls.get(i).copied().flatten())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_round_trip() {
        for bits in 0..64u8 {
            assert_eq!(ContactLabels::from_bits(bits).to_bits(), bits);
        }
    }

    #[test]
    fn threshold_rule() {
        let t = ContactThresholds::default();
        let mut j = [Vec3::new(0.0, 1.0, 0.0); JOINT_COUNT];
        j[L_ANKLE] = Vec3::new(0.1, 0.07, 0.0);
        j[L_FOOT] = Vec3::new(0.1, 0.02, 0.14);
        j[R_ANKLE] = Vec3::new(-0.1, 0.25, 0.3);
        j[R_FOOT] = Vec3::new(-0.1, 0.2, 0.4);
        let mut prev = j;
        prev[R_ANKLE].z -= 0.1;
        prev[R_FOOT].z -= 0.1;
        // Ball 0.25 m from the lifted right foot, far from the planted left foot.
        let ball = Vec3::new(-0.1, 0.11, 0.6);
        let l = t.label(&j, &prev, Some(ball));
        assert_eq!(l.ground, [true, false, true, false]);
        assert_eq!(l.ball, [false, true]);
        // A moving low foot is not in contact.
        prev[L_FOOT].x -= 0.02;
        assert!(!t.label(&j, &prev, None).ground[2]);
        // A planted foot 0.2 m from the ball is not touching it (not lifted).
        let near_left = Vec3::new(0.1, 0.11, 0.34);
        assert!(!t.label(&j, &j, Some(near_left)).ball[0]);
        assert!(t.label(&j, &j, Some(Vec3::new(0.1, 0.11, 0.24))).ball[0]);
    }
}
