//! The footstep planner: footholds from the root path, one foot at a time.
//!
//! Each stance foot is planted where the root will be at mid-stance, offset
//! sideways by half the step width, and stays put until lift-off. Stride
//! frequency and duty factor follow the player's curves; below walking speed
//! the planner steps only when a foot is far from where it belongs (turning
//! on the spot, shuffling), so standing players keep still feet.

use super::feet::{FootTrack, Side};
use super::path::RootKey;
use super::player::PlayerStyle;
use glam::{Quat, Vec2, Vec3};
use smg_core::rotation::wrap_angle;
use smg_core::{Skeleton, FPS};

/// Shortest swing the planner shortens a step to before a choreographed window, s.
const MIN_SETTLING_SWING_S: f32 = 0.16;

/// Speed below which the planner idles.
pub const IDLE_SPEED: f32 = 0.3;

/// Samples a root path at time `t` (linear between frames, extrapolated past the end).
pub fn root_at(path: &[RootKey], t: f32) -> RootKey {
    let f = t * FPS;
    if f <= 0.0 {
        return path[0];
    }
    let last = path.len() - 1;
    if f >= last as f32 {
        let k = path[last];
        return RootKey {
            position: k.position + k.velocity * (t - last as f32 / FPS),
            ..k
        };
    }
    let i = f.floor() as usize;
    let u = f - i as f32;
    let (a, b) = (path[i], path[i + 1]);
    RootKey {
        position: a.position.lerp(b.position, u),
        velocity: a.velocity.lerp(b.velocity, u),
        yaw: a.yaw + wrap_angle(b.yaw - a.yaw) * u,
    }
}

/// Where a foot belongs under a root key: beside the root, half a step width out.
pub fn natural_ankle(root: &RootKey, side: Side, half_width: f32, ankle_height: f32) -> Vec3 {
    let q = Quat::from_rotation_y(root.yaw);
    let p = Vec3::new(root.position.x, 0.0, root.position.y)
        + q * Vec3::new(side.sign() * half_width, 0.0, -0.02);
    Vec3::new(p.x, ankle_height, p.z)
}

/// Half the step width at `speed` (narrower when running).
pub fn half_width(style: &PlayerStyle, speed: f32) -> f32 {
    style.step_width * (1.0 - 0.12 * speed).clamp(0.35, 1.0)
}

/// Initial feet under the first root key. A standing start plants both feet
/// beside the root; a moving start begins mid-stride as a steady gait would
/// be: the trailing foot planted under the root, the leading one in the air
/// on its way to the next foothold.
pub fn initial_feet(path: &[RootKey], style: &PlayerStyle, skel: &Skeleton) -> [FootTrack; 2] {
    use smg_core::skeleton::joint::{L_FOOT, R_FOOT};
    let ah = skel.ankle_height();
    let r = path[0];
    let toe = |side: Side| skel.offsets[if side == Side::Left { L_FOOT } else { R_FOOT }];
    let speed = r.speed();
    if speed < IDLE_SPEED {
        let make = |side: Side| {
            FootTrack::planted(
                natural_ankle(&r, side, half_width(style, 0.0), ah),
                r.yaw + side.sign() * style.toe_out,
                0.0,
                toe(side),
            )
        };
        return [make(Side::Left), make(Side::Right)];
    }
    let period = 1.0 / style.stride_frequency(speed);
    let stance = style.duty_factor(speed) * period;
    let swing = ((1.0 - style.duty_factor(speed)) * period).max(0.24);
    let hw = half_width(style, speed);
    // Extrapolate the root backwards at its current velocity.
    let root_at_time = |t: f32| {
        if t >= 0.0 {
            root_at(path, t)
        } else {
            RootKey {
                position: r.position + r.velocity * t,
                ..r
            }
        }
    };
    let trailing = Side::Left;
    let leading = Side::Right;
    let yaw_of = |k: &RootKey, side: Side| {
        k.yaw + side.sign() * style.toe_out * (1.0 - 0.1 * speed).max(0.3)
    };
    let mid_a = root_at_time(0.0);
    let a = FootTrack::planted(
        natural_ankle(&mid_a, trailing, hw, ah),
        yaw_of(&mid_a, trailing),
        -stance,
        toe(trailing),
    );
    // The leading foot left its previous plant half a stride ago.
    let prev = root_at_time(-0.5 * period);
    let mut b = FootTrack::planted(
        natural_ankle(&prev, leading, hw, ah),
        yaw_of(&prev, leading),
        -period,
        toe(leading),
    );
    let t_lo = -0.5 * period + 0.5 * stance;
    let t_td = t_lo + swing;
    let next = root_at_time(t_td + 0.5 * stance);
    let lift = (0.05 + 0.03 * speed.min(6.0)) * style.knee_lift * skel.pelvis_height();
    b.step(
        t_lo,
        t_td,
        Vec::new(),
        lift,
        natural_ankle(&next, leading, hw, ah),
        yaw_of(&next, leading),
        (0.45 * stance).min(0.16),
        (0.35 + 0.06 * speed).min(0.75),
    );
    [a, b]
}

/// Plans steps for both feet over `path` from time `from` until `until`:
/// no swing that starts in this span lands after `until`, so a skill can
/// choreograph the feet from `until` on and call this again afterwards.
/// At `from`, the foot furthest behind (along the travel direction) steps first.
pub fn plan(
    path: &[RootKey],
    style: &PlayerStyle,
    skel: &Skeleton,
    feet: &mut [FootTrack; 2],
    from: f32,
    until: f32,
) {
    let ah = skel.ankle_height();
    let dt = 1.0 / FPS;
    let duration = path.len() as f32 * dt;
    let r = root_at(path, from);
    let fwd = Vec2::new(r.yaw.sin(), r.yaw.cos());
    let ahead = |feet: &[FootTrack; 2], s: Side| {
        feet[s.index()]
            .last_plant()
            .map(|p| Vec2::new(p.ankle.x, p.ankle.z).dot(fwd))
            .unwrap_or(0.0)
    };
    let mut next_foot = if ahead(feet, Side::Left) <= ahead(feet, Side::Right) {
        Side::Left
    } else {
        Side::Right
    };
    // Do not lift a foot that has only just landed.
    let landed =
        |feet: &[FootTrack; 2], s: Side| feet[s.index()].last_plant().map(|p| p.t0).unwrap_or(0.0);
    let start_speed = r.speed();
    let first_delay = if from > 0.0 {
        0.05
    } else if start_speed >= IDLE_SPEED {
        0.5 * style.duty_factor(start_speed) / style.stride_frequency(start_speed)
    } else {
        0.12
    };
    let mut next_lo = (from + first_delay).max(landed(feet, next_foot) + 0.08);
    let mut i = (from * FPS).ceil() as usize;
    while i < path.len() {
        let t = i as f32 * dt;
        if t >= until {
            break;
        }
        // Step early if the foot due next is being left behind (accelerating starts).
        let leg = skel.thigh() + skel.shank();
        let rk = root_at(path, t + 0.1);
        let fwd_now = Vec2::new(rk.yaw.sin(), rk.yaw.cos());
        let trailing = feet[next_foot.index()]
            .last_plant()
            .filter(|p| p.t0 <= t)
            .map(|p| {
                let d = glam::Vec2::new(p.ankle.x - rk.position.x, p.ankle.z - rk.position.y);
                (d.length(), d.dot(fwd_now))
            });
        let left_behind = trailing
            .map(|(d, along)| d > 0.42 * leg && along < 0.0)
            .unwrap_or(false)
            && t > from + 0.04;
        if t + 1e-5 < next_lo && !left_behind {
            i += 1;
            continue;
        }
        let speed = root_at(path, t + 0.15)
            .speed()
            .max(path[i].speed())
            .max(root_at(path, t + 0.3).speed());
        let freq = style.stride_frequency(speed);
        let period = 1.0 / freq;
        let duty = style.duty_factor(speed);
        let mut swing = ((1.0 - duty) * period).max(0.24);
        let stance = duty * period;
        // Before a choreographed window, a step that would land late is
        // shortened (quick settling steps) rather than dropped, so no foot is
        // left planted far behind a decelerating body.
        if t + swing > until {
            if until - t >= MIN_SETTLING_SWING_S {
                swing = until - t;
            } else {
                break;
            }
        }
        let t_td = t + swing;
        let side = next_foot;
        // A foot still in the air (its next plant not begun) cannot step.
        if feet[side.index()]
            .last_plant()
            .map(|p| p.t0 > t)
            .unwrap_or(true)
        {
            i += 1;
            continue;
        }
        let idle = speed < IDLE_SPEED;
        if idle {
            let r = path[i];
            let hw = half_width(style, 0.0);
            let err = |s: Side| {
                feet[s.index()]
                    .last_plant()
                    .map(|p| {
                        let n = natural_ankle(&r, s, hw, ah);
                        let yaw_err = wrap_angle(p.yaw - (r.yaw + s.sign() * style.toe_out)).abs();
                        (p.ankle - n).length() + 0.25 * yaw_err
                    })
                    .unwrap_or(0.0)
            };
            let (el, er) = (err(Side::Left), err(Side::Right));
            if el.max(er) < 0.14 || t < from + 0.2 {
                i += 1;
                continue;
            }
            // Step the foot that is further off.
            let worst = if el >= er { Side::Left } else { Side::Right };
            if worst != side {
                next_foot = worst;
                continue;
            }
        }
        // Foothold: where the root will be at mid-stance.
        let mid = root_at(path, (t_td + 0.5 * stance).min(duration + 0.5));
        let hw = half_width(style, speed);
        let ankle = natural_ankle(&mid, side, hw, ah);
        let yaw = mid.yaw + side.sign() * style.toe_out * (1.0 - 0.1 * speed).max(0.3);
        let lift = (0.05 + 0.03 * speed.min(6.0)) * style.knee_lift * skel.pelvis_height();
        let heel_time = (0.45 * stance).min(0.16);
        let max_pitch = (0.35 + 0.06 * speed).min(0.75);
        feet[side.index()].step(t, t_td, Vec::new(), lift, ankle, yaw, heel_time, max_pitch);
        next_foot = side.other();
        next_lo = if idle { t_td + 0.1 } else { t + 0.5 * period };
        i += 1;
    }
}

/// Plans the whole path with no choreographed windows.
pub fn plan_all(path: &[RootKey], style: &PlayerStyle, skel: &Skeleton, feet: &mut [FootTrack; 2]) {
    plan(path, style, skel, feet, 0.0, f32::INFINITY);
}

/// A step of `side` with the default swing shape, for choreography.
pub fn default_step(
    feet: &mut [FootTrack; 2],
    style: &PlayerStyle,
    skel: &Skeleton,
    side: Side,
    t_lo: f32,
    t_td: f32,
    ankle: Vec3,
    yaw: f32,
    waypoints: Vec<super::feet::Waypoint>,
) {
    let lift = 0.07 * style.knee_lift * skel.pelvis_height();
    feet[side.index()].step(t_lo, t_td, waypoints, lift, ankle, yaw, 0.1, 0.35);
}
