use smg_data::synth::{generate_clip, ClipSpec};
use smg_core::{Skill, Trick, skeleton::JOINT_NAMES};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let skill: Skill = args[1].parse().unwrap();
    let trick = args.get(3).map(|t| t.parse::<Trick>().unwrap());
    let idx: usize = args[2].parse().unwrap();
    let spec = ClipSpec { index: idx, player: (idx % 30) as u32, skill, trick, seconds: 8.0 };
    let c = generate_clip(&spec, 1);
    let g = c.global_poses();
    for (i, p) in g.iter().enumerate() {
        let (j, y) = p.positions.iter().enumerate().map(|(j, v)| (j, v.y)).fold((0, 9.0), |a, b| if b.1 < a.1 { b } else { a });
        let lf = p.positions[7]; let rf = p.positions[8]; let hip = p.positions[1];
        if y < -0.01 || i % 15 == 0 {
            println!("f{i:3} min {:10} {y:.3} pelvis {:.3} lank {:.2},{:.2},{:.2} rank {:.2},{:.2},{:.2} root {:.2},{:.2} lhip-lank {:.2} c={:?}", JOINT_NAMES[j], p.positions[0].y, lf.x, lf.y, lf.z, rf.x, rf.y, rf.z, p.positions[0].x, p.positions[0].z, (hip-lf).length(), c.frames[i].contacts.to_bits());
        }
    }
}
