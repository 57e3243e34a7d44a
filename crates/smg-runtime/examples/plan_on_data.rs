//! Runs the planner on ground-truth pasts from freshly generated clips and
//! prints how far the planned root path is from the clip's own future
//! (a quick health check of the conditions).
//! `cargo run --release -p smg-runtime --example plan_on_data`

use burn::tensor::Device;
use glam::Vec2;
use smg_core::{Skill, PAST_FRAMES};
use smg_data::synth::{generate_clip, ClipSpec};
use smg_runtime::{PlanRequest, Planner, PlannerOptions};

fn main() {
    let dev = Device::flex();
    let tgm = std::fs::read("weights/tgm.safetensors").expect("run from the repository root");
    let mdm = std::fs::read(std::env::var("MDM").unwrap_or("weights/mdm.safetensors".into()))
        .expect("run from the repository root");
    let schedule: smg_runtime::GuidanceSchedule = std::env::args()
        .nth(1)
        .unwrap_or("end2".into())
        .parse()
        .unwrap();
    let mut opts = PlannerOptions::default();
    opts.guidance.schedule = schedule;
    if let Some(v) = std::env::args().nth(2) {
        opts.guidance.variant = v.parse().unwrap();
    }
    println!("guidance {schedule} {:?}", opts.guidance.variant);
    let planner = Planner::from_bytes(&tgm, &mdm, (None, None), &dev, opts).expect("weights load");
    for (k, skill) in [Skill::Dribble, Skill::Move, Skill::Stand, Skill::Shoot]
        .into_iter()
        .enumerate()
    {
        let clip = generate_clip(
            &ClipSpec {
                index: k,
                player: 25,
                skill,
                trick: None,
                seconds: 8.0,
            },
            991 + k as u64,
        );
        for start in [30usize, 90, 150] {
            let req = PlanRequest::replaying(&clip.frames, start, skill, 1).expect("a long clip");
            let last = start + PAST_FRAMES - 1;
            let fut = (last + 45).min(clip.len() - 1);
            let (p0, p1) = (clip.frames[last].pose.root, clip.frames[fut].pose.root);
            let v = req.target_velocity;
            let plan = planner.plan_blocking(&req).unwrap();
            let mut max_step = 0.0f32;
            let mut prev = p0;
            for f in &plan.frames {
                max_step = max_step.max((f.pose.root - prev).length());
                prev = f.pose.root;
            }
            let end = plan.frames[fut - last - 1].pose.root;
            if std::env::var("VERBOSE").is_ok() {
                let by: Vec<String> = (0..45)
                    .step_by(5)
                    .map(|i| match plan.frames[i].ball {
                        smg_core::frame::BallEstimate::Controlled { position } => format!(
                            "{:.2}/{:.2}",
                            position.y,
                            clip.frames[last + 1 + i].ball_position.y
                        ),
                        _ => "free".into(),
                    })
                    .collect();
                println!("   ball y plan/gt: {}", by.join(" "));
                for i in 0..1 {
                    let (a, b, t) = (
                        plan.frames[i].pose.root,
                        clip.frames[last + 1 + i].pose.root,
                        plan.trajectory[i].position,
                    );
                    println!("   {i}: plan ({:.2},{:.2},{:.2}) gt ({:.2},{:.2},{:.2}) traj ({:.2},{:.2})", a.x - p0.x, a.y, a.z - p0.z, b.x - p0.x, b.y, b.z - p0.z, t.x - p0.x, t.y - p0.z);
                }
            }
            let traj_end = plan.trajectory[fut - last - 1].position;
            println!(
                "{:9} start {start:3}: v {:.2} m/s, end error {:.2} m (traj cond end error {:.2}), max root step {:.3} m, pelvis y {:.2}, valid {:?}",
                skill.name(),
                v.length(),
                (Vec2::new(end.x, end.z) - Vec2::new(p1.x, p1.z)).length(),
                (traj_end - Vec2::new(p1.x, p1.z)).length(),
                max_step,
                end.y,
                plan.validate(0, p0).err()
            );
        }
    }
}
