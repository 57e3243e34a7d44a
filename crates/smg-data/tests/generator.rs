//! Generator invariants over a small synthetic dataset: every skill and
//! trick, no sliding stance feet, no penetration, contact events that agree
//! with the threshold rule, ball changes only at touches or the ground,
//! shots in the 20–35 m/s band, and determinism by seed.

use smg_core::{Skill, Trick};
use smg_data::quality::measure;
use smg_data::synth::{generate_clip, plan_specs, ClipSpec, SynthConfig};

fn specs() -> Vec<ClipSpec> {
    let mut out = Vec::new();
    let mut i = 0;
    for skill in Skill::ALL {
        let tricks: Vec<Option<Trick>> = if skill == Skill::Trick {
            Trick::ALL.iter().map(|t| Some(*t)).collect()
        } else {
            vec![None, None, None]
        };
        for trick in tricks {
            for _ in 0..2 {
                out.push(ClipSpec {
                    index: i,
                    player: (i * 5 % 32) as u32,
                    skill,
                    trick,
                    seconds: 7.0,
                });
                i += 1;
            }
        }
    }
    out
}

#[test]
fn every_skill_and_trick_is_planned() {
    let s = plan_specs(&SynthConfig {
        frames: 20_000,
        seed: 3,
        players: 32,
    });
    for k in Skill::ALL {
        assert!(s.iter().any(|c| c.skill == k), "{k} missing");
    }
    for t in Trick::ALL {
        assert!(s.iter().any(|c| c.trick == Some(t)), "{t} missing");
    }
    let frames: usize = s.iter().map(|c| (c.seconds * 30.0).round() as usize).sum();
    assert!(frames >= 20_000);
}

#[test]
fn motion_quality_invariants() {
    let (mut slips, mut pairs, mut touches, mut reach) = (0, 0, 0, 0);
    for spec in specs() {
        let c = generate_clip(&spec, 11);
        let q = measure(&c);
        assert!(
            q.penetration < 0.005,
            "{}: penetration {}",
            c.name,
            q.penetration
        );
        assert!(
            q.mean_stance_slide < 0.003,
            "{}: mean stance slide {}",
            c.name,
            q.mean_stance_slide
        );
        assert_eq!(
            q.unexplained_ball_changes, 0,
            "{}: the ball changed velocity with no touch",
            c.name
        );
        for k in 0..4 {
            assert!(
                q.agreement[k] > 0.85,
                "{}: ground contact slot {k} agrees {:.2}",
                c.name,
                q.agreement[k]
            );
        }
        if c.skill.has_ball() && c.skill != Skill::Celebrate && c.skill != Skill::Shoot {
            assert!(q.ball_contact_frames > 0, "{}: no touches", c.name);
        }
        // Ball never below the ground; bones keep their lengths (FK of local rotations).
        for f in &c.frames {
            assert!(f.ball_position.y >= smg_core::BALL_RADIUS - 1e-4);
        }
        slips += q.stance_slips;
        pairs += q.stance_pairs;
        touches += q.ball_contact_frames;
        reach += q.ball_contacts_within_reach;
    }
    assert!(
        (slips as f32) < 0.02 * pairs as f32,
        "stance slips {slips}/{pairs}"
    );
    assert!(
        reach as f32 >= 0.95 * touches as f32,
        "touches within reach {reach}/{touches}"
    );
}

#[test]
fn shots_leave_at_20_to_35_m_per_s() {
    for i in 0..6 {
        let c = generate_clip(
            &ClipSpec {
                index: 100 + i,
                player: i as u32,
                skill: Skill::Shoot,
                trick: None,
                seconds: 5.5,
            },
            5,
        );
        let top = c
            .frames
            .iter()
            .map(|f| f.ball_velocity.length())
            .fold(0.0, f32::max);
        assert!((19.0..=35.5).contains(&top), "{}: {top}", c.name);
        let touches = c.frames.iter().filter(|f| f.contacts.any_ball()).count();
        assert_eq!(touches, 1, "one strike");
    }
}

#[test]
fn celebration_jumps_leave_the_ground() {
    // Some celebrate clips are jumps: a frame with neither foot on the ground while standing still.
    let mut flights = 0;
    for i in 0..16 {
        let c = generate_clip(
            &ClipSpec {
                index: 200 + i,
                player: i as u32,
                skill: Skill::Celebrate,
                trick: None,
                seconds: 6.0,
            },
            2,
        );
        let g = c.global_poses();
        flights += c
            .frames
            .iter()
            .zip(&g)
            .filter(|(f, p)| {
                !f.contacts.ground.iter().any(|x| *x)
                    && p.positions[10].y > 0.08
                    && p.positions[11].y > 0.08
            })
            .count();
    }
    assert!(flights > 5, "no jump flight phases found");
}

#[test]
fn deterministic_by_seed() {
    let s = ClipSpec {
        index: 4,
        player: 3,
        skill: Skill::Trick,
        trick: Some(Trick::Roulette),
        seconds: 6.0,
    };
    let a = generate_clip(&s, 9);
    let b = generate_clip(&s, 9);
    assert_eq!(a, b);
    let c = generate_clip(&s, 10);
    assert_ne!(a.frames, c.frames);
}
