//! Analytic two-bone inverse kinematics and bone alignment.

use glam::{Quat, Vec3};
use smg_core::rotation::canonical;

/// Global rotation that turns a bone's rest offset `rest` to point along
/// `dir`, with the rest hint axis `rest_hint` (e.g. +Z, forward) turned as
/// close as possible to `hint` (a pole vector).
pub fn bone_rotation(rest: Vec3, rest_hint: Vec3, dir: Vec3, hint: Vec3) -> Quat {
    let r0 = rest.try_normalize().unwrap_or(Vec3::NEG_Y);
    let h0 = (rest_hint - r0 * r0.dot(rest_hint))
        .try_normalize()
        .unwrap_or_else(|| r0.any_orthonormal_vector());
    let d = dir.try_normalize().unwrap_or(r0);
    let h = (hint - d * d.dot(hint))
        .try_normalize()
        .unwrap_or_else(|| d.any_orthonormal_vector());
    let rest_m = glam::Mat3::from_cols(r0, h0, r0.cross(h0));
    let target = glam::Mat3::from_cols(d, h, d.cross(h));
    canonical(Quat::from_mat3(&(target * rest_m.transpose())).normalize())
}

/// Solves a two-bone chain root → mid → end of lengths `a` and `b` so that the
/// end reaches `target`, with the middle joint bending towards `pole`.
/// Returns the middle joint's position and the end actually reached (short of
/// `target` only when it is out of reach).
pub fn two_bone(root: Vec3, target: Vec3, a: f32, b: f32, pole: Vec3) -> (Vec3, Vec3) {
    let to = target - root;
    let dist = to.length();
    let n = to.try_normalize().unwrap_or(Vec3::NEG_Y);
    let d = dist.clamp((a - b).abs() + 1e-4, (a + b) * 0.9999);
    let x = (a * a - b * b + d * d) / (2.0 * d);
    let h = (a * a - x * x).max(0.0).sqrt();
    let side = (pole - n * n.dot(pole))
        .try_normalize()
        .unwrap_or_else(|| n.any_orthonormal_vector());
    let mid = root + n * x + side * h;
    (mid, root + n * d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_bone_reaches_and_keeps_lengths() {
        let (m, e) = two_bone(
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.1, 0.2, 0.3),
            0.45,
            0.43,
            Vec3::Z,
        );
        assert!((e - Vec3::new(0.1, 0.2, 0.3)).length() < 1e-5);
        assert!(((m - Vec3::new(0.0, 1.0, 0.0)).length() - 0.45).abs() < 1e-5);
        assert!(((e - m).length() - 0.43).abs() < 1e-5);
        assert!(m.z > 0.15, "knee bends towards the pole");
        let (_, short) = two_bone(Vec3::ZERO, Vec3::new(0.0, -2.0, 0.0), 0.45, 0.43, Vec3::Z);
        assert!((short.length() - 0.88).abs() < 1e-3);
    }

    #[test]
    fn bone_rotation_aligns() {
        let rest = Vec3::new(0.01, -0.42, 0.007);
        let q = bone_rotation(
            rest,
            Vec3::Z,
            Vec3::new(0.0, -0.5, 0.5),
            Vec3::new(0.0, 1.0, 1.0),
        );
        let d = (q * rest).normalize();
        assert!((d - Vec3::new(0.0, -0.5, 0.5).normalize()).length() < 1e-5);
    }
}
