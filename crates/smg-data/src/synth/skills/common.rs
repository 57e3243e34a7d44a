//! Helpers every skill uses: random starts, control programs, touch planning.

use crate::synth::ball::BallTrack;
use crate::synth::feet::{FootSeg, FootTrack, Side, Waypoint};
use crate::synth::gait::root_at;
use crate::synth::path::{Command, RootKey};
use crate::synth::player::PlayerStyle;
use glam::{Quat, Vec2, Vec3};
use smg_core::{Rng, Skeleton, FPS};
use smg_physics::{BallParams, BallState};

/// Shared inputs of a skill builder.
pub struct SkillCtx<'a> {
    /// Random stream of this clip.
    pub rng: &'a mut Rng,
    /// The player.
    pub style: &'a PlayerStyle,
    /// The player's skeleton.
    pub skel: &'a Skeleton,
    /// Ball physics.
    pub params: BallParams,
}

/// Frames in `seconds`.
pub fn frames_for(seconds: f32) -> usize {
    (seconds * FPS).round() as usize
}

/// Snaps a time to the nearest frame time.
pub fn snap(t: f32) -> f32 {
    (t * FPS).round() / FPS
}

/// A random start position near the origin and a random heading.
pub fn random_start(rng: &mut Rng) -> (Vec2, f32) {
    (
        Vec2::new(rng.range(-6.0, 6.0), rng.range(-6.0, 6.0)),
        rng.range(-std::f32::consts::PI, std::f32::consts::PI),
    )
}

/// Unit ground vector of a yaw.
pub fn dir2(yaw: f32) -> Vec2 {
    Vec2::new(yaw.sin(), yaw.cos())
}

/// The ground direction of travel at time `t` (facing if nearly still).
pub fn travel_dir(path: &[RootKey], t: f32) -> Vec3 {
    let r = root_at(path, t);
    let d = if r.speed() > 0.4 {
        r.velocity.normalize()
    } else {
        dir2(r.yaw)
    };
    Vec3::new(d.x, 0.0, d.y)
}

/// The ball-of-foot position of a track at time `t`.
pub fn toe_at(track: &FootTrack, t: f32) -> Vec3 {
    let k = track.eval(t);
    k.ankle + k.rotation() * track.toe_offset
}

/// The ankle position that puts the ball of the foot at `toe`.
pub fn ankle_for_toe(track: &FootTrack, toe: Vec3, yaw: f32, pitch: f32) -> Vec3 {
    toe - Quat::from_rotation_y(yaw) * (Quat::from_rotation_x(pitch) * track.toe_offset)
}

/// A waypoint that puts the ball of the foot at `toe`.
pub fn toe_waypoint(track: &FootTrack, t: f32, toe: Vec3, yaw: f32, pitch: f32) -> Waypoint {
    Waypoint {
        t,
        ankle: ankle_for_toe(track, toe, yaw, pitch),
        yaw,
        pitch,
    }
}

/// Yaw of a ground direction.
pub fn yaw_of_dir(d: Vec3) -> f32 {
    d.x.atan2(d.z)
}

/// All swings of both feet, sorted by lift-off: (foot, lift-off, touch-down).
pub fn swings(feet: &[FootTrack; 2]) -> Vec<(Side, f32, f32)> {
    let mut out = Vec::new();
    for side in [Side::Left, Side::Right] {
        for s in &feet[side.index()].segs {
            if let FootSeg::Swing(sw) = s {
                out.push((side, sw.t0, sw.t1));
            }
        }
    }
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// A random dribble/run control program of about `seconds`, at close-control
/// speeds (1.2–3.2 m/s) or speed-dribble speeds (3.5–6.3 m/s): straight runs,
/// curves, sharp turns with a plant, speed changes and the odd stop.
pub fn random_program(rng: &mut Rng, seconds: f32, start_yaw: f32, fast: bool) -> Vec<Command> {
    let mut cmds = Vec::new();
    let mut t = 0.0;
    let mut heading = start_yaw;
    let speed = |rng: &mut Rng| {
        if fast {
            rng.range(3.5, 6.3)
        } else {
            rng.range(1.2, 3.2)
        }
    };
    while t < seconds {
        let seg = rng.range(1.4, 3.0);
        let v = speed(rng);
        let kind = rng.uniform();
        if kind < 0.35 {
            cmds.push(Command {
                duration: seg,
                velocity: dir2(heading) * v,
                facing: None,
                halflife: rng.range(0.3, 0.6),
            });
        } else if kind < 0.68 {
            let rate = rng.sign()
                * if fast {
                    rng.range(0.25, 0.7)
                } else {
                    rng.range(0.4, 1.3)
                };
            let steps = (seg / 0.2).ceil() as usize;
            for _ in 0..steps {
                heading += rate * 0.2;
                cmds.push(Command {
                    duration: 0.2,
                    velocity: dir2(heading) * v,
                    facing: None,
                    halflife: 0.35,
                });
            }
        } else if kind < 0.88 {
            // Sharp turn: brake, plant, go.
            cmds.push(Command {
                duration: 0.45,
                velocity: dir2(heading) * 0.6,
                facing: None,
                halflife: 0.22,
            });
            heading += rng.sign() * rng.range(1.4, 2.7);
            cmds.push(Command {
                duration: seg,
                velocity: dir2(heading) * v,
                facing: None,
                halflife: 0.3,
            });
        } else {
            cmds.push(Command {
                duration: rng.range(0.8, 1.5),
                velocity: Vec2::ZERO,
                facing: None,
                halflife: 0.35,
            });
            cmds.push(Command {
                duration: seg,
                velocity: dir2(heading) * v,
                facing: None,
                halflife: 0.45,
            });
        }
        t = cmds.iter().map(|c| c.duration).sum::<f32>();
    }
    cmds
}

/// Plans dribble touches between `from` and `until`: on the gait's swings,
/// every stride in close control and every few at speed, mostly with the
/// preferred foot. Each touch is solved so the ball rolls to where the next
/// touching foot will be; the last one rolls to `final_target` (position,
/// time) if given, else ahead of the player. The touching foot's swing is
/// bent to meet the ball. With `place_initial` the ball's initial state is
/// chosen so that it rolls into the first touch; otherwise the first touch
/// waits for a swing that finds the ball. Returns the touch times.
pub fn plan_touches(
    ctx: &mut SkillCtx,
    path: &[RootKey],
    feet: &mut [FootTrack; 2],
    ball: &mut BallTrack,
    from: f32,
    until: f32,
    final_target: Option<(Vec3, f32)>,
    place_initial: bool,
) -> Vec<f32> {
    let style = ctx.style;
    let mut chosen: Vec<(Side, f32)> = Vec::new();
    let mut last = f32::NEG_INFINITY;
    let mut want = if ctx.rng.chance(style.foot_bias) {
        style.foot
    } else {
        style.foot.other()
    };
    for (side, t0, t1) in swings(feet) {
        let tc = snap(t0 + 0.72 * (t1 - t0));
        if tc < from || tc > until || t1 - t0 < 0.18 || tc <= t0 || tc >= t1 {
            continue;
        }
        let r = root_at(path, tc);
        let speed = r.speed();
        if speed < 0.5 {
            continue;
        }
        let freq = style.stride_frequency(speed);
        let strides = if speed < 3.3 {
            style.close_touch_strides
        } else {
            style.speed_touch_strides
        } as f32;
        if tc - last < (strides - 0.5) / freq {
            continue;
        }
        if side != want {
            continue;
        }
        // The first touch must find the ball where the foot goes (after a
        // trick or a stop the ball may be elsewhere): meet it or wait.
        if chosen.is_empty() && !place_initial {
            let toe = toe_at(&feet[side.index()], tc);
            let b = ball.state_at(tc).position;
            if Vec2::new(b.x - toe.x, b.z - toe.z).length() > 0.45 {
                continue;
            }
        }
        chosen.push((side, tc));
        last = tc;
        want = if ctx.rng.chance(style.foot_bias) {
            style.foot
        } else {
            style.foot.other()
        };
    }
    // Targets from the nominal feet: the ball just in front of the toe.
    let targets: Vec<Vec3> = chosen
        .iter()
        .map(|(side, tc)| {
            let toe = toe_at(&feet[side.index()], *tc);
            let d = travel_dir(path, *tc);
            Vec3::new(toe.x + d.x * 0.115, ctx.params.radius, toe.z + d.z * 0.115)
        })
        .collect();
    if place_initial {
        if let (Some(&(_, t0)), Some(&c0)) = (chosen.first(), targets.first()) {
            let r0 = path[0];
            let d = travel_dir(path, 0.0);
            ball.initial = ball_rolling_into(
                &ctx.params,
                c0,
                t0,
                d,
                (0.3 + r0.speed() * t0 * 0.9).min(1.6),
            );
        }
    }
    let foot_h = ctx.skel.foot_height() + 0.04;
    for (k, (side, tc)) in chosen.iter().enumerate() {
        let at = ball.state_at(*tc).position;
        let (next_pos, next_t) = match chosen.get(k + 1) {
            Some((_, tn)) => (targets[k + 1], *tn),
            None => final_target.unwrap_or_else(|| {
                let tn = tc + 1.3;
                let r = root_at(path, tn);
                let d = travel_dir(path, tn);
                (Vec3::new(r.position.x, 0.0, r.position.y) + d * 0.9, tn)
            }),
        };
        let v = ball.solve_roll(*tc, next_pos, next_t);
        let kick = if v.length() > 1e-3 {
            v.normalize()
        } else {
            travel_dir(path, *tc)
        };
        let inside = ctx.rng.chance(0.6);
        let yaw = yaw_of_dir(kick) + if inside { side.sign() * 0.55 } else { 0.0 };
        let toe = Vec3::new(at.x - kick.x * 0.115, foot_h, at.z - kick.z * 0.115);
        let track = &mut feet[side.index()];
        let w = toe_waypoint(track, *tc, toe, yaw, 0.2);
        track.add_waypoint(w);
        ball.touch(*tc, *side, v, None);
    }
    chosen.iter().map(|c| c.1).collect()
}

/// A ball placed so that, rolling freely from t = 0, it reaches `target` at
/// `t_target`, starting `lead` metres behind the target along `dir`.
pub fn ball_rolling_into(
    params: &BallParams,
    target: Vec3,
    t_target: f32,
    dir: Vec3,
    lead: f32,
) -> BallState {
    let start = target - dir * lead;
    let probe = BallTrack::new(*params, BallState::resting(start.x, start.z, params));
    let v = probe.solve_roll(0.0, target, t_target);
    let mut s = BallState::resting(start.x, start.z, params);
    s.velocity = v;
    s.spin = smg_physics::rolling_spin(v, params.radius);
    s
}
