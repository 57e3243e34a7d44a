//! Measures contact guidance on ground-truth pasts from freshly generated
//! held-out clips (players 25 and 28): the contact loss of the plans (paper
//! §3.3, on the decoded frames), foot sliding (toe displacement per frame
//! while the toe is under 5 cm) and ms per replan, for no guidance and for
//! the two gradient variants.
//! `cargo run --release -p smg-runtime --example guidance_variants [windows]`

use burn::tensor::Device;
use glam::Vec2;
use smg_core::skeleton::joint;
use smg_core::{forward_kinematics, Skill, PAST_FRAMES};
use smg_data::synth::{generate_clip, ClipSpec};
use smg_runtime::guidance::host::planned_contact_loss;
use smg_runtime::guidance::ContactLossParams;
use smg_runtime::{GradientVariant, GuidanceSchedule, PlanRequest, Planner, PlannerOptions};

fn main() {
    let windows: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(24);
    let dev = Device::flex();
    let tgm = std::fs::read("weights/tgm.safetensors").expect("run from the repository root");
    let mdm = std::fs::read("weights/mdm.safetensors").expect("run from the repository root");
    let mut requests = Vec::new();
    let skills = [Skill::Dribble, Skill::Trick, Skill::Shoot, Skill::Stand];
    let mut k = 0;
    while requests.len() < windows {
        let skill = skills[k % skills.len()];
        let clip = generate_clip(
            &ClipSpec {
                index: k,
                player: if k % 2 == 0 { 25 } else { 28 },
                skill,
                trick: None,
                seconds: 8.0,
            },
            5000 + k as u64,
        );
        for start in (20..clip.len().saturating_sub(PAST_FRAMES + 46)).step_by(60) {
            let seed = requests.len() as u64;
            requests.extend(PlanRequest::replaying(&clip.frames, start, skill, seed));
        }
        k += 1;
    }
    requests.truncate(windows);
    println!("| guidance | contact loss (mean per plan) | plans with loss > 0 | toe slide cm/frame | ms per replan (median) |");
    println!("|---|---|---|---|---|");
    for (name, schedule, variant) in [
        ("none", GuidanceSchedule::NONE, GradientVariant::PredictedX0),
        (
            "end2, ∇ w.r.t. x̂0 (official code)",
            GuidanceSchedule::END2,
            GradientVariant::PredictedX0,
        ),
        (
            "end2, ∇ w.r.t. x_t (paper text)",
            GuidanceSchedule::END2,
            GradientVariant::ThroughNetwork,
        ),
    ] {
        let mut opts = PlannerOptions::default();
        opts.guidance.schedule = schedule;
        opts.guidance.variant = variant;
        let planner =
            Planner::from_bytes(&tgm, &mdm, (None, None), &dev, opts).expect("weights load");
        let (mut loss, mut positive, mut slide, mut slide_n, mut ms) =
            (0.0f32, 0usize, 0.0f32, 0usize, Vec::new());
        for req in &requests {
            let plan = planner.plan_blocking(req).expect("plan");
            ms.push(plan.timings.total_ms);
            let joints: Vec<_> = plan
                .frames
                .iter()
                .map(|f| forward_kinematics(planner.skeleton(), &f.pose).positions)
                .collect();
            let l = planned_contact_loss(
                &plan.frames,
                planner.skeleton(),
                &ContactLossParams::default(),
            );
            loss += l;
            positive += (l > 0.0) as usize;
            for w in joints.windows(2) {
                for j in [joint::L_FOOT, joint::R_FOOT] {
                    if w[1][j].y < 0.05 {
                        slide += Vec2::new(w[1][j].x - w[0][j].x, w[1][j].z - w[0][j].z).length()
                            * 100.0;
                        slide_n += 1;
                    }
                }
            }
        }
        ms.sort_by(|a, b| a.total_cmp(b));
        println!(
            "| {name} | {:.3} | {positive} / {} | {:.2} | {:.0} |",
            loss / requests.len() as f32,
            requests.len(),
            slide / slide_n.max(1) as f32,
            ms[ms.len() / 2]
        );
    }
}
