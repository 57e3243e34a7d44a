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
    for (i, f) in c.frames.iter().enumerate() {
        for (k, j) in [(0usize, 10usize), (1, 11)] {
            if f.contacts.ball[k] {
                let d = (g[i].positions[j] - f.ball_position).length();
                let hip = g[i].positions[if k == 0 { 1 } else { 2 }];
                let ank = g[i].positions[if k == 0 { 7 } else { 8 }];
                println!("f{i} foot{k} dist {d:.3} toe {:?} ball {:?} hip-ankle {:.3} pelvis {:.3}", g[i].positions[j], f.ball_position, (hip-ank).length(), g[i].positions[0].y);
            }
        }
    }
}
