//! BVH export of played frames: the SMPL-24 hierarchy with the skeleton's
//! offsets, a root with position and rotation channels, every other joint
//! with rotation channels (Z X Y order, degrees), 30 fps, centimetres, Y up.
//! Opens in Blender (File → Import → Motion Capture (.bvh)).

use crate::controller::PlayedFrame;
use glam::{EulerRot, Quat};
use smg_core::skeleton::{JOINT_NAMES, PARENTS};
use smg_core::{Skeleton, FPS, JOINT_COUNT};
use std::fmt::Write;

/// Centimetres per metre in the file.
pub const UNITS_PER_METRE: f64 = 100.0;

fn children(j: usize) -> Vec<usize> {
    (0..JOINT_COUNT)
        .filter(|c| PARENTS[*c] == j as i32)
        .collect()
}

fn write_joint(out: &mut String, skel: &Skeleton, j: usize, depth: usize) {
    let pad = "  ".repeat(depth);
    let o = skel.offsets[j];
    if PARENTS[j] < 0 {
        let _ = writeln!(out, "{pad}ROOT {}", JOINT_NAMES[j]);
    } else {
        let _ = writeln!(out, "{pad}JOINT {}", JOINT_NAMES[j]);
    }
    let _ = writeln!(out, "{pad}{{");
    let scale = UNITS_PER_METRE as f32;
    let _ = writeln!(
        out,
        "{pad}  OFFSET {:.4} {:.4} {:.4}",
        o.x * scale,
        o.y * scale,
        o.z * scale
    );
    if PARENTS[j] < 0 {
        let _ = writeln!(
            out,
            "{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        );
    } else {
        let _ = writeln!(out, "{pad}  CHANNELS 3 Zrotation Xrotation Yrotation");
    }
    let kids = children(j);
    if kids.is_empty() {
        // An end site one tenth of the bone on, so viewers draw the last bone.
        let _ = writeln!(out, "{pad}  End Site");
        let _ = writeln!(out, "{pad}  {{");
        let _ = writeln!(
            out,
            "{pad}    OFFSET {:.4} {:.4} {:.4}",
            o.x * scale * 0.1,
            o.y * scale * 0.1,
            o.z * scale * 0.1
        );
        let _ = writeln!(out, "{pad}  }}");
    }
    for c in kids {
        write_joint(out, skel, c, depth + 1);
    }
    let _ = writeln!(out, "{pad}}}");
}

/// The rotation as Z, X, Y Euler angles in degrees (q = Rz · Rx · Ry).
pub fn zxy_degrees(q: Quat) -> [f32; 3] {
    let (z, x, y) = q.normalize().to_euler(EulerRot::ZXY);
    [z.to_degrees(), x.to_degrees(), y.to_degrees()]
}

/// Writes frames as BVH text. Root positions are world positions (play
/// coordinates plus the f64 origin).
pub fn write_bvh(skel: &Skeleton, frames: &[PlayedFrame]) -> String {
    let mut out = String::from("HIERARCHY\n");
    write_joint(&mut out, skel, 0, 0);
    let _ = writeln!(out, "MOTION");
    let _ = writeln!(out, "Frames: {}", frames.len());
    let _ = writeln!(out, "Frame Time: {:.6}", 1.0 / FPS);
    let order = joint_order();
    for f in frames {
        let root = f.world_root();
        let mut line = format!(
            "{:.4} {:.4} {:.4}",
            root.x * UNITS_PER_METRE,
            root.y * UNITS_PER_METRE,
            root.z * UNITS_PER_METRE
        );
        for &j in &order {
            let [z, x, y] = zxy_degrees(f.state.pose.rotations[j]);
            let _ = write!(line, " {z:.4} {x:.4} {y:.4}");
        }
        let _ = writeln!(out, "{line}");
    }
    out
}

/// Joints in the order the hierarchy lists them (depth first).
pub fn joint_order() -> Vec<usize> {
    fn visit(j: usize, out: &mut Vec<usize>) {
        out.push(j);
        for c in children(j) {
            visit(c, out);
        }
    }
    let mut out = Vec::with_capacity(JOINT_COUNT);
    visit(0, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zxy_angles_rebuild_the_rotation() {
        let q = Quat::from_euler(EulerRot::XYZ, 0.4, -1.1, 0.7);
        let [z, x, y] = zxy_degrees(q);
        let back = Quat::from_rotation_z(z.to_radians())
            * Quat::from_rotation_x(x.to_radians())
            * Quat::from_rotation_y(y.to_radians());
        assert!(back.angle_between(q) < 1e-4);
    }

    #[test]
    fn hierarchy_lists_every_joint_once() {
        let order = joint_order();
        assert_eq!(order.len(), JOINT_COUNT);
        let mut seen = order.clone();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), JOINT_COUNT);
    }
}
