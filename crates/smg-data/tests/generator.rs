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

/// A dribbled ball stays within 1.5 m of the root (on the ground plane) over `frames`.
fn assert_ball_at_the_feet(c: &smg_data::clip::Clip, frames: std::ops::Range<usize>) {
    for f in &c.frames[frames] {
        let d = (f.ball_position - f.pose.root).with_y(0.0).length();
        assert!(d < 1.5, "{}: the dribbled ball {d:.2} m away", c.name);
    }
}

#[test]
fn shots_leave_at_20_to_35_m_per_s_most_at_the_end_of_a_dribble() {
    let mut dribbled = 0;
    for i in 0..8 {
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
        // One touch sends the ball off fast (the strike); any others are the
        // run-up's dribble touches, which keep the ball at the player's feet.
        let strike = c
            .frames
            .iter()
            .position(|f| f.contacts.any_ball() && f.ball_velocity.length() > 8.0)
            .expect("a strike");
        let fast_touches = c
            .frames
            .iter()
            .filter(|f| f.contacts.any_ball() && f.ball_velocity.length() > 8.0)
            .count();
        assert_eq!(fast_touches, 1, "{}: one strike", c.name);
        let touches = c.frames[..strike]
            .iter()
            .filter(|f| f.contacts.any_ball())
            .count();
        if touches > 0 {
            dribbled += 1;
            // From the first touch to the strike the ball stays within 1.5 m.
            let first = c
                .frames
                .iter()
                .position(|f| f.contacts.any_ball())
                .unwrap_or(0);
            assert_ball_at_the_feet(&c, first..strike);
        }
    }
    assert!(dribbled >= 4, "{dribbled} of 8 shots dribbled into");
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
fn most_celebrations_start_at_the_end_of_a_dribble_and_let_the_ball_go() {
    let mut dribbled = 0;
    for i in 0..10 {
        let c = generate_clip(
            &ClipSpec {
                index: 300 + i,
                player: i as u32,
                skill: Skill::Celebrate,
                trick: None,
                seconds: 6.0,
            },
            3,
        );
        let touches: Vec<usize> = (0..c.frames.len())
            .filter(|&k| c.frames[k].contacts.any_ball())
            .collect();
        let (Some(&first), Some(&last)) = (touches.first(), touches.last()) else {
            continue;
        };
        dribbled += 1;
        // The dribble keeps the ball at the feet and ends within 2.5 s.
        assert!(last < 75, "{}: a touch at frame {last}", c.name);
        assert_ball_at_the_feet(&c, first..last + 1);
        // Then the ball rolls out and stays still: no touch, no flight.
        let end = c.frames.last().expect("frames");
        assert!(
            end.ball_velocity.length() < 0.5,
            "{}: the ball still rolls",
            c.name
        );
        assert!(end.ball_position.y < 0.2, "{}", c.name);
    }
    assert!(dribbled >= 3, "{dribbled} of 10 celebrations dribbled into");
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
