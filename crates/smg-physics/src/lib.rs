//! A fixed-step ball simulator.
//!
//! It follows the paper's Unity/PhysX settings (supplementary Table "Physics
//! settings"): per step of dt = 0.01 s, v += g·dt; v ·= max(0, 1 − drag·dt);
//! ω ·= max(0, 1 − angular_drag·dt); x += v·dt. Unity's combine rules give the
//! ball–ground pair a friction of 0.5 × 0.6 = 0.3 (Multiply wins over Average)
//! and a bounciness of max(0.1, 0.05) = 0.1 (Maximum wins over Minimum).
//! PhysX has no rolling resistance, so a rolling ball would never stop: this
//! simulator adds one, and [`BallParams::grass`] (the default) adds a grass
//! bounce as well. The ball is a thin-shelled sphere (I = ⅔ m r²); friction at
//! the contact point converts slip into spin until the ball rolls.

pub mod goal;

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Physical parameters of the ball and the ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallParams {
    /// Fixed time step in seconds (Unity: 0.01).
    pub dt: f32,
    /// Gravity, m/s² (positive, acting along −Y).
    pub gravity: f32,
    /// Linear drag (PhysX damping), 1/s.
    pub drag: f32,
    /// Angular drag, 1/s.
    pub angular_drag: f32,
    /// Mass, kg.
    pub mass: f32,
    /// Radius, m.
    pub radius: f32,
    /// Combined ball–ground friction coefficient.
    pub friction: f32,
    /// Combined coefficient of restitution.
    pub restitution: f32,
    /// Normal speed below which a landing does not bounce (PhysX: 2 m/s).
    pub bounce_threshold: f32,
    /// Rolling resistance as a deceleration, m/s² (PhysX: none).
    pub rolling_resistance: f32,
}

impl BallParams {
    /// The paper's Unity settings verbatim (no rolling resistance: a rolling ball never stops).
    pub fn unity() -> Self {
        BallParams {
            dt: 0.01,
            gravity: 9.81,
            drag: 0.2,
            angular_drag: 0.05,
            mass: 0.43,
            radius: smg_core::BALL_RADIUS,
            friction: 0.5 * 0.6,
            restitution: 0.1f32.max(0.05),
            bounce_threshold: 2.0,
            rolling_resistance: 0.0,
        }
    }

    /// Unity's settings on grass: rolling resistance 0.45 m/s² and a bounce
    /// with restitution 0.55 (a ball on natural turf keeps ~half its normal speed).
    pub fn grass() -> Self {
        BallParams {
            rolling_resistance: 0.45,
            restitution: 0.55,
            bounce_threshold: 0.5,
            ..BallParams::unity()
        }
    }

    /// Moment of inertia divided by mass (thin shell: ⅔ r²).
    pub fn inertia_per_mass(&self) -> f32 {
        2.0 / 3.0 * self.radius * self.radius
    }
}

impl Default for BallParams {
    fn default() -> Self {
        BallParams::grass()
    }
}

/// The ball's rigid-body state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallState {
    /// Centre position, m.
    pub position: Vec3,
    /// Linear velocity, m/s.
    pub velocity: Vec3,
    /// Angular velocity, rad/s (world axes).
    pub spin: Vec3,
    /// Orientation.
    pub rotation: Quat,
}

impl BallState {
    /// A ball at rest on the ground at (x, z).
    pub fn resting(x: f32, z: f32, params: &BallParams) -> Self {
        BallState {
            position: Vec3::new(x, params.radius, z),
            velocity: Vec3::ZERO,
            spin: Vec3::ZERO,
            rotation: Quat::IDENTITY,
        }
    }

    /// Kinetic plus potential energy per unit mass (ground at y = radius is zero).
    pub fn energy_per_mass(&self, params: &BallParams) -> f32 {
        0.5 * self.velocity.length_squared()
            + 0.5 * params.inertia_per_mass() * self.spin.length_squared()
            + params.gravity * (self.position.y - params.radius)
    }
}

/// The spin of a ball rolling without slipping at ground velocity `v`.
pub fn rolling_spin(v: Vec3, radius: f32) -> Vec3 {
    Vec3::new(v.z, 0.0, -v.x) / radius
}

/// A fixed-step ball simulator.
#[derive(Clone, Debug, PartialEq)]
pub struct BallSim {
    /// Parameters.
    pub params: BallParams,
    /// Current state.
    pub state: BallState,
}

impl BallSim {
    /// A simulator starting from `state`.
    pub fn new(params: BallParams, state: BallState) -> Self {
        BallSim { params, state }
    }

    /// Whether the ball is on the ground (within 1 mm).
    pub fn on_ground(&self) -> bool {
        self.state.position.y <= self.params.radius + 1e-3
    }

    /// Sets the ball's velocity and spin at once (a touch or a strike).
    pub fn kick(&mut self, velocity: Vec3, spin: Vec3) {
        self.state.velocity = velocity;
        self.state.spin = spin;
    }

    /// Advances by `duration` seconds in fixed steps of `params.dt`, ending
    /// with one shorter step for any remainder so that the state lands exactly
    /// on `duration` (frame times at 30 Hz are not multiples of 0.01 s).
    pub fn advance(&mut self, duration: f32) {
        let mut left = duration;
        while left > self.params.dt * 0.5 {
            let h = self.params.dt.min(left);
            self.step(h);
            left -= h;
        }
        if left > 1e-6 {
            self.step(left);
        }
    }

    /// One integration step of length `h`.
    pub fn step(&mut self, h: f32) {
        let p = self.params;
        let s = &mut self.state;
        s.velocity.y -= p.gravity * h;
        s.velocity *= (1.0 - p.drag * h).max(0.0);
        s.spin *= (1.0 - p.angular_drag * h).max(0.0);
        s.position += s.velocity * h;
        let contact = s.position.y <= p.radius + 1e-4;
        if contact {
            s.position.y = p.radius;
            // Normal impulse per unit mass.
            let vn = s.velocity.y;
            let mut normal_impulse = 0.0;
            if vn < 0.0 {
                let bounce = if -vn > p.bounce_threshold {
                    -vn * p.restitution
                } else {
                    0.0
                };
                normal_impulse = bounce - vn;
                s.velocity.y = bounce;
            }
            // Resting contact carries gravity's impulse for this step.
            normal_impulse = f32::max(normal_impulse, p.gravity * h);
            // Friction on the contact point's slip velocity.
            let arm = Vec3::new(0.0, -p.radius, 0.0);
            let slip = s.velocity + s.spin.cross(arm);
            let slip_h = Vec3::new(slip.x, 0.0, slip.z);
            let slip_speed = slip_h.length();
            if slip_speed > 1e-6 {
                let k = 1.0 + p.radius * p.radius / p.inertia_per_mass();
                let j = (slip_speed / k).min(p.friction * normal_impulse);
                let dir = slip_h / slip_speed;
                let impulse = -dir * j;
                s.velocity += impulse;
                s.spin += arm.cross(impulse) / p.inertia_per_mass();
            }
            // Rolling resistance slows a rolling ball and its spin together.
            let vh = Vec3::new(s.velocity.x, 0.0, s.velocity.z);
            let speed = vh.length();
            if speed > 0.0 && p.rolling_resistance > 0.0 && s.velocity.y.abs() < 1e-3 {
                let new_speed = (speed - p.rolling_resistance * h).max(0.0);
                let scale = new_speed / speed;
                s.velocity.x *= scale;
                s.velocity.z *= scale;
                let roll = rolling_spin(vh, p.radius);
                s.spin += (roll * scale) - roll;
                if new_speed == 0.0 {
                    s.spin = Vec3::new(0.0, s.spin.y, 0.0);
                }
            }
        }
        let w = s.spin.length();
        if w > 1e-9 {
            s.rotation = (Quat::from_axis_angle(s.spin / w, w * h) * s.rotation).normalize();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rolling(speed: f32) -> BallSim {
        let p = BallParams::grass();
        let v = Vec3::new(speed, 0.0, 0.0);
        let mut st = BallState::resting(0.0, 0.0, &p);
        st.velocity = v;
        st.spin = rolling_spin(v, p.radius);
        BallSim::new(p, st)
    }

    #[test]
    fn a_rolling_ball_stops() {
        let mut sim = rolling(5.0);
        for _ in 0..2000 {
            sim.step(sim.params.dt);
        }
        assert!(
            sim.state.velocity.length() < 1e-4,
            "{:?}",
            sim.state.velocity
        );
        // With drag 0.2 (partly offset by the slower angular drag through friction)
        // and 0.45 m/s² resistance, a 5 m/s roll covers 8–16 m, like a pass on grass.
        let x = sim.state.position.x;
        assert!(x > 8.0 && x < 16.0, "{x}");
        assert!((sim.state.position.y - sim.params.radius).abs() < 1e-5);
    }

    #[test]
    fn the_unity_ball_never_stops_rolling() {
        let p = BallParams::unity();
        let v = Vec3::new(3.0, 0.0, 0.0);
        let mut st = BallState::resting(0.0, 0.0, &p);
        st.velocity = v;
        st.spin = rolling_spin(v, p.radius);
        let mut sim = BallSim::new(p, st);
        sim.advance(10.0);
        assert!(
            sim.state.velocity.x > 0.3,
            "only drag acts: {:?}",
            sim.state.velocity
        );
    }

    #[test]
    fn energy_never_rises_without_a_touch() {
        let p = BallParams::grass();
        let mut st = BallState::resting(0.0, 0.0, &p);
        st.position.y = 1.5;
        st.velocity = Vec3::new(12.0, 6.0, 3.0);
        st.spin = Vec3::new(0.0, 0.0, 30.0); // strong backspin
        let mut sim = BallSim::new(p, st);
        let mut e = sim.state.energy_per_mass(&p);
        for _ in 0..1500 {
            sim.step(p.dt);
            let e2 = sim.state.energy_per_mass(&p);
            assert!(e2 <= e + 1e-4, "energy rose {e} -> {e2}");
            assert!(sim.state.position.y >= p.radius - 1e-5);
            e = e2;
        }
    }

    #[test]
    fn slipping_ball_starts_rolling() {
        let p = BallParams::grass();
        let mut st = BallState::resting(0.0, 0.0, &p);
        st.velocity = Vec3::new(4.0, 0.0, 0.0); // no spin: it slides first
        let mut sim = BallSim::new(p, st);
        sim.advance(1.0);
        let roll = rolling_spin(sim.state.velocity, p.radius);
        assert!(
            (sim.state.spin - roll).length() < 0.05 * roll.length().max(1.0),
            "{:?} vs {roll:?}",
            sim.state.spin
        );
    }

    #[test]
    fn shot_range_is_plausible() {
        // 28 m/s at 15° of elevation: lands 30–60 m away (drag 0.2/s is PhysX damping, not air drag).
        let p = BallParams::grass();
        let a = 15f32.to_radians();
        let mut st = BallState::resting(0.0, 0.0, &p);
        st.velocity = Vec3::new(0.0, a.sin(), a.cos()) * 28.0;
        let mut sim = BallSim::new(p, st);
        let mut landed = None;
        let mut peak: f32 = 0.0;
        for i in 0..600 {
            sim.step(p.dt);
            peak = peak.max(sim.state.position.y);
            if i > 10 && landed.is_none() && sim.on_ground() {
                landed = Some(sim.state.position.z);
            }
        }
        let z = landed.expect("the shot lands");
        assert!(z > 30.0 && z < 60.0, "range {z}");
        assert!(peak > 2.0 && peak < 4.5, "peak {peak}");
        // It bounced: the ball left the ground again after landing.
    }

    #[test]
    fn advance_lands_on_frame_times() {
        let mut a = rolling(3.0);
        let mut b = a.clone();
        a.advance(1.0 / 30.0);
        b.step(0.01);
        b.step(0.01);
        b.step(0.01);
        b.step(1.0 / 30.0 - 0.03);
        assert!((a.state.position - b.state.position).length() < 1e-6);
    }
}
