//! The ball's timeline in a clip: the simulator between foot events, the
//! foot's own path while a sole holds the ball, and touches that are solved
//! so the ball arrives where a foot will be.

use super::feet::Side;
use glam::Vec3;
use smg_core::FPS;
use smg_physics::{rolling_spin, BallParams, BallSim, BallState};

/// What happened to the ball at an event.
#[derive(Clone, Debug, PartialEq)]
pub enum BallEvent {
    /// A foot set the ball's velocity at time `t`.
    Touch {
        /// Time, s.
        t: f32,
        /// The foot.
        foot: Side,
    },
    /// A sole carried the ball along `path` (time, centre) from `t0` to `t1`.
    Hold {
        /// Start time.
        t0: f32,
        /// End time.
        t1: f32,
        /// The foot.
        foot: Side,
        /// Ball centres over the hold, in time order.
        path: Vec<(f32, Vec3)>,
    },
}

impl BallEvent {
    /// Time after which the simulator takes over again.
    pub fn end(&self) -> f32 {
        match self {
            BallEvent::Touch { t, .. } => *t,
            BallEvent::Hold { t1, .. } => *t1,
        }
    }
}

/// The ball over a clip: an initial state and foot events in time order.
#[derive(Clone, Debug)]
pub struct BallTrack {
    /// Physics parameters.
    pub params: BallParams,
    /// State at t = 0.
    pub initial: BallState,
    /// Events with the state right after each.
    pub events: Vec<(BallEvent, BallState)>,
}

/// One sampled frame of the ball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallSample {
    /// State at the frame time.
    pub state: BallState,
    /// Which feet touch it at this frame (events, not thresholds).
    pub contact: [bool; 2],
}

impl BallTrack {
    /// A ball that starts in `initial`.
    pub fn new(params: BallParams, initial: BallState) -> Self {
        BallTrack {
            params,
            initial,
            events: Vec::new(),
        }
    }

    /// End time of the last event (0 if none).
    pub fn last_event_time(&self) -> f32 {
        self.events.last().map(|(e, _)| e.end()).unwrap_or(0.0)
    }

    /// The ball's state at time `t`.
    pub fn state_at(&self, t: f32) -> BallState {
        for (e, after) in self.events.iter().rev() {
            if let BallEvent::Hold { t0, t1, path, .. } = e {
                if t >= *t0 && t < *t1 {
                    return hold_state(path, t, self.params.radius);
                }
            }
            if e.end() <= t {
                let mut sim = BallSim::new(self.params, *after);
                sim.advance(t - e.end());
                return sim.state;
            }
        }
        let mut sim = BallSim::new(self.params, self.initial);
        sim.advance(t);
        sim.state
    }

    /// A touch at `t` (after every earlier event) giving the ball `velocity`
    /// and `spin` (rolling spin if `None`).
    pub fn touch(&mut self, t: f32, foot: Side, velocity: Vec3, spin: Option<Vec3>) {
        let mut s = self.state_at(t);
        s.velocity = velocity;
        s.spin = spin.unwrap_or_else(|| rolling_spin(velocity, self.params.radius));
        self.events.push((BallEvent::Touch { t, foot }, s));
    }

    /// A sole hold over `path` (at least two samples, in time order).
    pub fn hold(&mut self, foot: Side, path: Vec<(f32, Vec3)>) {
        let (Some(&(t0, _)), Some(&(t1, _))) = (path.first(), path.last()) else {
            return;
        };
        let end = hold_state(&path, t1, self.params.radius);
        self.events
            .push((BallEvent::Hold { t0, t1, foot, path }, end));
    }

    /// The ground velocity a touch at `t` must give so that the rolling ball is
    /// at `target` (its ground projection) at `t_target`, found by bisection
    /// on the speed against the simulator itself. Aims straight at the target.
    pub fn solve_roll(&self, t: f32, target: Vec3, t_target: f32) -> Vec3 {
        let start = self.state_at(t);
        let to = Vec3::new(
            target.x - start.position.x,
            0.0,
            target.z - start.position.z,
        );
        let dist = to.length();
        if dist < 1e-3 {
            return Vec3::ZERO;
        }
        let dir = to / dist;
        let dur = (t_target - t).max(1.0 / FPS);
        let travelled = |speed: f32| {
            let mut sim = BallSim::new(
                self.params,
                BallState {
                    velocity: dir * speed,
                    spin: rolling_spin(dir * speed, self.params.radius),
                    ..start
                },
            );
            sim.advance(dur);
            (sim.state.position - start.position).dot(dir)
        };
        let (mut lo, mut hi) = (0.0f32, 16.0f32);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if travelled(mid) < dist {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        dir * 0.5 * (lo + hi)
    }

    /// Samples `frames` frames at 30 Hz with event contacts.
    pub fn sample(&self, frames: usize) -> Vec<BallSample> {
        let mut out: Vec<BallSample> = (0..frames)
            .map(|i| BallSample {
                state: self.state_at(i as f32 / FPS),
                contact: [false; 2],
            })
            .collect();
        for (e, _) in &self.events {
            match e {
                BallEvent::Touch { t, foot } => {
                    let i = (t * FPS).round() as usize;
                    if let Some(s) = out.get_mut(i) {
                        s.contact[foot.index()] = true;
                    }
                }
                BallEvent::Hold { t0, t1, foot, .. } => {
                    let a = (t0 * FPS).round() as usize;
                    let b = (t1 * FPS).round() as usize;
                    for s in out
                        .iter_mut()
                        .take(b.min(frames.saturating_sub(1)) + 1)
                        .skip(a)
                    {
                        s.contact[foot.index()] = true;
                    }
                }
            }
        }
        out
    }
}

fn hold_state(path: &[(f32, Vec3)], t: f32, radius: f32) -> BallState {
    let k = path
        .iter()
        .rposition(|(pt, _)| *pt <= t)
        .unwrap_or(0)
        .min(path.len().saturating_sub(2));
    let (ta, a) = path[k];
    let (tb, b) = path[(k + 1).min(path.len() - 1)];
    let u = if tb > ta {
        ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut position = a.lerp(b, u);
    position.y = radius;
    let mut velocity = if tb > ta {
        (b - a) / (tb - ta)
    } else {
        Vec3::ZERO
    };
    velocity.y = 0.0;
    BallState {
        position,
        velocity,
        spin: rolling_spin(velocity, radius),
        rotation: glam::Quat::IDENTITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solved_roll_arrives() {
        let p = BallParams::grass();
        let mut b = BallTrack::new(p, BallState::resting(0.0, 0.0, &p));
        let target = Vec3::new(3.0, 0.0, 1.0);
        let v = b.solve_roll(0.2, target, 1.4);
        b.touch(0.2, Side::Right, v, None);
        let s = b.state_at(1.4);
        assert!((Vec3::new(s.position.x, 0.0, s.position.z) - target).length() < 0.005);
        // Before the touch it rests; afterwards it only slows down.
        assert!(b.state_at(0.1).velocity.length() < 1e-6);
        assert!(b.state_at(1.0).velocity.length() < v.length());
    }

    #[test]
    fn holds_carry_the_ball_and_release_it() {
        let p = BallParams::grass();
        let mut b = BallTrack::new(p, BallState::resting(0.0, 0.0, &p));
        b.hold(
            Side::Left,
            vec![
                (0.5, Vec3::new(0.0, 0.11, 0.0)),
                (1.0, Vec3::new(0.0, 0.11, -0.5)),
            ],
        );
        assert!((b.state_at(0.75).position.z + 0.25).abs() < 1e-5);
        let after = b.state_at(1.2);
        assert!(after.position.z < -0.5 && after.velocity.z < 0.0);
        let s = b.sample(40);
        assert!(s[20].contact[0] && !s[35].contact[0] && !s[20].contact[1]);
    }
}
