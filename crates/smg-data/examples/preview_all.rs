use smg_data::synth::{generate_clip, ClipSpec};
use smg_core::{Skill, Trick};
fn main() {
    let out = std::path::Path::new("/tmp/previews");
    std::fs::create_dir_all(out).unwrap();
    let specs: Vec<(Skill, Option<Trick>)> = vec![(Skill::Dribble, None), (Skill::Move, None), (Skill::Stand, None), (Skill::Shoot, None), (Skill::Celebrate, None)]
        .into_iter().chain(Trick::ALL.iter().map(|t| (Skill::Trick, Some(*t)))).collect();
    for (i, (skill, trick)) in specs.iter().enumerate() {
        let spec = ClipSpec { index: i * 10, player: (i * 3) as u32, skill: *skill, trick: *trick, seconds: 8.0 };
        let c = generate_clip(&spec, 1);
        let name = format!("{}{}.png", skill, trick.map(|t| format!("_{t}")).unwrap_or_default());
        smg_data::preview::write_png(&c, &["STATS".into()], &out.join(name)).unwrap();
    }
}
