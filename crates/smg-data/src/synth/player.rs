//! Player styles: what makes thirty synthetic players look like thirty people.

use super::feet::Side;
use smg_core::{BodyProportions, Rng, Skeleton};

/// One player's body and movement style.
#[derive(Clone, Debug, PartialEq)]
pub struct PlayerStyle {
    /// Player id.
    pub id: u32,
    /// Standing height, m (1.65–1.95).
    pub height: f32,
    /// Limb proportions.
    pub proportions: BodyProportions,
    /// Multiplier of the stride-frequency curve.
    pub cadence: f32,
    /// Forward trunk lean per m/s of speed, radians.
    pub lean: f32,
    /// Arm-swing amplitude multiplier.
    pub arm_swing: f32,
    /// Knee crouch (pelvis drop as a fraction of leg length at running speed).
    pub crouch: f32,
    /// Swing-foot lift multiplier.
    pub knee_lift: f32,
    /// Preferred foot for touches and shots.
    pub foot: Side,
    /// Share of touches taken with the preferred foot.
    pub foot_bias: f32,
    /// Strides between touches in close control (1–2).
    pub close_touch_strides: u32,
    /// Strides between touches when dribbling at speed (2–3).
    pub speed_touch_strides: u32,
    /// Lead of the ball ahead of the feet at a touch target, m.
    pub ball_lead: f32,
    /// Half width between the feet at a walk, m.
    pub step_width: f32,
    /// Toe-out angle, radians.
    pub toe_out: f32,
    /// Amplitude of the band-limited joint noise, radians.
    pub noise: f32,
    /// Elbow bend at rest, radians.
    pub elbow: f32,
    /// How much the elbow flexes on the forward swing (per radian of swing).
    pub elbow_swing: f32,
    /// Seed for this player's noise.
    pub seed: u64,
}

impl PlayerStyle {
    /// The style of player `id`; deterministic in `(id, seed)`.
    pub fn generate(id: u32, seed: u64) -> Self {
        let mut r = Rng::derive(seed ^ 0x5EED_0F91_A7E5, id as u64);
        let height = r.range(1.65, 1.95);
        PlayerStyle {
            id,
            height,
            proportions: BodyProportions {
                leg: r.range(0.97, 1.03),
                arm: r.range(0.96, 1.04),
                torso: r.range(0.97, 1.03),
                width: r.range(0.93, 1.08),
            },
            cadence: r.range(0.92, 1.08),
            lean: r.range(0.025, 0.055),
            arm_swing: r.range(0.7, 1.3),
            crouch: r.range(0.02, 0.05),
            knee_lift: r.range(0.8, 1.25),
            foot: if r.chance(0.72) {
                Side::Right
            } else {
                Side::Left
            },
            foot_bias: r.range(0.6, 0.9),
            close_touch_strides: 1 + r.below(2) as u32,
            speed_touch_strides: 2 + r.below(2) as u32,
            ball_lead: r.range(0.25, 0.5),
            step_width: height * r.range(0.045, 0.06),
            toe_out: r.range(0.05, 0.2),
            noise: r.range(0.012, 0.03),
            elbow: r.range(0.3, 1.0),
            elbow_swing: r.range(0.15, 0.55),
            seed: r.next_u32() as u64 | ((r.next_u32() as u64) << 32),
        }
    }

    /// The player's skeleton.
    pub fn skeleton(&self) -> Skeleton {
        Skeleton::from_height(self.height, &self.proportions)
    }

    /// Strides per second at `speed` m/s (walk ≈ 0.9, jog ≈ 1.3, sprint ≈ 1.5).
    pub fn stride_frequency(&self, speed: f32) -> f32 {
        let s = speed.max(0.0);
        ((0.62 + 0.30 * s - 0.025 * s * s) * self.cadence).clamp(0.8, 1.7)
    }

    /// Fraction of a stride each foot spends on the ground.
    pub fn duty_factor(&self, speed: f32) -> f32 {
        (0.66 - 0.08 * speed).clamp(0.26, 0.64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_distinct_players() {
        let players: Vec<PlayerStyle> = (0..30).map(|i| PlayerStyle::generate(i, 1)).collect();
        for (i, a) in players.iter().enumerate() {
            assert!((1.65..1.95).contains(&a.height));
            for b in &players[i + 1..] {
                assert!((a.height - b.height).abs() > 1e-4 || (a.cadence - b.cadence).abs() > 1e-4);
            }
        }
        assert_eq!(PlayerStyle::generate(3, 1), PlayerStyle::generate(3, 1));
        let p = &players[0];
        assert!(
            p.stride_frequency(1.0) < p.stride_frequency(3.0)
                && p.stride_frequency(3.0) < p.stride_frequency(6.0) + 1e-6
        );
    }
}
