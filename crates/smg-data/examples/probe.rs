use smg_data::synth::{generate_clip, ClipSpec};
use smg_core::{Skill, Trick};
fn main() {
    let specs: Vec<(Skill, Option<Trick>)> = vec![(Skill::Dribble, None), (Skill::Move, None), (Skill::Stand, None), (Skill::Shoot, None), (Skill::Celebrate, None)]
        .into_iter().chain(Trick::ALL.iter().map(|t| (Skill::Trick, Some(*t)))).collect();
    for (i, (skill, trick)) in specs.iter().enumerate() {
        for rep in 0..3 {
            let spec = ClipSpec { index: i * 10 + rep, player: (i * 3 + rep) as u32, skill: *skill, trick: *trick, seconds: 8.0 };
            let c = generate_clip(&spec, 1);
            let q = smg_data::quality::measure(&c);
            println!("{:32} slide={:.3} ({:.2}cm) stance max={:.4} mean={:.5} pen={:.3} agree={:?} ball {}/{} unexpl={}", c.name, q.slide.value(), q.slide.toe_cm_per_frame(), q.max_stance_slide, q.mean_stance_slide, q.penetration, q.agreement.map(|a| (a*100.0).round()), q.ball_contacts_within_reach, q.ball_contact_frames, q.unexplained_ball_changes);
        }
    }
}
