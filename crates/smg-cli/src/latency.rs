//! `smg bench latency`: control-to-response inside the controller, with no
//! page: frames from an input change until the generated motion answers.
//!
//! Each scenario dribbles up (−Z) for three seconds, then changes the input:
//! four turns (90° right and left, 135°, 180°), a stop (keys released), a
//! skill change (dribble → trick) and a shot. Turns report the frames until
//! the root's travel direction has moved 15° from the old one and until it is
//! within 45° of the new one; the stop, the frames until the root is under
//! 0.5 m/s; the shot, until the ball is faster than 10 and than 15 m/s (dribble
//! touches stay under 8 m/s); the skill change, until the first frame of a plan
//! asked for after the change is played (natively that plan is made at once). The
//! same controller drives the diffusion planner (packed CPU engine, replan on
//! input change, as the page does) and the motion-matching baseline; the
//! third column is the controller's own smoothed request (what it asks the
//! trajectory model for), which bounds what any model can show.

use glam::Vec2;
use smg_core::{Skill, FPS};
use smg_data::dataset::Split;
use smg_eval::mm::MotionMatcher;
use smg_eval::runner::Method;
use smg_runtime::hfte::{HfteParams, CAMDM_POSITION_EXPONENT};
use smg_runtime::input::{ControlInput, Direction8, Smoothing};
use smg_runtime::{ControllerOptions, Planner, PlannerOptions, StartMotion};
use std::path::Path;

/// Frames of dribbling before the input changes.
const LEAD_IN_FRAMES: usize = 90;
/// Frames watched after the change.
const WATCH_FRAMES: usize = 75;
/// Ball speed that marks a shot's first response, m/s (dribble touches stay
/// under it: 2.8–7.7 m/s in the data).
const SHOT_FIRST_M_PER_S: f32 = 10.0;
/// Ball speed of a shot that is away, m/s.
const SHOT_FULL_M_PER_S: f32 = 15.0;
/// Frames over which the travel direction is measured.
const HEADING_SPAN: usize = 5;

/// What changes at the event.
#[derive(Clone, Copy)]
enum Event {
    Turn(Direction8),
    Stop,
    Skill(Skill),
    Shot,
}

impl Event {
    fn name(self) -> String {
        match self {
            Event::Turn(Direction8::Right) => "turn 90° right".into(),
            Event::Turn(Direction8::Left) => "turn 90° left".into(),
            Event::Turn(Direction8::DownRight) => "turn 135° right".into(),
            Event::Turn(Direction8::Down) => "turn 180°".into(),
            Event::Turn(d) => format!("turn to {d:?}"),
            Event::Stop => "stop (keys released)".into(),
            Event::Skill(s) => format!("skill change to {}", s.name()),
            Event::Shot => "shot".into(),
        }
    }

    fn input_after(self) -> ControlInput {
        match self {
            Event::Turn(d) => ControlInput {
                direction: Some(d),
                skill: Skill::Dribble,
            },
            Event::Stop => ControlInput {
                direction: None,
                skill: Skill::Dribble,
            },
            Event::Skill(s) => ControlInput {
                direction: Some(Direction8::Up),
                skill: s,
            },
            Event::Shot => ControlInput {
                direction: Some(Direction8::Up),
                skill: Skill::Shoot,
            },
        }
    }
}

/// The turns and the stop, in the tables' order.
const MOVEMENT_EVENTS: [Event; 5] = [
    Event::Turn(Direction8::Right),
    Event::Turn(Direction8::Left),
    Event::Turn(Direction8::DownRight),
    Event::Turn(Direction8::Down),
    Event::Stop,
];

/// Frames to the first response and to the full response (None: not within
/// the watched frames).
type Response = (Option<usize>, Option<usize>);

/// What one scenario measured: its response, and the toe slide over the
/// watched frames (cm per contact frame, [`smg_eval::metrics::foot_sliding`]).
struct Outcome {
    response: Response,
    toe_slide_cm: f32,
}

fn angle_between(a: Vec2, b: Vec2) -> f32 {
    let (a, b) = (a.normalize_or_zero(), b.normalize_or_zero());
    a.perp_dot(b).atan2(a.dot(b)).abs().to_degrees()
}

/// Plays one scenario; `requested` measures the controller's smoothed
/// request instead of the generated root.
fn scenario(method: &Method, event: Event, seed: u64, requested: bool) -> Outcome {
    let mut c = method.controller(&StartMotion::standing(), seed);
    c.set_replan_on_change(true);
    let before = ControlInput {
        direction: Some(Direction8::Up),
        skill: Skill::Dribble,
    };
    let mut roots: Vec<Vec2> = Vec::new();
    let mut first = None;
    let mut full = None;
    let mut old_heading = Direction8::Up.vector();
    let mut plan_after_change_at: Option<u64> = None;
    let mut watched: Vec<smg_eval::metrics::Joints> = Vec::new();
    for frame in 0..LEAD_IN_FRAMES + WATCH_FRAMES {
        let after = frame >= LEAD_IN_FRAMES;
        c.set_input(if after { event.input_after() } else { before });
        if c.needs_plan() {
            let req = c.plan_request();
            if let Some(plan) = method.plan(&req) {
                if c.accept(plan).is_ok() && after && plan_after_change_at.is_none() {
                    plan_after_change_at = Some(c.next_frame());
                }
            }
        }
        let played = c.advance();
        let root = played.world_root();
        roots.push(Vec2::new(root.x as f32, root.z as f32));
        let since = frame.saturating_sub(LEAD_IN_FRAMES);
        let heading = if requested {
            c.velocities().0
        } else if roots.len() > HEADING_SPAN {
            (roots[roots.len() - 1] - roots[roots.len() - 1 - HEADING_SPAN]) * FPS
                / HEADING_SPAN as f32
        } else {
            Vec2::ZERO
        };
        if frame + 1 == LEAD_IN_FRAMES && heading.length() > 0.3 {
            old_heading = heading;
        }
        if !after {
            continue;
        }
        let shift = glam::Vec3::new(played.origin.x as f32, 0.0, played.origin.y as f32);
        let mut joints = [glam::Vec3::ZERO; smg_core::JOINT_COUNT];
        for (out, j) in joints.iter_mut().zip(&played.joints) {
            *out = *j + shift;
        }
        watched.push(joints);
        match event {
            Event::Turn(d) => {
                if heading.length() > 0.3 {
                    if first.is_none() && angle_between(heading, old_heading) >= 15.0 {
                        first = Some(since);
                    }
                    if full.is_none() && angle_between(heading, d.vector()) <= 45.0 {
                        full = Some(since);
                    }
                }
            }
            Event::Stop => {
                if first.is_none() && heading.length() < 0.8 * old_heading.length().max(0.5) {
                    first = Some(since);
                }
                if full.is_none() && heading.length() < 0.5 {
                    full = Some(since);
                }
            }
            Event::Skill(_) => {
                if let Some(at) = plan_after_change_at {
                    if played.index >= at && first.is_none() {
                        first = Some(since);
                        full = first;
                    }
                }
            }
            Event::Shot => {
                let v = played.state.ball_velocity.length();
                if first.is_none() && v > SHOT_FIRST_M_PER_S {
                    first = Some(since);
                }
                if full.is_none() && v > SHOT_FULL_M_PER_S {
                    full = Some(since);
                }
            }
        }
    }
    Outcome {
        response: (first, full),
        toe_slide_cm: smg_eval::metrics::foot_sliding(&watched).1,
    }
}

fn median(mut v: Vec<usize>) -> Option<usize> {
    v.sort_unstable();
    v.get(v.len() / 2).copied()
}

/// Median over seeds of the first and full responses, and how many seeds never responded.
fn summarise(runs: &[Response]) -> String {
    let first: Vec<usize> = runs.iter().filter_map(|r| r.0).collect();
    let full: Vec<usize> = runs.iter().filter_map(|r| r.1).collect();
    let cell = |v: Option<usize>| {
        v.map(|f| format!("{f} ({:.0} ms)", f as f32 * 1000.0 / FPS))
            .unwrap_or("–".into())
    };
    let missing = runs.len() - full.len();
    let note = if missing > 0 {
        format!(", {missing} of {} never", runs.len())
    } else {
        String::new()
    };
    format!("{} / {}{note}", cell(median(first)), cell(median(full)))
}

/// Runtime variants of the planner that the `--variants` table compares
/// (what each costs in quality: `smg eval`'s Table 5 rows).
fn planner_variants() -> Vec<(&'static str, PlannerOptions)> {
    let base = PlannerOptions::default();
    // Every plan at one exponent, the plans that answer the arrows too.
    let exponent = |position: f32| PlannerOptions {
        hfte: HfteParams {
            position,
            input_change_position: 0.0,
            ..base.hfte
        },
        ..base
    };
    let answer = |position: f32| PlannerOptions {
        hfte: HfteParams {
            input_change_position: position,
            ..base.hfte
        },
        ..base
    };
    vec![
        ("default", base),
        ("answering plans at the steering exponent", answer(0.0)),
        ("answering plans at 8", answer(8.0)),
        ("answering plans at 16", answer(16.0)),
        ("answering plans at 32", answer(32.0)),
        (
            "w/o anticipation (one target velocity)",
            PlannerOptions {
                anticipate: false,
                ..base
            },
        ),
        (
            "CAMDM's position exponent 0.4",
            exponent(CAMDM_POSITION_EXPONENT),
        ),
        ("position exponent 8", exponent(8.0)),
        ("position exponent 1", exponent(1.0)),
        (
            "CAMDM's HFTE (both)",
            PlannerOptions {
                anticipate: false,
                ..exponent(CAMDM_POSITION_EXPONENT)
            },
        ),
        (
            if base.continuity {
                "w/o continuity correction"
            } else {
                "with the continuity correction"
            },
            PlannerOptions {
                continuity: !base.continuity,
                ..base
            },
        ),
        (
            "w/o TGM (straight line)",
            PlannerOptions {
                use_tgm: false,
                ..base
            },
        ),
    ]
}

/// Variants of the controller that the `--variants` table compares, each
/// with the default planner.
fn controller_variants() -> Vec<(&'static str, ControllerOptions)> {
    let turning = |deg_per_s: f32| ControllerOptions {
        smoothing: Smoothing {
            max_turn_deg_per_s: deg_per_s,
            ..Smoothing::default()
        },
        ..ControllerOptions::default()
    };
    vec![
        ("smoothing turns at 200°/s", turning(200.0)),
        ("smoothing turns at 270°/s", turning(270.0)),
    ]
}

/// The `--variants` table: the diffusion planner's responses under each
/// runtime variant, turns and the stop only.
fn run_variants(planner: &mut Planner, seeds: usize) -> anyhow::Result<()> {
    let events = MOVEMENT_EVENTS;
    let variants: Vec<(&str, PlannerOptions, ControllerOptions)> = planner_variants()
        .into_iter()
        .map(|(name, p)| (name, p, ControllerOptions::default()))
        .chain(
            controller_variants()
                .into_iter()
                .map(|(name, c)| (name, PlannerOptions::default(), c)),
        )
        .collect();
    print!("| event |");
    for (name, _, _) in &variants {
        print!(" {name} |");
    }
    println!();
    println!("|---|{}", "---|".repeat(variants.len()));
    let mut rows: Vec<Vec<String>> = events.iter().map(|e| vec![e.name()]).collect();
    let mut slide_row = vec!["toe slide after the change, cm per contact frame".to_string()];
    for (_, options, controller) in &variants {
        planner.set_options(*options)?;
        let mut slides = Vec::new();
        for (event, row) in events.iter().zip(rows.iter_mut()) {
            let method = Method::Diffusion(&*planner, *controller);
            let outcomes: Vec<Outcome> = (0..seeds.max(1))
                .map(|s| scenario(&method, *event, s as u64 + 1, false))
                .collect();
            slides.extend(outcomes.iter().map(|o| o.toe_slide_cm));
            let runs: Vec<Response> = outcomes.iter().map(|o| o.response).collect();
            row.push(summarise(&runs));
        }
        let mean = slides.iter().sum::<f32>() / slides.len().max(1) as f32;
        slide_row.push(format!("{mean:.2}"));
    }
    for row in rows.into_iter().chain([slide_row]) {
        println!("| {} |", row.join(" | "));
    }
    Ok(())
}

/// Runs the benchmark, printing a Markdown table (with `variants`, one
/// column per runtime variant of the diffusion planner instead).
pub fn run(weights: &Path, data: &Path, seeds: usize, variants: bool) -> anyhow::Result<()> {
    let device = burn::tensor::Device::flex();
    let mut planner =
        crate::rollout_cmd::load_planner(weights, &device, smg_runtime::PlannerOptions::default())?;
    if variants {
        println!(
            "Frames (at 30 fps) from the input change to the first response / the full response, SMGDiff (packed engine) under each runtime variant, median of {seeds} seeds.\n"
        );
        return run_variants(&mut planner, seeds);
    }
    let ds = crate::load_dataset(data)?;
    let matcher = MotionMatcher::new(ds.clips_in(Split::Train).cloned().collect());
    let events = MOVEMENT_EVENTS
        .into_iter()
        .chain([Event::Skill(Skill::Trick), Event::Shot]);
    println!(
        "Frames (at 30 fps) from the input change to the first response / the full response, median of {seeds} seeds; what each means: docs/runtime.md and crates/smg-cli/src/latency.rs.\n"
    );
    println!("| event | SMGDiff (packed engine) | motion matching | the controller's request |");
    println!("|---|---|---|---|");
    for event in events {
        let per = |g: &Method, requested: bool| -> Vec<Response> {
            (0..seeds.max(1))
                .map(|s| scenario(g, event, s as u64 + 1, requested).response)
                .collect()
        };
        let diffusion = per(
            &Method::Diffusion(&planner, ControllerOptions::default()),
            false,
        );
        let mm = per(&Method::MotionMatching(&matcher), false);
        let request = match event {
            Event::Turn(_) | Event::Stop => {
                summarise(&per(&Method::MotionMatching(&matcher), true))
            }
            _ => "–".into(),
        };
        println!(
            "| {} | {} | {} | {request} |",
            event.name(),
            summarise(&diffusion),
            summarise(&mm)
        );
    }
    Ok(())
}
