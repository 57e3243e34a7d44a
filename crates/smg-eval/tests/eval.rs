//! The committed skill classifier and the motion-matching baseline.

use burn::tensor::Device;
use glam::Vec2;
use smg_core::{Skill, PAST_FRAMES};
use smg_data::synth::{generate_clip, ClipSpec};
use smg_eval::classifier::{batch, window_input, WINDOW};
use smg_eval::mm::MotionMatcher;
use smg_runtime::PlanRequest;

fn clip(k: usize, player: u32, skill: Skill, seed: u64) -> smg_data::clip::Clip {
    generate_clip(
        &ClipSpec {
            index: k,
            player,
            skill,
            trick: None,
            seconds: 6.0,
        },
        seed,
    )
}

#[test]
fn the_committed_classifier_beats_chance_by_a_wide_margin_on_unseen_players() {
    let dev = Device::flex();
    let bytes = std::fs::read(format!(
        "{}/../../weights/classifier.safetensors",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("committed classifier");
    let model = smg_eval::classifier_file::load(&bytes, &dev).expect("classifier loads");
    let (mut right, mut total) = (0, 0);
    for (k, skill) in Skill::ALL.iter().enumerate() {
        for rep in 0..2 {
            let c = clip(
                k * 2 + rep,
                if rep == 0 { 25 } else { 28 },
                *skill,
                4242 + (k * 2 + rep) as u64,
            );
            let joints: Vec<_> = c
                .frames
                .iter()
                .map(|f| smg_core::forward_kinematics(&c.skeleton, &f.pose).positions)
                .collect();
            let g = smg_core::GroundFrame::from_root(
                c.frames[30].pose.root,
                c.frames[30].pose.rotations[0],
            );
            let x = batch(&[window_input(&joints[30..30 + WINDOW], &g)], &dev);
            let pred = model
                .forward(x)
                .argmax(1)
                .into_data()
                .convert::<i64>()
                .try_to_vec::<i64>()
                .unwrap()[0] as usize;
            right += (pred == skill.index()) as usize;
            total += 1;
        }
    }
    let acc = right as f32 / total as f32;
    assert!(
        acc >= 0.5,
        "accuracy {acc:.2} on fresh clips of unseen players (chance 0.17)"
    );
    assert!(
        smg_eval::classifier_file::load(&bytes[..bytes.len() / 3], &dev).is_err(),
        "a truncated file is refused"
    );
}

#[test]
fn motion_matching_is_deterministic_and_follows_the_request() {
    let clips: Vec<_> = (0..12)
        .map(|k| {
            clip(
                k,
                (k % 4) as u32,
                if k % 3 == 0 {
                    Skill::Stand
                } else {
                    Skill::Dribble
                },
                100 + k as u64,
            )
        })
        .collect();
    let mm = MotionMatcher::new(clips.clone());
    assert!(mm.len() > 1000);
    let c = &clips[1];
    let req = PlanRequest {
        skill: Skill::Dribble,
        past: c.frames[20..20 + PAST_FRAMES].to_vec(),
        target_velocity: Vec2::new(3.0, 0.0),
        command_velocity: Vec2::new(3.0, 0.0),
        future_velocity: Vec::new(),
        seed: 0,
        first_frame: 0,
        shot_in_flight: false,
        arrows_changed: false,
    };
    let a = mm.plan(&req).expect("a match");
    let b = mm.plan(&req).expect("a match");
    assert_eq!(a.frames, b.frames, "the same request gives the same plan");
    let last = req.past.last().unwrap().pose.root;
    assert!(
        (a.frames[0].pose.root - last).length() < 0.5,
        "the match starts at the played root"
    );
    assert!(a.validate(0, last).is_ok());
}
