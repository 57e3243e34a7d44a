use smg_data::synth::{plan_specs, generate_clip, SynthConfig};
fn main() {
    let cfg = SynthConfig { frames: 60000, seed: 1, players: 32 };
    let (mut slips, mut pairs) = (0, 0);
    for s in plan_specs(&cfg) {
        let c = generate_clip(&s, 1);
        let q = smg_data::quality::measure(&c);
        slips += q.stance_slips; pairs += q.stance_pairs;
        if q.max_stance_slide > 0.03 || q.unexplained_ball_changes > 0 { println!("{} max {:.3} slips {} unexpl {}", c.name, q.max_stance_slide, q.stance_slips, q.unexplained_ball_changes); }
    }
    println!("slips {slips}/{pairs}");
}
