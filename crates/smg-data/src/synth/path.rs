//! Root paths driven by a control program, smoothed with critically damped springs.

use glam::Vec2;
use smg_core::rotation::wrap_angle;
use smg_core::FPS;

/// One frame of a root path on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootKey {
    /// Ground position.
    pub position: Vec2,
    /// Ground velocity, m/s.
    pub velocity: Vec2,
    /// Facing yaw, radians.
    pub yaw: f32,
}

impl RootKey {
    /// Speed in m/s.
    pub fn speed(&self) -> f32 {
        self.velocity.length()
    }
}

/// One command of a control program: move with `velocity` (world, m/s) while
/// facing `facing` (`None`: face the direction of travel) for `duration` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Seconds this command is held.
    pub duration: f32,
    /// Desired ground velocity.
    pub velocity: Vec2,
    /// Desired facing, or follow the velocity.
    pub facing: Option<f32>,
    /// Half-life of the velocity spring for this command (s): shorter is snappier.
    pub halflife: f32,
}

/// Critically damped spring step (Holden's "spring damper exact"), for a
/// value `x` with velocity `v` towards `goal`.
pub fn spring_step(x: &mut f32, v: &mut f32, goal: f32, halflife: f32, dt: f32) {
    let y = 4.0 * std::f32::consts::LN_2 / halflife.max(1e-4) / 2.0;
    let j0 = *x - goal;
    let j1 = *v + j0 * y;
    let e = (-y * dt).exp();
    *x = e * (j0 + j1 * dt) + goal;
    *v = e * (*v - j1 * y * dt);
}

/// Integrates a control program into a root path of `frames` frames,
/// starting at `start` facing `start_yaw` with `start_velocity`.
/// `facing_halflife` sets how much the facing lags the velocity.
pub fn integrate(
    commands: &[Command],
    frames: usize,
    start: Vec2,
    start_yaw: f32,
    start_velocity: Vec2,
    facing_halflife: f32,
) -> Vec<RootKey> {
    let dt = 1.0 / FPS;
    let mut out = Vec::with_capacity(frames);
    let (mut vx, mut vz) = (start_velocity.x, start_velocity.y);
    let (mut ax, mut az) = (0.0f32, 0.0f32);
    let mut pos = start;
    let mut yaw = start_yaw;
    let mut yaw_rate = 0.0f32;
    let mut cmd_index = 0usize;
    let mut cmd_left = commands
        .first()
        .map(|c| c.duration)
        .unwrap_or(f32::INFINITY);
    for _ in 0..frames {
        out.push(RootKey {
            position: pos,
            velocity: Vec2::new(vx, vz),
            yaw,
        });
        while cmd_left <= 0.0 && cmd_index + 1 < commands.len() {
            cmd_index += 1;
            cmd_left += commands[cmd_index].duration;
        }
        let cmd = commands.get(cmd_index).copied().unwrap_or(Command {
            duration: f32::INFINITY,
            velocity: Vec2::ZERO,
            facing: None,
            halflife: 0.4,
        });
        cmd_left -= dt;
        spring_step(&mut vx, &mut ax, cmd.velocity.x, cmd.halflife, dt);
        spring_step(&mut vz, &mut az, cmd.velocity.y, cmd.halflife, dt);
        pos += Vec2::new(vx, vz) * dt;
        let speed = Vec2::new(vx, vz).length();
        let goal = match cmd.facing {
            Some(f) => f,
            None if speed > 0.25 => vx.atan2(vz),
            None => yaw,
        };
        // Spring on the wrapped difference so the facing takes the short way round.
        let mut rel = 0.0f32;
        let goal_rel = wrap_angle(goal - yaw);
        spring_step(&mut rel, &mut yaw_rate, goal_rel, facing_halflife, dt);
        yaw = wrap_angle(yaw + rel);
    }
    out
}

/// The yaw rate (rad/s) of a path at frame `i`, by central differences.
pub fn yaw_rate(path: &[RootKey], i: usize) -> f32 {
    let a = path[i.saturating_sub(1)].yaw;
    let b = path[(i + 1).min(path.len() - 1)].yaw;
    let n = ((i + 1).min(path.len() - 1) - i.saturating_sub(1)).max(1) as f32;
    wrap_angle(b - a) * FPS / n
}

/// Ground acceleration (m/s²) of a path at frame `i`.
pub fn acceleration(path: &[RootKey], i: usize) -> Vec2 {
    let a = path[i.saturating_sub(1)].velocity;
    let b = path[(i + 1).min(path.len() - 1)].velocity;
    let n = ((i + 1).min(path.len() - 1) - i.saturating_sub(1)).max(1) as f32;
    (b - a) * FPS / n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn springs_converge_without_overshoot() {
        let (mut x, mut v) = (0.0f32, 0.0f32);
        let mut max = 0.0f32;
        for _ in 0..300 {
            spring_step(&mut x, &mut v, 1.0, 0.3, 1.0 / 30.0);
            max = max.max(x);
        }
        assert!((x - 1.0).abs() < 1e-4 && max <= 1.0 + 1e-4);
    }

    #[test]
    fn path_follows_commands_and_facing_follows_velocity() {
        let cmds = [Command {
            duration: 3.0,
            velocity: Vec2::new(3.0, 0.0),
            facing: None,
            halflife: 0.3,
        }];
        let p = integrate(&cmds, 90, Vec2::ZERO, 0.0, Vec2::ZERO, 0.15);
        let last = p.last().unwrap();
        assert!((last.speed() - 3.0).abs() < 0.05);
        assert!(
            (last.yaw - std::f32::consts::FRAC_PI_2).abs() < 0.05,
            "{}",
            last.yaw
        );
        assert!(last.position.x > 6.0);
        // Positions are continuous.
        for w in p.windows(2) {
            assert!((w[1].position - w[0].position).length() < 0.2);
        }
    }
}
