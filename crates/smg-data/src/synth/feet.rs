//! Foot tracks: alternating plants (the foot stays put) and swings (a smooth
//! path through optional waypoints), evaluated at any time.

use glam::{Quat, Vec3};
use smg_core::rotation::wrap_angle;

/// Which foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// Left (+X in the body frame).
    Left = 0,
    /// Right.
    Right = 1,
}

impl Side {
    /// The other foot.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
    /// +1 for left, −1 for right (the body-frame X sign).
    pub fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
    /// Index 0 (left) or 1 (right).
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A foot's state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootKey {
    /// Ankle joint position.
    pub ankle: Vec3,
    /// Foot yaw.
    pub yaw: f32,
    /// Foot pitch about its own X axis (positive: heel up, toes down).
    pub pitch: f32,
    /// Bend of the toes relative to the foot (keeps them flat while the heel is up).
    pub toe_flex: f32,
    /// The heel/ankle rests on the ground.
    pub ankle_contact: bool,
    /// The ball of the foot rests on the ground.
    pub toe_contact: bool,
}

impl FootKey {
    /// Global rotation of the ankle joint.
    pub fn rotation(&self) -> Quat {
        Quat::from_rotation_y(self.yaw) * Quat::from_rotation_x(self.pitch)
    }
}

/// A planted foot between `t0` and `t1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    /// Start time, s.
    pub t0: f32,
    /// End time, s (infinite while open).
    pub t1: f32,
    /// Ankle position with the foot flat.
    pub ankle: Vec3,
    /// Foot yaw.
    pub yaw: f32,
    /// When the heel starts to rise (≥ t1: it does not).
    pub heel_off: f32,
    /// Heel-up pitch reached at t1.
    pub max_pitch: f32,
}

/// A point the swinging foot passes at time `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    /// Time, s.
    pub t: f32,
    /// Ankle position.
    pub ankle: Vec3,
    /// Foot yaw.
    pub yaw: f32,
    /// Foot pitch.
    pub pitch: f32,
}

/// A swing between two plants.
#[derive(Clone, Debug, PartialEq)]
pub struct Swing {
    /// Lift-off time.
    pub t0: f32,
    /// Touch-down time.
    pub t1: f32,
    /// Intermediate points, sorted by time.
    pub waypoints: Vec<Waypoint>,
    /// Apex height added when there are no waypoints.
    pub lift: f32,
}

/// One segment of a foot track.
#[derive(Clone, Debug, PartialEq)]
pub enum FootSeg {
    /// The foot is planted.
    Plant(Plant),
    /// The foot swings.
    Swing(Swing),
}

/// Contiguous plants and swings of one foot.
#[derive(Clone, Debug, PartialEq)]
pub struct FootTrack {
    /// Segments in time order.
    pub segs: Vec<FootSeg>,
    /// Ankle → ball-of-foot offset in the foot frame.
    pub toe_offset: Vec3,
    /// Lowest ankle height (the flat-foot ankle height).
    pub ankle_floor: f32,
}

fn smooth(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

fn lerp_angle(a: f32, b: f32, u: f32) -> f32 {
    a + wrap_angle(b - a) * u
}

impl FootTrack {
    /// A track that starts planted at `ankle` (flat foot) with `yaw` at time `t0`.
    pub fn planted(ankle: Vec3, yaw: f32, t0: f32, toe_offset: Vec3) -> Self {
        FootTrack {
            segs: vec![FootSeg::Plant(Plant {
                t0,
                t1: f32::INFINITY,
                ankle,
                yaw,
                heel_off: f32::INFINITY,
                max_pitch: 0.0,
            })],
            toe_offset,
            ankle_floor: ankle.y,
        }
    }

    /// The open (last) plant, if the foot is planted at the end of the track.
    pub fn last_plant(&self) -> Option<&Plant> {
        match self.segs.last() {
            Some(FootSeg::Plant(p)) => Some(p),
            _ => None,
        }
    }

    /// Ends the open plant at `t_lo` (heel rising over the last `heel_time`
    /// seconds up to `max_pitch`), swings until `t_td` through `waypoints`
    /// (or with an apex `lift` if there are none) and plants at `ankle`, `yaw`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        t_lo: f32,
        t_td: f32,
        waypoints: Vec<Waypoint>,
        lift: f32,
        ankle: Vec3,
        yaw: f32,
        heel_time: f32,
        max_pitch: f32,
    ) {
        if let Some(FootSeg::Plant(p)) = self.segs.last_mut() {
            p.t1 = t_lo.max(p.t0);
            p.heel_off = (t_lo - heel_time).max(p.t0 + 0.5 * (t_lo - p.t0));
            p.max_pitch = max_pitch;
        }
        self.segs.push(FootSeg::Swing(Swing {
            t0: t_lo,
            t1: t_td,
            waypoints,
            lift,
        }));
        self.segs.push(FootSeg::Plant(Plant {
            t0: t_td,
            t1: f32::INFINITY,
            ankle,
            yaw,
            heel_off: f32::INFINITY,
            max_pitch: 0.0,
        }));
    }

    /// Cuts the track at time `t`: segments that start after `t` go, and a
    /// swing in flight at `t` goes too, leaving the foot planted (open) where
    /// it lifted off. Returns that swing's lift-off time, if one was cut.
    pub fn truncate_after(&mut self, t: f32) -> Option<f32> {
        self.segs.retain(|s| match s {
            FootSeg::Plant(p) => p.t0 <= t,
            FootSeg::Swing(sw) => sw.t0 <= t,
        });
        let mut cut = None;
        if let Some(FootSeg::Swing(sw)) = self.segs.last() {
            cut = Some(sw.t0);
            self.segs.pop();
        }
        if let Some(FootSeg::Plant(p)) = self.segs.last_mut() {
            p.t1 = f32::INFINITY;
            p.heel_off = f32::INFINITY;
        }
        cut
    }

    /// Inserts a waypoint into the swing that contains time `w.t`; returns false if none does.
    pub fn add_waypoint(&mut self, w: Waypoint) -> bool {
        for s in self.segs.iter_mut() {
            if let FootSeg::Swing(sw) = s {
                if w.t > sw.t0 && w.t < sw.t1 {
                    sw.waypoints.push(w);
                    sw.waypoints.sort_by(|a, b| a.t.total_cmp(&b.t));
                    return true;
                }
            }
        }
        false
    }

    /// The swing containing time `t`, if any.
    pub fn swing_at(&self, t: f32) -> Option<&Swing> {
        self.segs.iter().find_map(|s| match s {
            FootSeg::Swing(sw) if t >= sw.t0 && t < sw.t1 => Some(sw),
            _ => None,
        })
    }

    fn plant_key(&self, p: &Plant, t: f32) -> FootKey {
        if t <= p.heel_off || p.max_pitch <= 0.0 {
            return FootKey {
                ankle: p.ankle,
                yaw: p.yaw,
                pitch: 0.0,
                toe_flex: 0.0,
                ankle_contact: true,
                toe_contact: true,
            };
        }
        let u = ((t - p.heel_off) / (p.t1 - p.heel_off).max(1e-4)).clamp(0.0, 1.0);
        let pitch = p.max_pitch * u * u;
        let yaw_q = Quat::from_rotation_y(p.yaw);
        let toe = p.ankle + yaw_q * self.toe_offset;
        let ankle = toe - yaw_q * (Quat::from_rotation_x(pitch) * self.toe_offset);
        FootKey {
            ankle,
            yaw: p.yaw,
            pitch,
            toe_flex: -pitch,
            ankle_contact: pitch < 0.05,
            toe_contact: true,
        }
    }

    /// The foot's state at time `t` (held at the ends of the track).
    pub fn eval(&self, t: f32) -> FootKey {
        let idx = self
            .segs
            .iter()
            .position(|s| match s {
                FootSeg::Plant(p) => t < p.t1,
                FootSeg::Swing(sw) => t < sw.t1,
            })
            .unwrap_or(self.segs.len() - 1);
        match &self.segs[idx] {
            FootSeg::Plant(p) => self.plant_key(p, t.max(p.t0)),
            FootSeg::Swing(sw) => {
                let start = match idx.checked_sub(1).map(|i| &self.segs[i]) {
                    Some(FootSeg::Plant(p)) => self.plant_key(p, sw.t0),
                    _ => self.eval(sw.t0 - 1e-4),
                };
                let end = match self.segs.get(idx + 1) {
                    Some(FootSeg::Plant(p)) => self.plant_key(p, p.t0),
                    _ => start,
                };
                self.swing_key(sw, &start, &end, t)
            }
        }
    }

    fn swing_key(&self, sw: &Swing, start: &FootKey, end: &FootKey, t: f32) -> FootKey {
        // Keys: start, waypoints, end; Catmull-Rom in time with zero end velocities.
        let mut keys: Vec<(f32, Vec3, f32, f32)> = Vec::with_capacity(sw.waypoints.len() + 3);
        keys.push((sw.t0, start.ankle, start.yaw, start.pitch));
        let auto_apex = sw.waypoints.is_empty();
        if auto_apex {
            let tm = 0.5 * (sw.t0 + sw.t1);
            let mid = (start.ankle + end.ankle) * 0.5 + Vec3::Y * sw.lift;
            // Toes point down a little at lift-off, rise before touch-down.
            keys.push((tm, mid, lerp_angle(start.yaw, end.yaw, 0.5), 0.15));
        } else {
            for w in &sw.waypoints {
                keys.push((w.t, w.ankle, w.yaw, w.pitch));
            }
        }
        keys.push((sw.t1, end.ankle, end.yaw, end.pitch.clamp(-0.1, 0.0)));
        let k = keys
            .iter()
            .rposition(|k| k.0 <= t)
            .unwrap_or(0)
            .min(keys.len() - 2);
        let (t0, p0, y0, a0) = keys[k];
        let (t1, p1, y1, a1) = keys[k + 1];
        let h = (t1 - t0).max(1e-4);
        let u = ((t - t0) / h).clamp(0.0, 1.0);
        let tangent = |i: usize| -> Vec3 {
            if i == 0 || i + 1 == keys.len() {
                Vec3::ZERO
            } else {
                (keys[i + 1].1 - keys[i - 1].1) / (keys[i + 1].0 - keys[i - 1].0).max(1e-4)
            }
        };
        let (m0, m1) = (tangent(k) * h, tangent(k + 1) * h);
        let (u2, u3) = (u * u, u * u * u);
        let pos = p0 * (2.0 * u3 - 3.0 * u2 + 1.0)
            + m0 * (u3 - 2.0 * u2 + u)
            + p1 * (-2.0 * u3 + 3.0 * u2)
            + m1 * (u3 - u2);
        let s = smooth(u);
        let yaw = lerp_angle(y0, y1, s);
        let pitch = a0 + (a1 - a0) * s;
        let mut ankle = pos;
        // Keep the toes above the ground as well as the ankle.
        let toe =
            ankle + Quat::from_rotation_y(yaw) * (Quat::from_rotation_x(pitch) * self.toe_offset);
        let toe_floor = self.ankle_floor + self.toe_offset.y;
        if toe.y < toe_floor {
            ankle.y += toe_floor - toe.y;
        }
        ankle.y = ankle.y.max(self.ankle_floor);
        FootKey {
            ankle,
            yaw,
            pitch,
            toe_flex: 0.0,
            ankle_contact: false,
            toe_contact: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track() -> FootTrack {
        let off = Vec3::new(0.01, -0.048, 0.14);
        let mut t = FootTrack::planted(Vec3::new(0.1, 0.07, 0.0), 0.0, 0.0, off);
        t.step(
            0.5,
            0.9,
            vec![],
            0.12,
            Vec3::new(0.1, 0.07, 1.0),
            0.0,
            0.15,
            0.5,
        );
        t
    }

    #[test]
    fn plant_holds_still_and_heel_rolls_about_the_toe() {
        let t = track();
        let a = t.eval(0.1);
        let b = t.eval(0.3);
        assert_eq!(a.ankle, b.ankle);
        assert!(a.ankle_contact && a.toe_contact);
        // During heel-off the toe stays where it was.
        let toe = |k: &FootKey| k.ankle + k.rotation() * t.toe_offset;
        let c = t.eval(0.49);
        assert!(c.pitch > 0.1 && c.ankle.y > a.ankle.y);
        assert!((toe(&c) - toe(&a)).length() < 1e-4);
    }

    #[test]
    fn swing_is_continuous_and_lands_on_the_plant() {
        let t = track();
        let mut prev = t.eval(0.0).ankle;
        for i in 1..=40 {
            let k = t.eval(i as f32 * 0.025);
            assert!((k.ankle - prev).length() < 0.09, "jump at {i}");
            assert!(k.ankle.y >= 0.07 - 1e-6);
            prev = k.ankle;
        }
        let mid = t.eval(0.7);
        assert!(mid.ankle.y > 0.15 && !mid.toe_contact);
        assert!((t.eval(0.95).ankle - Vec3::new(0.1, 0.07, 1.0)).length() < 1e-6);
    }

    #[test]
    fn waypoints_are_met() {
        let mut t = track();
        let w = Waypoint {
            t: 0.75,
            ankle: Vec3::new(0.3, 0.12, 0.7),
            yaw: 0.3,
            pitch: 0.2,
        };
        assert!(t.add_waypoint(w));
        let k = t.eval(0.75);
        assert!((k.ankle - w.ankle).length() < 1e-4);
        assert!(!t.add_waypoint(Waypoint { t: 0.2, ..w }));
    }
}
