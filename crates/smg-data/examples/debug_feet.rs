use smg_data::synth::{generate_clip, ClipSpec};
use smg_core::{Skill, Trick};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let skill: Skill = args[1].parse().unwrap();
    let idx: usize = args[2].parse().unwrap();
    let trick = args.get(3).map(|t| t.parse::<Trick>().unwrap());
    let spec = ClipSpec { index: idx, player: (idx % 30) as u32, skill, trick, seconds: 8.0 };
    let c = generate_clip(&spec, 1);
    let g = c.global_poses();
    for i in 0..60 {
        let p = &g[i].positions;
        let fr = smg_core::GroundFrame::from_root(p[0], g[i].rotations[0]);
        let l = fr.to_local_point(p[7]); let r = fr.to_local_point(p[8]);
        println!("f{i:2} root {:.2},{:.2} yaw {:.2} L z{:.2} y{:.2}  R z{:.2} y{:.2} c={:06b}", p[0].x, p[0].z, fr.yaw, l.z, l.y, r.z, r.y, c.frames[i].contacts.to_bits());
    }
}
