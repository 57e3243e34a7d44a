//! Preview pictures a person can judge: a top view of the root and ball paths
//! with contacts, speed and height curves over time, and a filmstrip of side
//! views of the skeleton every few frames with contacts marked.

use crate::clip::Clip;
use crate::font;
use glam::{Vec2, Vec3};
use smg_core::skeleton::{joint, PARENTS};
use smg_core::{GroundFrame, FPS};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

/// Errors writing a preview.
#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    /// The clip has no frames.
    #[error("clip {0:?} has no frames to preview")]
    Empty(String),
    /// The canvas could not be made.
    #[error("could not allocate a {0}×{1} canvas")]
    Canvas(u32, u32),
    /// Writing the PNG failed.
    #[error("could not write {path}: {message}")]
    Write {
        /// Output path.
        path: String,
        /// Reason.
        message: String,
    },
}

const W: u32 = 1600;
const H: u32 = 1000;

fn paint(r: u8, g: u8, b: u8, a: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(r, g, b, a));
    p.anti_alias = true;
    p
}

fn line(pm: &mut Pixmap, pts: &[(f32, f32)], color: (u8, u8, u8, u8), width: f32) {
    if pts.len() < 2 {
        return;
    }
    let mut pb = PathBuilder::new();
    pb.move_to(pts[0].0, pts[0].1);
    for p in &pts[1..] {
        pb.line_to(p.0, p.1);
    }
    if let Some(path) = pb.finish() {
        let stroke = Stroke {
            width,
            ..Stroke::default()
        };
        pm.stroke_path(
            &path,
            &paint(color.0, color.1, color.2, color.3),
            &stroke,
            Transform::identity(),
            None,
        );
    }
}

fn dot(pm: &mut Pixmap, x: f32, y: f32, r: f32, color: (u8, u8, u8, u8)) {
    if let Some(path) = PathBuilder::from_circle(x, y, r) {
        pm.fill_path(
            &path,
            &paint(color.0, color.1, color.2, color.3),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

fn ring(pm: &mut Pixmap, x: f32, y: f32, r: f32, color: (u8, u8, u8, u8), width: f32) {
    if let Some(path) = PathBuilder::from_circle(x, y, r) {
        let stroke = Stroke {
            width,
            ..Stroke::default()
        };
        pm.stroke_path(
            &path,
            &paint(color.0, color.1, color.2, color.3),
            &stroke,
            Transform::identity(),
            None,
        );
    }
}

fn rect(pm: &mut Pixmap, x: f32, y: f32, w: f32, h: f32, color: (u8, u8, u8, u8)) {
    if let Some(r) = Rect::from_xywh(x, y, w, h) {
        pm.fill_rect(
            r,
            &paint(color.0, color.1, color.2, color.3),
            Transform::identity(),
            None,
        );
    }
}

fn text(pm: &mut Pixmap, s: &str, x: i32, y: i32, scale: i32, color: (u8, u8, u8)) {
    let (w, h) = (pm.width() as i32, pm.height() as i32);
    let data = pm.data_mut();
    font::render(s, x, y, scale, |px, py| {
        if px >= 0 && py >= 0 && px < w && py < h {
            let k = ((py * w + px) * 4) as usize;
            data[k] = color.0;
            data[k + 1] = color.1;
            data[k + 2] = color.2;
            data[k + 3] = 255;
        }
    });
}

/// Renders a preview of `clip` to PNG bytes, with `title` and `stats` lines.
pub fn render_png(clip: &Clip, stats: &[String]) -> Result<Vec<u8>, PreviewError> {
    if clip.is_empty() {
        return Err(PreviewError::Empty(clip.name.clone()));
    }
    let mut pm = Pixmap::new(W, H).ok_or(PreviewError::Canvas(W, H))?;
    pm.fill(Color::from_rgba8(250, 250, 246, 255));
    let poses = clip.global_poses();
    let n = clip.len();
    // Title and stats.
    let title = format!(
        "{}  SKILL {}{}  PLAYER {}  {} FRAMES ({:.1} S)",
        clip.name,
        clip.skill,
        clip.trick.map(|t| format!(" / {t}")).unwrap_or_default(),
        clip.player,
        n,
        n as f32 / FPS
    );
    text(&mut pm, &title, 20, 14, 3, (20, 20, 20));
    for (k, s) in stats.iter().enumerate() {
        text(&mut pm, s, 20, 40 + k as i32 * 14, 2, (70, 70, 70));
    }
    // Panel 1: top view.
    let (px, py, pw, ph) = (20.0f32, 90.0f32, 760.0f32, 460.0f32);
    rect(&mut pm, px, py, pw, ph, (236, 244, 232, 255));
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for (f, g) in clip.frames.iter().zip(&poses) {
        for p in [g.positions[0], f.ball_position] {
            if clip.skill.has_ball() || p == g.positions[0] {
                lo = lo.min(Vec2::new(p.x, p.z));
                hi = hi.max(Vec2::new(p.x, p.z));
            }
        }
    }
    let span = (hi - lo).max(Vec2::splat(2.0));
    let scale = ((pw - 40.0) / span.x).min((ph - 40.0) / span.y).min(120.0);
    let centre = (lo + hi) * 0.5;
    let to_screen = |p: Vec3| {
        (
            px + pw * 0.5 + (p.x - centre.x) * scale,
            py + ph * 0.5 - (p.z - centre.y) * scale,
        )
    };
    // One-metre grid.
    let step = if scale > 40.0 { 1.0 } else { 5.0 };
    let mut gx = ((centre.x - pw / scale) / step).floor() * step;
    while gx < centre.x + pw / scale {
        let (sx, _) = to_screen(Vec3::new(gx, 0.0, 0.0));
        if sx > px && sx < px + pw {
            line(
                &mut pm,
                &[(sx, py), (sx, py + ph)],
                (210, 222, 205, 255),
                1.0,
            );
        }
        gx += step;
    }
    let mut gz = ((centre.y - ph / scale) / step).floor() * step;
    while gz < centre.y + ph / scale {
        let (_, sy) = to_screen(Vec3::new(0.0, 0.0, gz));
        if sy > py && sy < py + ph {
            line(
                &mut pm,
                &[(px, sy), (px + pw, sy)],
                (210, 222, 205, 255),
                1.0,
            );
        }
        gz += step;
    }
    text(
        &mut pm,
        &format!("TOP VIEW  GRID {step} M  ROOT BLUE  BALL ORANGE  STANCE TOES GREEN  TOUCHES RED"),
        px as i32 + 6,
        py as i32 + 6,
        2,
        (60, 90, 60),
    );
    let root_pts: Vec<(f32, f32)> = poses.iter().map(|g| to_screen(g.positions[0])).collect();
    line(&mut pm, &root_pts, (40, 90, 200, 255), 2.0);
    for (f, g) in clip.frames.iter().zip(&poses) {
        for (k, j) in [(2, joint::L_FOOT), (3, joint::R_FOOT)] {
            if f.contacts.ground[k] {
                let (x, y) = to_screen(g.positions[j]);
                dot(
                    &mut pm,
                    x,
                    y,
                    2.0,
                    if k == 2 {
                        (40, 150, 60, 160)
                    } else {
                        (20, 110, 40, 160)
                    },
                );
            }
        }
    }
    if clip.skill.has_ball() {
        let ball_pts: Vec<(f32, f32)> = clip
            .frames
            .iter()
            .map(|f| to_screen(f.ball_position))
            .collect();
        line(&mut pm, &ball_pts, (240, 140, 20, 255), 2.0);
        for f in &clip.frames {
            if f.contacts.any_ball() {
                let (x, y) = to_screen(f.ball_position);
                ring(&mut pm, x, y, 5.0, (220, 30, 30, 255), 2.0);
            }
        }
    }
    // Facing ticks every second.
    for i in (0..n).step_by(30) {
        let g = &poses[i];
        let fr = GroundFrame::from_root(g.positions[0], g.rotations[0]);
        let a = to_screen(g.positions[0]);
        let tip = g.positions[0] + Vec3::new(fr.yaw.sin(), 0.0, fr.yaw.cos()) * (18.0 / scale);
        line(&mut pm, &[a, to_screen(tip)], (20, 40, 120, 255), 2.0);
        dot(&mut pm, a.0, a.1, 3.0, (20, 40, 120, 255));
    }
    // Panel 2: speeds and heights over time.
    let (qx, qy, qw, qh) = (800.0f32, 90.0f32, 780.0f32, 460.0f32);
    rect(&mut pm, qx, qy, qw, qh, (240, 240, 248, 255));
    text(&mut pm, "TIME (S)  ROOT SPEED BLUE  BALL SPEED ORANGE (M/S, 0-10)  BALL HEIGHT GRAY (0-3 M)  TOUCH RED  L/R TOE ON GROUND", qx as i32 + 6, qy as i32 + 6, 2, (60, 60, 90));
    let tx = |i: usize| qx + 10.0 + (qw - 20.0) * i as f32 / (n.max(2) - 1) as f32;
    let ty = |v: f32, max: f32| qy + qh - 40.0 - (qh - 80.0) * (v / max).clamp(0.0, 1.0);
    for s in 0..=((n as f32 / FPS) as usize) {
        let x = tx((s as f32 * FPS) as usize);
        line(
            &mut pm,
            &[(x, qy + 30.0), (x, qy + qh - 40.0)],
            (220, 220, 232, 255),
            1.0,
        );
        if s % 2 == 0 {
            text(
                &mut pm,
                &format!("{s}"),
                x as i32 - 3,
                (qy + qh - 34.0) as i32,
                2,
                (90, 90, 110),
            );
        }
    }
    let speed = |i: usize| -> f32 {
        let a = poses[i.saturating_sub(1)].positions[0];
        let b = poses[(i + 1).min(n - 1)].positions[0];
        let d = ((i + 1).min(n - 1) - i.saturating_sub(1)).max(1) as f32;
        Vec2::new(b.x - a.x, b.z - a.z).length() * FPS / d
    };
    let rs: Vec<(f32, f32)> = (0..n).map(|i| (tx(i), ty(speed(i), 10.0))).collect();
    line(&mut pm, &rs, (40, 90, 200, 255), 2.0);
    if clip.skill.has_ball() {
        let bs: Vec<(f32, f32)> = (0..n)
            .map(|i| (tx(i), ty(clip.frames[i].ball_velocity.length(), 10.0)))
            .collect();
        line(&mut pm, &bs, (240, 140, 20, 255), 2.0);
        let bh: Vec<(f32, f32)> = (0..n)
            .map(|i| (tx(i), ty(clip.frames[i].ball_position.y, 3.0)))
            .collect();
        line(&mut pm, &bh, (130, 130, 130, 255), 1.5);
    }
    for (i, f) in clip.frames.iter().enumerate() {
        if f.contacts.any_ball() {
            line(
                &mut pm,
                &[(tx(i), qy + 30.0), (tx(i), qy + 44.0)],
                (220, 30, 30, 255),
                2.0,
            );
        }
        if f.contacts.ground[2] {
            rect(&mut pm, tx(i), qy + qh - 20.0, 2.0, 5.0, (40, 150, 60, 255));
        }
        if f.contacts.ground[3] {
            rect(&mut pm, tx(i), qy + qh - 13.0, 2.0, 5.0, (20, 90, 40, 255));
        }
    }
    // Panel 3: filmstrip of side views (root-relative, facing right).
    let (fx, fy, fw, fh) = (20.0f32, 570.0f32, 1560.0f32, 410.0f32);
    rect(&mut pm, fx, fy, fw, fh, (246, 246, 252, 255));
    text(&mut pm, "SIDE VIEWS EVERY 8 FRAMES (FACING RIGHT)  LEFT LIMBS BLUE  RIGHT RED  FEET ON GROUND GREEN  BALL TOUCHED RED", fx as i32 + 6, fy as i32 + 6, 2, (60, 60, 90));
    let every = 8usize;
    let shown: Vec<usize> = (0..n).step_by(every).collect();
    let cols = 16usize;
    let rows = shown.len().div_ceil(cols).max(1);
    let cell_w = fw / cols as f32;
    let cell_h = ((fh - 24.0) / rows as f32).min(190.0);
    let s = cell_h / 2.1;
    let ground_col = (120, 150, 110, 255);
    for (k, &i) in shown.iter().enumerate() {
        let (c, r) = (k % cols, k / cols);
        let ox = fx + c as f32 * cell_w + cell_w * 0.5;
        let base = fy + 24.0 + (r as f32 + 1.0) * cell_h - 8.0;
        let g = &poses[i];
        let fr = GroundFrame::from_root(g.positions[0], g.rotations[0]);
        let proj = |p: Vec3| {
            let l = fr.to_local_point(p);
            (ox + l.z * s, base - l.y * s)
        };
        line(
            &mut pm,
            &[(ox - cell_w * 0.45, base), (ox + cell_w * 0.45, base)],
            ground_col,
            1.0,
        );
        for j in 1..24 {
            let par = PARENTS[j] as usize;
            let left = matches!(j, 1 | 4 | 7 | 10 | 13 | 16 | 18 | 20 | 22);
            let right = matches!(j, 2 | 5 | 8 | 11 | 14 | 17 | 19 | 21 | 23);
            let col = if left {
                (50, 90, 210, 255)
            } else if right {
                (210, 60, 50, 255)
            } else {
                (50, 50, 50, 255)
            };
            line(
                &mut pm,
                &[proj(g.positions[par]), proj(g.positions[j])],
                col,
                2.0,
            );
        }
        let head = proj(g.positions[joint::HEAD]);
        dot(
            &mut pm,
            head.0,
            head.1 - 0.06 * s,
            0.09 * s,
            (60, 60, 60, 255),
        );
        let f = &clip.frames[i];
        for (k, j) in [(2, joint::L_FOOT), (3, joint::R_FOOT)] {
            if f.contacts.ground[k] {
                let p = proj(g.positions[j]);
                dot(&mut pm, p.0, p.1, 3.0, (30, 160, 60, 255));
            }
        }
        if clip.skill.has_ball() {
            let l = fr.to_local_point(f.ball_position);
            if l.z.abs() < 1.6 && l.x.abs() < 3.0 {
                let b = proj(f.ball_position);
                let touched = (i.saturating_sub(every / 2)..(i + every / 2).min(n))
                    .any(|k| clip.frames[k].contacts.any_ball());
                dot(
                    &mut pm,
                    b.0,
                    b.1,
                    smg_core::BALL_RADIUS * s,
                    (245, 245, 245, 255),
                );
                ring(
                    &mut pm,
                    b.0,
                    b.1,
                    smg_core::BALL_RADIUS * s,
                    if touched {
                        (220, 30, 30, 255)
                    } else {
                        (40, 40, 40, 255)
                    },
                    1.5,
                );
            }
        }
        text(
            &mut pm,
            &format!("{:.1}", i as f32 / FPS),
            (ox - cell_w * 0.45) as i32,
            (base - cell_h + 12.0) as i32,
            1,
            (120, 120, 140),
        );
    }
    pm.encode_png().map_err(|e| PreviewError::Write {
        path: String::new(),
        message: e.to_string(),
    })
}

/// Renders and writes a preview PNG to `path`.
pub fn write_png(
    clip: &Clip,
    stats: &[String],
    path: &std::path::Path,
) -> Result<(), PreviewError> {
    let bytes = render_png(clip, stats)?;
    std::fs::write(path, bytes).map_err(|e| PreviewError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}
