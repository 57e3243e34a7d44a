//! Goals: posts, crossbar and net at the real size (7.32 × 2.44 m between
//! the posts), the ball's collisions with them, and the goal itself (the
//! whole ball over the line between the posts and under the bar). The
//! pitch (105 × 68 m) repeats in both directions, so every tile has a goal
//! at each end.

use crate::{BallSim, BallState};
use glam::{Vec2, Vec3};

/// Inside width between the posts, m.
pub const GOAL_WIDTH_M: f32 = 7.32;
/// Inside height under the crossbar, m.
pub const GOAL_HEIGHT_M: f32 = 2.44;
/// Radius of the posts and the crossbar (12 cm round posts), m.
pub const POST_RADIUS_M: f32 = 0.06;
/// How far the net reaches behind the goal line, m.
pub const NET_DEPTH_M: f32 = 2.0;
/// Pitch length (between the goal lines), m.
pub const PITCH_LENGTH_M: f32 = 105.0;
/// Pitch width, m.
pub const PITCH_WIDTH_M: f32 = 68.0;
/// Share of the normal speed a post or the bar gives back.
const WOODWORK_RESTITUTION: f32 = 0.6;
/// Share of the normal speed the net gives back (it catches the ball).
const NET_RESTITUTION: f32 = 0.05;
/// Share of the along-the-net speed the net keeps at each touch.
const NET_FRICTION_KEEP: f32 = 0.6;

/// One goal: its centre on the goal line and which way its net points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// x of the goal's centre, m.
    pub centre_x: f32,
    /// z of the goal line, m.
    pub line_z: f32,
    /// +1 when the net lies at larger z than the line, −1 otherwise.
    pub outward: f32,
}

/// What the ball touched in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GoalContact {
    /// It bounced off a post.
    pub post: bool,
    /// It bounced off the crossbar.
    pub crossbar: bool,
    /// It touched the net.
    pub net: bool,
    /// It is wholly over the line between the posts and under the bar.
    pub in_goal: bool,
}

impl GoalContact {
    fn merge(&mut self, o: GoalContact) {
        self.post |= o.post;
        self.crossbar |= o.crossbar;
        self.net |= o.net;
        self.in_goal |= o.in_goal;
    }
}

/// The goal nearest to a point (world x, z) on the repeating pitch centred
/// on the origin: the end of the point's own tile it is closer to.
pub fn nearest_goal(x: f32, z: f32) -> Goal {
    goal_of_tile(x, z, z)
}

/// The goal at the end of the tile that holds the player (world `player_x`,
/// `player_z`, as the page draws one tile around the player) towards a ball
/// at world z `ball_z`. Goal lines of neighbouring tiles coincide, back to
/// back: judging a ball just over the line by its own position would pick
/// the neighbour's goal, whose net lies on the other side.
pub fn goal_of_tile(player_x: f32, player_z: f32, ball_z: f32) -> Goal {
    let tile_x = (player_x / PITCH_WIDTH_M).round() * PITCH_WIDTH_M;
    let tile_z = (player_z / PITCH_LENGTH_M).round() * PITCH_LENGTH_M;
    let outward = if ball_z >= tile_z { 1.0 } else { -1.0 };
    Goal {
        centre_x: tile_x,
        line_z: tile_z + outward * PITCH_LENGTH_M / 2.0,
        outward,
    }
}

/// Pushes the ball out of a round bar (axis through `axis` along `along`)
/// and reflects its normal speed; true on contact.
fn bounce_off_bar(s: &mut BallState, radius: f32, axis: Vec3, along: Vec3) -> bool {
    let rel = s.position - axis;
    let radial = rel - along * rel.dot(along);
    let dist = radial.length();
    let reach = radius + POST_RADIUS_M;
    if dist >= reach || dist < 1e-6 {
        return false;
    }
    let n = radial / dist;
    s.position += n * (reach - dist);
    let vn = s.velocity.dot(n);
    if vn < 0.0 {
        s.velocity -= n * vn * (1.0 + WOODWORK_RESTITUTION);
    }
    true
}

impl Goal {
    /// The ball's position in the goal's frame: x across (0 at the centre),
    /// y up, depth behind the line (positive inside the net).
    fn local(&self, p: Vec3) -> Vec3 {
        Vec3::new(p.x - self.centre_x, p.y, (p.z - self.line_z) * self.outward)
    }

    /// Whether a local point lies in the net's volume (behind the line,
    /// between the posts, under the bar, in front of the back of the net).
    fn in_net(l: Vec3) -> bool {
        l.z > 0.0 && l.z < NET_DEPTH_M && l.x.abs() < GOAL_WIDTH_M / 2.0 && l.y < GOAL_HEIGHT_M
    }

    /// Collides a ball of `radius` with the posts, the crossbar and the net
    /// after an integration step that moved it from `previous`, and says
    /// whether it is in the goal. A ball enters the net only through the
    /// mouth; one that meets the net from outside (from above, the side or
    /// behind) drops off it.
    pub fn collide(&self, s: &mut BallState, previous: Vec3, radius: f32) -> GoalContact {
        let mut c = GoalContact::default();
        let half = GOAL_WIDTH_M / 2.0 + POST_RADIUS_M;
        let top = GOAL_HEIGHT_M + POST_RADIUS_M;
        let line = |x: f32, y: f32| Vec3::new(x, y, self.line_z);
        // Posts (vertical), then the bar (across, on top of them).
        for side in [-1.0f32, 1.0] {
            let post = line(self.centre_x + side * half, 0.0);
            if s.position.y <= top && bounce_off_bar(s, radius, post, Vec3::Y) {
                c.post = true;
            }
        }
        if (s.position.x - self.centre_x).abs() <= half
            && bounce_off_bar(s, radius, line(self.centre_x, top), Vec3::X)
        {
            c.crossbar = true;
        }
        let (before, now) = (self.local(previous), self.local(s.position));
        let entered_by_the_mouth = before.z <= 0.0;
        if Goal::in_net(now) && !Goal::in_net(before) && !entered_by_the_mouth {
            // Met the net from outside: it gives way a little and drops the ball.
            s.position = previous;
            s.velocity *= -NET_RESTITUTION;
            c.net = true;
        } else if Goal::in_net(now) || (Goal::in_net(before) && now.z > 0.0) {
            // Inside: the net keeps it.
            let mut p = now;
            let mut v = Vec3::new(s.velocity.x, s.velocity.y, s.velocity.z * self.outward);
            let mut touched = false;
            let (w, h, d) = (
                GOAL_WIDTH_M / 2.0 - radius,
                GOAL_HEIGHT_M - radius,
                NET_DEPTH_M - radius,
            );
            if p.z > d {
                p.z = d;
                v.z = -v.z.max(0.0) * NET_RESTITUTION;
                v.x *= NET_FRICTION_KEEP;
                v.y *= NET_FRICTION_KEEP;
                touched = true;
            }
            if p.x.abs() > w {
                p.x = w * p.x.signum();
                if v.x * p.x > 0.0 {
                    v.x = -v.x * NET_RESTITUTION;
                }
                v.y *= NET_FRICTION_KEEP;
                v.z *= NET_FRICTION_KEEP;
                touched = true;
            }
            if p.y > h {
                p.y = h;
                v.y = -v.y.max(0.0) * NET_RESTITUTION;
                v.x *= NET_FRICTION_KEEP;
                v.z *= NET_FRICTION_KEEP;
                touched = true;
            }
            if touched {
                c.net = true;
                s.position = Vec3::new(p.x + self.centre_x, p.y, self.line_z + p.z * self.outward);
                s.velocity = Vec3::new(v.x, v.y, v.z * self.outward);
            }
        }
        let l = self.local(s.position);
        c.in_goal = Goal::in_net(l) && l.z > radius;
        c
    }

    /// The goal line's end points (x, z) — for drawing and tests.
    pub fn posts(&self) -> [Vec2; 2] {
        let h = GOAL_WIDTH_M / 2.0 + POST_RADIUS_M;
        [
            Vec2::new(self.centre_x - h, self.line_z),
            Vec2::new(self.centre_x + h, self.line_z),
        ]
    }
}

impl BallSim {
    /// [`BallSim::advance`] with the ball colliding with `goal` after every
    /// step; steps are shortened so the ball moves at most 5 cm in one (less
    /// than half a post and the ball together, so a shot cannot pass
    /// through). Returns everything it touched.
    pub fn advance_with_goal(&mut self, duration: f32, goal: &Goal) -> GoalContact {
        const MAX_MOVE_M: f32 = 0.05;
        let mut contact = GoalContact::default();
        let mut left = duration;
        while left > 1e-6 {
            let speed = self.state.velocity.length().max(1e-3);
            let h = self.params.dt.min(MAX_MOVE_M / speed).min(left);
            let h = if left - h < 1e-4 { left } else { h };
            let previous = self.state.position;
            self.step(h);
            contact.merge(goal.collide(&mut self.state, previous, self.params.radius));
            left -= h;
        }
        contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BallParams;

    fn shot(from: Vec3, velocity: Vec3) -> BallSim {
        let params = BallParams::default();
        let mut s = BallSim::new(params, BallState::resting(from.x, from.z, &params));
        s.state.position.y = from.y;
        s.kick(velocity, Vec3::ZERO);
        s
    }

    /// Flies a ball for `seconds` at 30 Hz frames; returns all contacts.
    fn fly(s: &mut BallSim, goal: &Goal, seconds: f32) -> GoalContact {
        let mut all = GoalContact::default();
        for _ in 0..(seconds * 30.0) as usize {
            all.merge(s.advance_with_goal(1.0 / 30.0, goal));
        }
        all
    }

    fn goal() -> Goal {
        nearest_goal(0.0, 40.0)
    }

    #[test]
    fn the_nearest_goal_is_at_the_end_of_the_tile() {
        let g = goal();
        assert_eq!((g.centre_x, g.line_z, g.outward), (0.0, 52.5, 1.0));
        let g = nearest_goal(70.0, -60.0);
        assert_eq!((g.centre_x, g.line_z, g.outward), (68.0, -52.5, 1.0));
        assert_eq!(nearest_goal(3.0, -10.0).line_z, -52.5);
    }

    #[test]
    fn a_shot_between_the_posts_scores_and_the_net_keeps_it() {
        let g = goal();
        let mut s = shot(Vec3::new(0.0, 0.11, 32.5), Vec3::new(1.0, 4.0, 24.0));
        let c = fly(&mut s, &g, 3.0);
        assert!(c.in_goal && c.net, "{c:?}");
        let p = s.state.position;
        assert!(
            p.z > g.line_z && p.z < g.line_z + NET_DEPTH_M,
            "the net keeps the ball: {p}"
        );
        assert!(
            s.state.velocity.length() < 2.0,
            "it comes to rest in the net"
        );
    }

    #[test]
    fn a_shot_at_a_post_bounces_back_out() {
        let g = goal();
        let x = GOAL_WIDTH_M / 2.0 + POST_RADIUS_M;
        let mut s = shot(Vec3::new(x, 0.5, 42.5), Vec3::new(0.0, 1.5, 20.0));
        let c = fly(&mut s, &g, 1.5);
        assert!(c.post && !c.in_goal, "{c:?}");
        assert!(
            s.state.position.z < g.line_z,
            "back into the pitch: {}",
            s.state.position
        );
    }

    #[test]
    fn a_shot_at_the_crossbar_comes_down_in_front() {
        let g = goal();
        // From 1 m, level with the bar's axis: it strikes the bar's face.
        let mut s = shot(
            Vec3::new(0.5, GOAL_HEIGHT_M + POST_RADIUS_M, 51.5),
            Vec3::new(0.0, 0.0, 20.0),
        );
        let c = fly(&mut s, &g, 2.0);
        assert!(c.crossbar && !c.in_goal, "{c:?}");
        assert!(s.state.position.z < g.line_z, "{}", s.state.position);
    }

    #[test]
    fn a_shot_wide_or_over_is_no_goal() {
        let g = goal();
        let mut wide = shot(Vec3::new(6.0, 0.11, 42.5), Vec3::new(0.0, 2.0, 20.0));
        let c = fly(&mut wide, &g, 2.0);
        assert!(!c.in_goal && !c.post && !c.net, "{c:?}");
        let mut over = shot(Vec3::new(0.0, 3.5, 46.5), Vec3::new(0.0, 2.0, 20.0));
        assert!(!fly(&mut over, &g, 2.0).in_goal);
    }

    #[test]
    fn a_ball_on_the_line_is_not_yet_a_goal() {
        let g = goal();
        let r = BallParams::default().radius;
        let mut s = BallState::resting(0.0, g.line_z + r * 0.5, &BallParams::default());
        let from = s.position - Vec3::Z * 0.01;
        assert!(!g.collide(&mut s, from, r).in_goal);
        s.position.z = g.line_z + r * 1.1;
        assert!(g.collide(&mut s, from, r).in_goal);
    }

    #[test]
    fn a_ball_dropping_onto_the_net_from_above_stays_out() {
        let g = goal();
        let mut s = shot(
            Vec3::new(0.0, 4.0, g.line_z + 1.0),
            Vec3::new(0.0, 0.0, 0.0),
        );
        let c = fly(&mut s, &g, 2.0);
        assert!(c.net && !c.in_goal, "{c:?}");
        assert!(
            s.state.position.y >= GOAL_HEIGHT_M - 0.05,
            "it rests on the roof: {}",
            s.state.position
        );
    }

    #[test]
    fn the_other_end_works_the_same_way() {
        let g = nearest_goal(0.0, -40.0);
        assert_eq!(g.outward, -1.0);
        let mut s = shot(Vec3::new(0.0, 0.11, -32.5), Vec3::new(0.0, 4.0, -24.0));
        assert!(fly(&mut s, &g, 3.0).in_goal);
    }

    #[test]
    fn a_ball_just_over_the_line_stays_in_the_goal_it_entered() {
        // A 22 m/s shot that crosses the line low, a few centimetres at a
        // frame: judged by the ball alone, the goal flips to the next tile's
        // (back to back on the same line) and the ball runs through the net.
        let params = BallParams::default();
        let mut s = BallSim::new(params, BallState::resting(1.91, -49.26, &params));
        s.state.position.y = 0.28;
        s.kick(Vec3::new(0.8, 0.8, -16.8), Vec3::new(-20.0, 0.0, 0.0));
        let player = (1.2, -36.0);
        let mut all = GoalContact::default();
        for _ in 0..60 {
            let g = goal_of_tile(player.0, player.1, s.state.position.z);
            all.merge(s.advance_with_goal(1.0 / 30.0, &g));
        }
        assert!(all.in_goal && all.net, "{all:?}");
        assert!(
            s.state.position.z > -52.5 - NET_DEPTH_M - 0.01,
            "the net kept it: z {}",
            s.state.position.z
        );
    }
}
