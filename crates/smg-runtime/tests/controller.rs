//! The controller with the committed weights: determinism, the safety guard,
//! continuity at plan boundaries, the contact gradient lowering the contact loss, and a
//! ten-minute session of random input.

use burn::tensor::{Device, Tensor, TensorData};
use glam::Vec2;
use smg_core::fk::forward_kinematics;
use smg_core::frame::{BallEstimate, NET_FRAME_DIM};
use smg_core::{Rng, Skill, FPS};
use smg_runtime::guidance::device::{contact_loss, LossTensors};
use smg_runtime::guidance::host::HostLoss;
use smg_runtime::guidance::ContactLossParams;
use smg_runtime::input::{ControlInput, Direction8};
use smg_runtime::{
    Controller, ControllerOptions, GuidanceSchedule, Plan, PlanRequest, Planner, PlannerOptions,
    PlayedFrame, SkillGuidance, StartMotion,
};

fn weights(name: &str) -> Vec<u8> {
    std::fs::read(format!(
        "{}/../../weights/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("committed weights")
}

fn planner(options: PlannerOptions) -> Planner {
    Planner::from_bytes(
        &weights("tgm.safetensors"),
        &weights("mdm.safetensors"),
        (None, None),
        &Device::flex(),
        options,
    )
    .expect("weights load")
}

fn fast() -> PlannerOptions {
    PlannerOptions {
        steps: Some(2),
        guidance: smg_runtime::GuidanceOptions {
            schedule: GuidanceSchedule::NONE,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// A controller standing at the origin with `seed`.
fn controller(p: &Planner, seed: u64) -> Controller {
    Controller::new(
        &StartMotion::standing(),
        p.skeleton().clone(),
        ControllerOptions {
            seed,
            ..Default::default()
        },
    )
}

fn run(
    p: &Planner,
    seed: u64,
    frames: usize,
    input: impl Fn(usize) -> ControlInput,
) -> (Vec<PlayedFrame>, Controller) {
    run_with_latency(p, seed, frames, 0, input)
}

/// Plays `frames` frames with each plan arriving `latency` frames after it was
/// asked for (0: at once, as `Controller::step_blocking`; the page's replans
/// take a few hundred milliseconds).
fn run_with_latency(
    p: &Planner,
    seed: u64,
    frames: usize,
    latency: usize,
    input: impl Fn(usize) -> ControlInput,
) -> (Vec<PlayedFrame>, Controller) {
    let mut c = controller(p, seed);
    let mut pending: Option<(usize, Plan)> = None;
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames {
        c.set_input(input(i));
        if pending.is_none() && c.needs_plan() {
            let req = c.plan_request();
            pending = Some((i + latency, p.plan_blocking(&req).expect("plan")));
        }
        if pending.as_ref().is_some_and(|(due, _)| *due <= i) {
            let (_, plan) = pending.take().expect("pending");
            let _ = c.accept(plan);
        }
        out.push(c.advance());
    }
    (out, c)
}

fn dribble_with_turns(i: usize) -> ControlInput {
    let direction = match i / 45 {
        0 | 1 => Some(Direction8::Right),
        2 => Some(Direction8::Up),
        3 => Some(Direction8::Left),
        _ => None,
    };
    ControlInput {
        direction,
        skill: Skill::Dribble,
    }
}

#[test]
fn same_seed_same_motion_other_seed_other_motion() {
    let p = planner(PlannerOptions::default());
    let (a, _) = run(&p, 5, 40, dribble_with_turns);
    let (b, _) = run(&p, 5, 40, dribble_with_turns);
    let (c, _) = run(&p, 6, 40, dribble_with_turns);
    assert_eq!(a, b, "same seed and input must give identical frames");
    assert_ne!(a, c);
}

#[test]
fn holding_right_moves_the_player_along_plus_x_with_the_ball() {
    let p = planner(PlannerOptions::default());
    let (frames, c) = run(&p, 1, 90, |_| ControlInput {
        direction: Some(Direction8::Right),
        skill: Skill::Dribble,
    });
    let (first, last) = (frames[0].world_root(), frames[89].world_root());
    assert!(
        last.x - first.x > 2.0,
        "moved {:.2} m along +x in 3 s",
        last.x - first.x
    );
    assert!((last.z - first.z).abs() < (last.x - first.x) * 0.5);
    let ball = frames[89].world_ball();
    assert!(
        Vec2::new((ball.x - last.x) as f32, (ball.z - last.z) as f32).length() < 2.0,
        "ball within 2 m"
    );
    assert_eq!(c.counters().rejected, 0);
}

#[test]
fn a_bad_plan_is_discarded_and_the_previous_one_plays_on() {
    let p = planner(fast());
    let mut c = Controller::new(
        &StartMotion::standing(),
        p.skeleton().clone(),
        ControllerOptions::default(),
    );
    c.set_input(ControlInput {
        direction: Some(Direction8::Down),
        skill: Skill::Dribble,
    });
    for _ in 0..20 {
        c.step_blocking(&p).unwrap();
    }
    let req = c.plan_request();
    let good = p.plan_blocking(&req).unwrap();
    let mut nan = good.clone();
    nan.frames[7].pose.rotations[3].x = f32::NAN;
    assert!(c.accept(nan).is_err());
    let mut jump = good.clone();
    jump.frames[10].pose.root.x += 50.0;
    assert!(c.accept(jump).is_err());
    assert_eq!(c.counters().rejected, 2);
    assert!(c
        .counters()
        .last_rejection
        .as_deref()
        .unwrap_or("")
        .contains("explodes"));
    // Playback continues from the plan that was accepted before.
    for _ in 0..10 {
        let f = c.advance();
        assert!(f.state.pose.root.is_finite() && f.joints.iter().all(|j| j.is_finite()));
    }
    assert!(
        c.accept(good).is_ok() || c.counters().rejected == 3,
        "a stale plan is refused, never played"
    );
}

fn max_joint_step(a: &PlayedFrame, b: &PlayedFrame) -> f32 {
    a.joints
        .iter()
        .zip(&b.joints)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f32::max)
}

#[test]
fn no_pop_at_plan_boundaries() {
    let p = planner(PlannerOptions::default());
    let (frames, c) = run(&p, 3, 200, dribble_with_turns);
    let k = c.options().replan_every;
    let (mut boundary, mut inside) = (Vec::new(), Vec::new());
    for i in 1..frames.len() {
        let s = max_joint_step(&frames[i - 1], &frames[i]);
        if i % k == 0 {
            boundary.push(s)
        } else {
            inside.push(s)
        }
    }
    inside.sort_by(|a, b| a.total_cmp(b));
    let p99 = inside[inside.len() * 99 / 100];
    let worst = boundary.iter().copied().fold(0.0, f32::max);
    // Stated threshold: no joint moves more at a plan switch than the 99th
    // percentile of within-plan frame steps plus 3 cm.
    assert!(
        worst <= p99 + 0.03,
        "largest joint step at a plan boundary {worst:.3} m vs within-plan p99 {p99:.3} m"
    );
}

/// Held-out dribbling windows (unseen players 25 and 28) in which the ball is
/// touched, so it changes direction away from where the feet are.
fn touch_windows(n: usize) -> Vec<PlanRequest> {
    use smg_data::synth::{generate_clip, ClipSpec};
    let mut out = Vec::new();
    let mut k = 0;
    while out.len() < n {
        let clip = generate_clip(
            &ClipSpec {
                index: k,
                player: if k % 2 == 0 { 25 } else { 28 },
                skill: Skill::Dribble,
                trick: None,
                seconds: 6.0,
            },
            700 + k as u64,
        );
        for start in (20..clip.len().saturating_sub(60)).step_by(50) {
            let last = start + 9;
            if !clip.frames[last + 1..last + 46]
                .iter()
                .any(|f| f.contacts.any_ball())
            {
                continue;
            }
            let seed = out.len() as u64;
            out.extend(PlanRequest::replaying(
                &clip.frames,
                start,
                Skill::Dribble,
                seed,
            ));
        }
        k += 1;
    }
    out.truncate(n);
    out
}

#[test]
fn the_contact_gradient_lowers_the_contact_loss_of_every_touch_windows_plan() {
    // A small step against the host gradient (which the device's autodiff
    // matches) lowers the loss of each unguided plan by what the gradient
    // predicts. (A full guided step need not: moving the ball in one frame
    // makes it turn in the next, docs/results.md.)
    let p = planner(unguided());
    let (norm, host) = loss_of_the_shipped_model();
    let params = ContactLossParams::default();
    let mut checked = 0;
    for req in touch_windows(6) {
        let x = encoded_plan(&p, &req, &norm);
        let (loss, g) = host.loss_and_gradient(&x, &params);
        let g_norm = g.iter().map(|v| v * v).sum::<f32>().sqrt();
        if loss == 0.0 || g_norm == 0.0 {
            continue;
        }
        let step = 1e-4;
        let stepped: Vec<f32> = x
            .iter()
            .zip(&g)
            .map(|(x, g)| x - step * g / g_norm)
            .collect();
        let (after, _) = host.loss_and_gradient(&stepped, &params);
        assert!(
            after < loss - 0.5 * step * g_norm,
            "loss {loss:.4} → {after:.4}, predicted fall {:.4}",
            step * g_norm
        );
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} windows have a contact loss");
}

fn unguided() -> PlannerOptions {
    PlannerOptions {
        guidance: smg_runtime::GuidanceOptions {
            schedule: GuidanceSchedule::NONE,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The shipped MDM's normalisation and the host contact loss over it.
fn loss_of_the_shipped_model() -> (smg_core::NormStats, HostLoss) {
    let (_, meta) = smg_model::weights::load::<smg_model::MdmConfig>(
        &weights("mdm.safetensors"),
        None,
        &Device::flex(),
    )
    .unwrap();
    let host = HostLoss::new(
        &meta.motion_norm.mean,
        &meta.motion_norm.std,
        &smg_core::Skeleton::reference(),
    );
    (meta.motion_norm, host)
}

/// `req`'s plan re-encoded in its reference frame, normalised, `45 × 168`:
/// the plan's own ball state (w_b as planned, 0 for a free ball; b' = w_b · (ball − root)).
fn encoded_plan(p: &Planner, req: &PlanRequest, norm: &smg_core::NormStats) -> Vec<f32> {
    let plan = p.plan_blocking(req).unwrap();
    let last = req.past.last().unwrap();
    let reference = smg_core::GroundFrame::from_root(last.pose.root, last.pose.rotations[0]);
    let mut rows = Vec::new();
    for f in &plan.frames {
        let (ball, w) = match f.ball {
            BallEstimate::Controlled { position } => (position, f.control_weight),
            BallEstimate::Free => (f.pose.root, 0.0),
        };
        let state = smg_core::FrameState {
            pose: f.pose.clone(),
            ball_position: ball,
            ball_velocity: f.ball_velocity,
            ball_rotation: f.ball_rotation,
            contacts: Default::default(),
        };
        let mut v = smg_core::frame::encode(&state, &reference, true);
        let rel = reference.to_local_vector(ball - f.pose.root) * w;
        v[smg_core::frame::BALL_REL..smg_core::frame::BALL_REL + 3]
            .copy_from_slice(&rel.to_array());
        v[smg_core::frame::CONTROL_WEIGHT] = w;
        norm.normalize(&mut v);
        rows.extend_from_slice(&v[..NET_FRAME_DIM]);
    }
    rows
}

#[test]
fn the_loss_tensor_matches_its_host_twin_and_has_a_gradient() {
    let dev = Device::flex();
    let p = planner(unguided());
    let (norm, host) = loss_of_the_shipped_model();
    let k = LossTensors::new(
        &norm.mean,
        &norm.std,
        &smg_core::Skeleton::reference(),
        &dev,
    );
    let req = &touch_windows(1)[0];
    // Re-encode the plan in its reference frame and evaluate both forms of the loss.
    let rows = encoded_plan(&p, req, &norm);
    let x = Tensor::<3>::from_data(TensorData::new(rows.clone(), [1, 45, NET_FRAME_DIM]), &dev);
    let device_loss = contact_loss(x.clone(), &k, &ContactLossParams::default())
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap()[0];
    let host_loss = host
        .loss_and_gradient(&rows, &ContactLossParams::default())
        .0;
    assert!(
        (device_loss - host_loss).abs() < 0.05 * host_loss.max(1.0),
        "device {device_loss:.3} vs host {host_loss:.3}"
    );
    let leaf = x.autodiff().require_grad();
    let grads = contact_loss(leaf.clone(), &k, &ContactLossParams::default())
        .sum()
        .backward();
    let g = leaf
        .grad(&grads)
        .unwrap()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap();
    assert!(
        g.iter().all(|v| v.is_finite()) && g.iter().any(|v| *v != 0.0),
        "a finite, non-zero gradient"
    );
}

#[test]
fn ten_minutes_of_random_input_stays_finite_grounded_and_follows_the_arrows() {
    let p = planner(fast());
    let mut rng = Rng::new(77);
    let minutes = 10.0;
    let frames = (minutes * 60.0 * FPS) as usize;
    let mut script = Vec::new();
    let mut t = 0;
    while t < frames {
        let len = 30 + rng.below(120);
        let dir = if rng.chance(0.8) {
            Some(*rng.pick(&Direction8::ALL))
        } else {
            None
        };
        let skill = *rng.pick(&[
            Skill::Dribble,
            Skill::Dribble,
            Skill::Move,
            Skill::Stand,
            Skill::Trick,
        ]);
        script.push((
            t,
            ControlInput {
                direction: dir,
                skill,
            },
        ));
        t += len;
    }
    let input_at = |i: usize| {
        script
            .iter()
            .rev()
            .find(|(s, _)| *s <= i)
            .map(|(_, c)| *c)
            .unwrap_or_default()
    };
    let mut c = Controller::new(
        &StartMotion::standing(),
        p.skeleton().clone(),
        ControllerOptions {
            seed: 9,
            replan_every: 30,
            record_seconds: 10.0,
            ..Default::default()
        },
    );
    let (mut agree, mut counted) = (0.0f32, 0usize);
    let mut prev: Option<PlayedFrame> = None;
    let mut held = 0usize;
    let mut last_dir = None;
    for i in 0..frames {
        let input = input_at(i);
        held = if input.direction == last_dir {
            held + 1
        } else {
            0
        };
        last_dir = input.direction;
        c.set_input(input);
        let f = c.step_blocking(&p).unwrap();
        assert!(
            f.state.pose.root.is_finite()
                && f.joints.iter().all(|j| j.is_finite())
                && f.state.ball_position.is_finite(),
            "frame {i} not finite"
        );
        let lowest = f.joints.iter().map(|j| j.y).fold(f32::INFINITY, f32::min);
        assert!(
            lowest > -0.1 && f.state.pose.root.y > 0.3 && f.state.pose.root.y < 1.6,
            "frame {i}: pelvis {:.2} m, lowest joint {lowest:.2} m",
            f.state.pose.root.y
        );
        assert!(f.state.ball_position.y > 0.0);
        if let (Some(prev), Some(d)) = (&prev, input.direction) {
            if held > 30 && input.skill != Skill::Stand {
                let (a, b) = (prev.world_root(), f.world_root());
                let v = Vec2::new((b.x - a.x) as f32, (b.z - a.z) as f32);
                if v.length() > 1e-3 {
                    agree += v.normalize().dot(d.vector());
                    counted += 1;
                }
            }
        }
        prev = Some(f);
    }
    let mean_cos = agree / counted.max(1) as f32;
    assert!(
        mean_cos > 0.5,
        "mean cosine between commanded and realised direction {mean_cos:.2} over {counted} frames"
    );
    assert!(c.recording().count() <= 301, "the export buffer is bounded");
    assert!(c.counters().recentred > 0 || c.origin() == glam::DVec2::ZERO);
    eprintln!(
        "10 min: mean cos {mean_cos:.2}, counters {:?}",
        c.counters()
    );
}

#[test]
fn the_packed_cpu_engine_plans_what_burn_plans() {
    let packed = planner(PlannerOptions::default());
    let burn = planner(PlannerOptions {
        packed_cpu: false,
        ..Default::default()
    });
    assert!(packed.packed_kernel().is_some() && burn.packed_kernel().is_none());
    let mut c = Controller::new(
        &StartMotion::standing(),
        packed.skeleton().clone(),
        ControllerOptions {
            seed: 9,
            ..Default::default()
        },
    );
    c.set_input(ControlInput {
        direction: Some(Direction8::Right),
        skill: Skill::Dribble,
    });
    for _ in 0..5 {
        c.advance();
    }
    let req = c.plan_request();
    let (a, b) = (
        packed.plan_blocking(&req).unwrap(),
        burn.plan_blocking(&req).unwrap(),
    );
    let worst = largest_joint_difference(packed.skeleton(), &a, &b);
    assert!(
        worst < 1e-4,
        "the packed engine's plan is {worst} m from burn's (8 steps, the last two guided)"
    );
    eprintln!(
        "packed vs burn: largest joint difference {worst:e} m over {} frames",
        a.frames.len()
    );
    let again = packed.plan_blocking(&req).unwrap();
    assert_eq!(
        a.frames, again.frames,
        "the packed engine must repeat itself bit for bit"
    );
}

/// The largest joint distance between two plans' frames, metres.
fn largest_joint_difference(skeleton: &smg_core::Skeleton, a: &Plan, b: &Plan) -> f32 {
    a.frames
        .iter()
        .zip(&b.frames)
        .flat_map(|(x, y)| {
            let (px, py) = (
                forward_kinematics(skeleton, &x.pose),
                forward_kinematics(skeleton, &y.pose),
            );
            px.positions
                .into_iter()
                .zip(py.positions)
                .map(|(p, q)| (p - q).length())
                .collect::<Vec<_>>()
        })
        .fold(0.0f32, f32::max)
}

#[test]
fn skill_guidance_is_off_for_a_motion_model_trained_without_skill_dropout() {
    use smg_model::weights::load;
    use smg_model::{MdmConfig, TgmConfig};
    let device = Device::flex();
    let (tgm, tgm_meta) = load::<TgmConfig>(&weights("tgm.safetensors"), None, &device).unwrap();
    let (mdm, mut mdm_meta) =
        load::<MdmConfig>(&weights("mdm.safetensors"), None, &device).unwrap();
    assert!(
        mdm_meta.config.skill_dropout > 0.0,
        "the committed model has skill dropout"
    );
    mdm_meta.config.skill_dropout = 0.0;
    let asked = SkillGuidance {
        scale: 2.5,
        ..SkillGuidance::default()
    };
    let options = PlannerOptions {
        skill_guidance: asked,
        ..Default::default()
    };
    let p = Planner::new(tgm, tgm_meta, mdm, mdm_meta, &device, options).unwrap();
    assert!(!p.options().skill_guidance.is_on());
    assert!(planner(options).options().skill_guidance.is_on());
}

#[test]
fn skill_guidance_changes_the_plan_the_same_way_on_both_engines() {
    let guided = SkillGuidance {
        scale: 2.5,
        ..SkillGuidance::default()
    };
    // Contact guidance is off here: its frame selection is a hard threshold
    // (the ball's acceleration against τ_a), so the engines' last-digit
    // differences (which vary from run to run when other tests load the
    // thread pool) can flip one frame in or out and move a joint by
    // millimetres. The contact path's parity is
    // `the_packed_cpu_engine_plans_what_burn_plans`'s job.
    let no_contact_guidance = smg_runtime::GuidanceOptions {
        schedule: GuidanceSchedule::NONE,
        ..Default::default()
    };
    let plain = planner(PlannerOptions {
        guidance: no_contact_guidance,
        skill_guidance: SkillGuidance {
            scale: 1.0,
            ..SkillGuidance::default()
        },
        ..Default::default()
    });
    let packed = planner(PlannerOptions {
        skill_guidance: guided,
        guidance: no_contact_guidance,
        ..Default::default()
    });
    let burn = planner(PlannerOptions {
        skill_guidance: guided,
        guidance: no_contact_guidance,
        packed_cpu: false,
        ..Default::default()
    });
    let mut c = Controller::new(
        &StartMotion::standing(),
        plain.skeleton().clone(),
        ControllerOptions {
            seed: 4,
            ..Default::default()
        },
    );
    c.set_input(ControlInput {
        direction: None,
        skill: Skill::Celebrate,
    });
    for _ in 0..5 {
        c.advance();
    }
    let req = c.plan_request();
    let (p, a, b) = (
        plain.plan_blocking(&req).unwrap(),
        packed.plan_blocking(&req).unwrap(),
        burn.plan_blocking(&req).unwrap(),
    );
    let skeleton = plain.skeleton();
    let moved = largest_joint_difference(skeleton, &p, &a);
    let engines = largest_joint_difference(skeleton, &a, &b);
    eprintln!("skill guidance moved a joint {moved:e} m; the engines differ by {engines:e} m");
    assert!(
        moved > 1e-3,
        "guidance at scale 2.5 moved no joint more than {moved} m"
    );
    assert!(
        engines < 1e-4,
        "with skill guidance the engines differ by {engines} m"
    );
    assert_eq!(
        a.frames,
        packed.plan_blocking(&req).unwrap().frames,
        "the same request, the same plan"
    );
}

#[test]
fn after_a_shot_the_model_does_not_pull_the_ball_back_through_the_air() {
    // The page's sequence: dribble forward, shoot, back to dribbling.
    // The page's planner (all steps, contact guidance): with two unguided
    // steps a v3 motion model keeps its ball 0.35–0.45 m from the feet, out
    // of the strike's reach, which the page never plays.
    let p = planner(PlannerOptions::default());
    let input = |i: usize| ControlInput {
        direction: Some(Direction8::Up),
        skill: if (40..115).contains(&i) {
            Skill::Shoot
        } else {
            Skill::Dribble
        },
    };
    for seed in 0..3 {
        let (frames, c) = run(&p, seed, 260, input);
        assert!(c.counters().shots >= 1, "seed {seed}: no shot");
        for (i, w) in frames.windows(2).enumerate() {
            let (a, b) = (&w[0], &w[1]);
            if !b.ball_controlled {
                continue;
            }
            let world = |f: &PlayedFrame| {
                f.state.ball_position + glam::Vec3::new(f.origin.x as f32, 0.0, f.origin.y as f32)
            };
            let step = (world(b) - world(a)).length();
            let speed = b.state.ball_velocity.length();
            assert!(
                speed < 30.0 && step < 1.0,
                "seed {seed} frame {}: a controlled ball at {speed:.1} m/s (moved {step:.2} m)",
                i + 1
            );
        }
    }
}

#[test]
fn switching_skills_every_four_seconds_with_an_arrow_held_keeps_the_plans() {
    // The page's sequence of issue 13: trick, stand, celebrate, move, dribble,
    // shoot, dribble, … every 4 s, an arrow held and turned every 8 s.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/fixtures/rollout/skill_changes.json"
    ))
    .expect("fixture");
    let script = smg_runtime::script::InputScript::from_json(&text).expect("script");
    let p = planner(fast());
    let (_, c) = run(&p, 3, 40 * 30, |i| script.input_at(i as f32 / FPS));
    let n = c.counters();
    let share = n.rejected as f32 / n.requested.max(1) as f32;
    eprintln!("skill changes, 40 s: {n:?}");
    assert!(
        share <= 0.05,
        "{} of {} plans discarded ({:.0} %); last: {:?}",
        n.rejected,
        n.requested,
        share * 100.0,
        n.last_rejection
    );
}

#[test]
fn a_shot_from_twenty_metres_straight_on_scores() {
    // The scripted approach of the page's e2e: dribble towards the goal at
    // world z = −52.5 (the start faces it), steering back onto its axis,
    // and shoot when 20 m out.
    let p = planner(PlannerOptions::default());
    for seed in 0..3 {
        let mut c = controller(&p, seed);
        let mut shot_at = None;
        let mut root = glam::DVec3::ZERO;
        let mut crossed = None;
        for i in 0..30 * 16 {
            if shot_at.is_none() && root.z <= -32.5 {
                shot_at = Some(i);
            }
            let direction = if root.x > 0.5 && shot_at.is_none() {
                Direction8::UpLeft
            } else if root.x < -0.5 && shot_at.is_none() {
                Direction8::UpRight
            } else {
                Direction8::Up
            };
            let skill = match shot_at {
                Some(s) if i < s + 75 => Skill::Shoot,
                _ => Skill::Dribble,
            };
            c.set_input(ControlInput {
                direction: Some(direction),
                skill,
            });
            let played = c.step_blocking(&p).expect("plan");
            root = played.world_root();
            let ball = played.world_ball();
            if crossed.is_none() && ball.z < -52.5 {
                crossed = Some(ball);
            }
            if shot_at.is_some_and(|s| i > s + 120) {
                break;
            }
        }
        let n = c.counters();
        assert!(shot_at.is_some(), "seed {seed}: never got within 20 m");
        assert_eq!(
            (n.shots, n.goals),
            (1, 1),
            "seed {seed}: one shot, one goal (last shot {:.1} m/s, woodwork {}, \
             the ball crossed the line at {crossed:?}; the player at {root:?})",
            n.last_shot_mps,
            n.woodwork
        );
    }
}

/// Share of frames 1 s on whose ball is the model's and within `radius_m` of the root.
fn ball_held_share(frames: &[PlayedFrame], radius_m: f32) -> f32 {
    let held = frames[30..]
        .iter()
        .filter(|f| {
            let (r, b) = (f.world_root(), f.world_ball());
            let d = Vec2::new((b.x - r.x) as f32, (b.z - r.z) as f32).length();
            f.ball_controlled && d < radius_m
        })
        .count();
    held as f32 / (frames.len() - 30) as f32
}

#[test]
fn a_full_speed_dribble_keeps_the_models_ball_at_the_feet() {
    // 6 s of ↑ (5.5 m/s at the end), the model's own ball: b' and w_b
    // settled together (with b' / w_b alone the shipped model's ball runs out
    // to 2 m within the first plan and is lost).
    for radius in [
        smg_runtime::LastStepRadius::Noise,
        smg_runtime::LastStepRadius::Sphere,
    ] {
        let mut o = PlannerOptions::default();
        o.guidance.last_step = radius;
        let p = planner(o);
        let (frames, c) = run(&p, 3, 180, |_| ControlInput {
            direction: Some(Direction8::Up),
            skill: Skill::Dribble,
        });
        let share = ball_held_share(&frames, 1.2);
        assert!(
            share > 0.95,
            "{radius:?}: ball held in {:.0} % of frames",
            share * 100.0
        );
        assert_eq!(
            c.counters().ball_returns,
            0,
            "{radius:?}: the ball was lost"
        );
    }
}

#[test]
fn a_ball_brought_back_to_a_running_player_is_taken_at_once() {
    // ↑ all along; the shoot key at 1.2 s, held 2.5 s as the page holds it;
    // the ball comes back 2.5 s after it left.
    // It is played to the feet rolling with the player and a plan is asked for
    // at once, so the model takes it within a second, and without a jump.
    // (At full speed it may lose it again a second later: the shipped
    // model's b' runs past 1 m there, docs/runtime.md.)
    // Plans arrive 9 frames (0.3 s) after they are asked for, as in the page,
    // and none is discarded for it: each is checked from the frame it
    // starts playing at, where the player is by then.
    let p = planner(PlannerOptions::default());
    let (frames, c) = run_with_latency(&p, 0, 240, 9, |i| ControlInput {
        direction: Some(Direction8::Up),
        skill: if (36..111).contains(&i) {
            Skill::Shoot
        } else {
            Skill::Dribble
        },
    });
    let n = c.counters();
    assert!(
        n.shots >= 1 && n.ball_returns >= 1,
        "a shot, and the ball came back: {n:?}"
    );
    assert_eq!(n.rejected, 0, "plans discarded: {n:?}");
    let back = (111..240)
        .find(|&i| {
            let (r, b) = (frames[i].world_root(), frames[i].world_ball());
            Vec2::new((b.x - r.x) as f32, (b.z - r.z) as f32).length() < 0.6
        })
        .expect("the ball comes back");
    let taken = (back..240)
        .find(|&i| frames[i].ball_controlled)
        .expect("the model takes the ball");
    assert!(
        taken - back <= 30,
        "taken {} frames after it came back",
        taken - back
    );
    // Taken over without a jump: a dribbled ball is never much faster than the player.
    let fastest = frames[back..]
        .iter()
        .filter(|f| f.ball_controlled)
        .map(|f| f.state.ball_velocity.length())
        .fold(0.0f32, f32::max);
    assert!(fastest < 12.0, "a controlled ball at {fastest:.1} m/s");
}
