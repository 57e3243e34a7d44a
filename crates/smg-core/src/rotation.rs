//! Rotation conversions: quaternion ↔ matrix ↔ 6D, axis-angle, yaw helpers,
//! and bone alignment used by inverse kinematics.

use glam::{Mat3, Quat, Vec3};

/// Six numbers: the first two rows of a rotation matrix.
pub type Rot6 = [f32; 6];

/// The 6D representation of a rotation matrix (its first two rows).
pub fn mat_to_6d(m: Mat3) -> Rot6 {
    let r0 = m.row(0);
    let r1 = m.row(1);
    [r0.x, r0.y, r0.z, r1.x, r1.y, r1.z]
}

/// Rebuilds a rotation matrix from 6D: Gram–Schmidt on the two rows, the third
/// row by a cross product. Degenerate input (zero or parallel rows) gives the
/// nearest valid rotation that can be built, falling back to the identity.
pub fn mat_from_6d(d: &Rot6) -> Mat3 {
    let a1 = Vec3::new(d[0], d[1], d[2]);
    let a2 = Vec3::new(d[3], d[4], d[5]);
    let b1 = a1.try_normalize().unwrap_or(Vec3::X);
    let a2p = a2 - b1 * b1.dot(a2);
    let b2 = a2p
        .try_normalize()
        .unwrap_or_else(|| b1.any_orthonormal_vector());
    let b3 = b1.cross(b2);
    // b1, b2, b3 are rows.
    Mat3::from_cols(b1, b2, b3).transpose()
}

/// Quaternion to 6D.
pub fn quat_to_6d(q: Quat) -> Rot6 {
    mat_to_6d(Mat3::from_quat(q))
}

/// 6D to a unit quaternion with non-negative w.
pub fn quat_from_6d(d: &Rot6) -> Quat {
    canonical(Quat::from_mat3(&mat_from_6d(d)).normalize())
}

/// The quaternion's sign chosen so that w ≥ 0 (q and −q are the same rotation).
pub fn canonical(q: Quat) -> Quat {
    if q.w < 0.0 {
        -q
    } else {
        q
    }
}

/// Axis-angle vector (axis × angle in radians, SMPL's convention) to a quaternion.
pub fn quat_from_axis_angle(v: Vec3) -> Quat {
    Quat::from_scaled_axis(v)
}

/// Quaternion to an axis-angle vector with angle in [0, π].
pub fn quat_to_axis_angle(q: Quat) -> Vec3 {
    let q = canonical(q.normalize());
    let s = (1.0 - q.w * q.w).max(0.0).sqrt();
    if s < 1e-7 {
        // Small angle: axis-angle ≈ 2 · vector part.
        return Vec3::new(q.x, q.y, q.z) * 2.0;
    }
    let angle = 2.0 * s.atan2(q.w);
    Vec3::new(q.x, q.y, q.z) / s * angle
}

/// Yaw (rotation about +Y, radians) of the direction a rotation maps +Z to.
/// Zero yaw faces +Z; positive yaw turns towards +X.
pub fn yaw_of(q: Quat) -> f32 {
    let f = q * Vec3::Z;
    f.x.atan2(f.z)
}

/// Rotation about +Y by `yaw` radians.
pub fn yaw_quat(yaw: f32) -> Quat {
    Quat::from_rotation_y(yaw)
}

/// Unit ground direction of a yaw angle.
pub fn yaw_dir(yaw: f32) -> Vec3 {
    Vec3::new(yaw.sin(), 0.0, yaw.cos())
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let mut a = a % std::f32::consts::TAU;
    if a > std::f32::consts::PI {
        a -= std::f32::consts::TAU;
    } else if a <= -std::f32::consts::PI {
        a += std::f32::consts::TAU;
    }
    a
}

/// Global rotation of a bone whose rest direction `rest_dir` must point along
/// `dir`, and whose rest secondary axis `rest_up` should lean towards `up`
/// (a pole vector). Both rest vectors must be orthogonal unit vectors.
pub fn align_bone(rest_dir: Vec3, rest_up: Vec3, dir: Vec3, up: Vec3) -> Quat {
    let d = dir.try_normalize().unwrap_or(rest_dir);
    let u0 = up - d * d.dot(up);
    let u = u0
        .try_normalize()
        .unwrap_or_else(|| d.any_orthonormal_vector());
    let rest_side = rest_dir.cross(rest_up);
    let side = d.cross(u);
    let rest = Mat3::from_cols(rest_dir, rest_up, rest_side);
    let target = Mat3::from_cols(d, u, side);
    canonical(Quat::from_mat3(&(target * rest.transpose())).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_quats() -> Vec<Quat> {
        let mut rng = crate::Rng::new(7);
        (0..200)
            .map(|_| {
                Quat::from_xyzw(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalize()
            })
            .collect()
    }

    fn same_rotation(a: Quat, b: Quat, tol: f32) -> bool {
        a.dot(b).abs() > 1.0 - tol
    }

    #[test]
    fn six_d_round_trip() {
        for q in random_quats() {
            let back = quat_from_6d(&quat_to_6d(q));
            assert!(same_rotation(q, back, 1e-6), "{q:?} -> {back:?}");
        }
    }

    #[test]
    fn six_d_is_first_two_rows() {
        let q = Quat::from_rotation_z(0.5);
        let d = quat_to_6d(q);
        // R_z(θ) rows: (cos, −sin, 0), (sin, cos, 0).
        assert!((d[0] - 0.5f32.cos()).abs() < 1e-6 && (d[1] + 0.5f32.sin()).abs() < 1e-6);
        assert!((d[3] - 0.5f32.sin()).abs() < 1e-6 && (d[4] - 0.5f32.cos()).abs() < 1e-6);
    }

    #[test]
    fn six_d_gram_schmidt_repairs_noise() {
        let q = Quat::from_rotation_x(1.0);
        let mut d = quat_to_6d(q);
        d[0] *= 3.0; // unnormalised first row
        d[3] += 0.05; // second row not orthogonal
        let back = quat_from_6d(&d);
        assert!(same_rotation(q, back, 1e-3));
        assert!((back.length() - 1.0).abs() < 1e-5);
        // Degenerate input still gives a rotation.
        let z = quat_from_6d(&[0.0; 6]);
        assert!(z.is_finite() && (z.length() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn axis_angle_round_trip() {
        for q in random_quats() {
            let v = quat_to_axis_angle(q);
            assert!(v.length() <= std::f32::consts::PI + 1e-5);
            assert!(same_rotation(q, quat_from_axis_angle(v), 1e-6));
        }
        assert!(quat_to_axis_angle(Quat::IDENTITY).length() < 1e-7);
        let tiny = Quat::from_scaled_axis(Vec3::new(1e-6, 0.0, 0.0));
        assert!((quat_to_axis_angle(tiny).x - 1e-6).abs() < 1e-8);
    }

    #[test]
    fn yaw_conventions() {
        assert!(yaw_of(Quat::IDENTITY).abs() < 1e-7);
        let q = yaw_quat(0.7);
        assert!((yaw_of(q) - 0.7).abs() < 1e-6);
        assert!((yaw_dir(0.7) - q * Vec3::Z).length() < 1e-6);
        assert!((wrap_angle(3.5) - (3.5 - std::f32::consts::TAU)).abs() < 1e-6);
    }

    #[test]
    fn align_bone_points_the_bone() {
        let q = align_bone(Vec3::NEG_Y, Vec3::Z, Vec3::new(0.3, -1.0, 0.2), Vec3::Z);
        let d = q * Vec3::NEG_Y;
        assert!((d - Vec3::new(0.3, -1.0, 0.2).normalize()).length() < 1e-5);
        assert!((q * Vec3::Z).z > 0.8);
    }
}
