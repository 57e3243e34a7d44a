use smg_data::synth::{player::PlayerStyle, skills::common::SkillCtx, skills::shoot, feet::FootSeg};
use smg_core::Rng;
fn main() {
    let style = PlayerStyle::generate(9, 1);
    let skel = style.skeleton();
    let mut rng = Rng::derive(1, 31);
    let mut ctx = SkillCtx { rng: &mut rng, style: &style, skel: &skel, params: smg_physics::BallParams::grass() };
    let plan = shoot::build(&mut ctx, 8.0);
    for k in 0..2 { println!("foot {k}");
        for s in &plan.feet[k].segs { match s { FootSeg::Plant(p) => println!("  plant {:.2}-{:.2} at {:.2},{:.2}", p.t0, p.t1, p.ankle.x, p.ankle.z), FootSeg::Swing(w) => println!("  swing {:.2}-{:.2} wps {}", w.t0, w.t1, w.waypoints.len()) } }
    }
    for i in (0..40).step_by(5) { let r = plan.path[i]; println!("path {i} {:.2},{:.2} v {:.2}", r.position.x, r.position.y, r.speed()); }
}
