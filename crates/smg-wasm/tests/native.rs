//! The browser session on the native CPU backend: the golden run the wasm
//! tests compare against, input errors, corrupt weights.

use burn::tensor::Device;
use smg_wasm::golden::{self, Golden};
use smg_wasm::session::{FrameOut, MAX_INTERRUPTS_IN_A_ROW, MESSAGE_FRAMES};
use smg_wasm::{Session, SessionOptions};

fn weights(name: &str) -> Vec<u8> {
    std::fs::read(format!(
        "{}/../../weights/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .expect("committed weights")
}

fn golden_path() -> String {
    format!(
        "{}/../../tests/fixtures/golden/session_cpu.json",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn the_golden_session_is_reproduced() {
    let mut s = Session::new(
        &weights("tgm.safetensors"),
        &weights("mdm.safetensors"),
        &golden::options(),
        &Device::flex(),
        "cpu",
    )
    .unwrap();
    s.set_input("right", "dribble").unwrap();
    let frames = futures_lite::future::block_on(s.advance(golden::FRAMES)).unwrap();
    let got = Golden::from_frames(&frames);
    if std::env::var("SMG_UPDATE_GOLDEN").is_ok() {
        std::fs::write(golden_path(), serde_json::to_string(&got).unwrap()).unwrap();
    }
    let want: Golden = serde_json::from_str(
        &std::fs::read_to_string(golden_path())
            .expect("golden file (SMG_UPDATE_GOLDEN=1 to write it)"),
    )
    .unwrap();
    // Bit-exact within one build; across builds the CPU kernels differ (with or
    // without burn's rayon/SIMD features, which workspace feature unification
    // turns on) by ~1e-7 m.
    let d = got.max_difference(&want);
    assert!(
        d < 1e-4,
        "the native CPU run differs from its golden file by {d} m"
    );
}

#[test]
fn bad_input_and_bad_weights_give_clear_errors() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let mut s = Session::new(&t, &m, &SessionOptions::default(), &Device::flex(), "cpu").unwrap();
    assert!(s
        .set_input("sideways", "dribble")
        .unwrap_err()
        .contains("unknown direction"));
    assert!(s.set_input("up", "juggle").unwrap_err().contains("juggle"));
    let truncated = &t[..t.len() / 2];
    let e = Session::new(
        truncated,
        &m,
        &SessionOptions::default(),
        &Device::flex(),
        "cpu",
    )
    .err()
    .expect("truncated weights refused")
    .to_string();
    assert!(e.contains("trajectory"), "{e}");
    let e = Session::new(&m, &t, &SessionOptions::default(), &Device::flex(), "cpu")
        .err()
        .expect("swapped files refused")
        .to_string();
    assert!(e.contains("weights"), "{e}");
    let wrong_sha = SessionOptions {
        mdm_sha256: Some("00".repeat(32)),
        ..Default::default()
    };
    let e = Session::new(&t, &m, &wrong_sha, &Device::flex(), "cpu")
        .err()
        .expect("sha mismatch refused")
        .to_string();
    assert!(e.to_lowercase().contains("sha"), "{e}");
    let bad_opts = SessionOptions {
        guidance: Some("middle".into()),
        ..Default::default()
    };
    assert!(Session::new(&t, &m, &bad_opts, &Device::flex(), "cpu").is_err());
    for scale in [f32::NAN, -1.0, 20.0] {
        let bad = SessionOptions {
            skill_guidance: Some(scale),
            ..Default::default()
        };
        let e = Session::new(&t, &m, &bad, &Device::flex(), "cpu")
            .err()
            .expect("a skill guidance scale out of range is refused")
            .to_string();
        assert!(e.contains("skillGuidance"), "{e}");
    }
}

#[test]
fn bvh_export_has_the_requested_length() {
    let mut s = Session::new(
        &weights("tgm.safetensors"),
        &weights("mdm.safetensors"),
        &golden::options(),
        &Device::flex(),
        "cpu",
    )
    .unwrap();
    s.set_input("up", "move").unwrap();
    futures_lite::future::block_on(s.advance(45)).unwrap();
    let bvh = s.export_bvh(1.0);
    assert!(bvh.starts_with("HIERARCHY") && bvh.contains("Frames: 30"));
    assert!(s.stats().counters.accepted >= 1);
}

#[test]
fn the_replan_benchmark_reports_every_step_and_leaves_the_motion_alone() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let opts = SessionOptions {
        steps: Some(2),
        ..golden::options()
    };
    let mut a = Session::new(&t, &m, &opts, &Device::flex(), "cpu").unwrap();
    let mut b = Session::new(&t, &m, &opts, &Device::flex(), "cpu").unwrap();
    assert!(
        a.engine().starts_with("packed "),
        "the CPU session runs the packed engine, not {}",
        a.engine()
    );
    let report = futures_lite::future::block_on(a.bench_replans(3, true)).unwrap();
    assert_eq!((report.reps, report.steps_ms.len()), (3, 2));
    assert!(report.median_ms > 0.0 && report.p90_ms >= report.median_ms);
    let unguided = futures_lite::future::block_on(a.bench_replans(1, false)).unwrap();
    assert!(!unguided.guided);
    let (fa, fb) = (
        futures_lite::future::block_on(a.advance(20)).unwrap(),
        futures_lite::future::block_on(b.advance(20)).unwrap(),
    );
    assert_eq!(
        fa, fb,
        "benchmarking must not change what the session plays"
    );
}

#[test]
fn a_warm_up_replan_does_not_change_the_motion() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let mut a = Session::new(&t, &m, &golden::options(), &Device::flex(), "cpu").unwrap();
    let mut b = Session::new(&t, &m, &golden::options(), &Device::flex(), "cpu").unwrap();
    let ms = futures_lite::future::block_on(a.warm_up()).unwrap();
    assert!(ms > 0.0);
    assert_eq!(
        futures_lite::future::block_on(a.advance(20)).unwrap(),
        futures_lite::future::block_on(b.advance(20)).unwrap()
    );
}

#[test]
fn adaptive_steps_respect_pinned_steps_and_stay_within_the_schedule() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let pinned = SessionOptions {
        steps: Some(2),
        adaptive_steps: true,
        adaptive_replan: true,
        seed: 5,
        ..Default::default()
    };
    let mut s = Session::new(&t, &m, &pinned, &Device::flex(), "cpu").unwrap();
    s.set_input("right", "dribble").unwrap();
    let frames = futures_lite::future::block_on(s.advance(75)).unwrap();
    assert!(frames
        .iter()
        .all(|f| f.joints.iter().all(|v| v.is_finite())));
    assert_eq!(s.stats().steps, 2, "pinned steps never adapt");
    let adaptive = SessionOptions {
        adaptive_steps: true,
        adaptive_replan: true,
        seed: 5,
        ..Default::default()
    };
    let mut s = Session::new(&t, &m, &adaptive, &Device::flex(), "cpu").unwrap();
    assert_eq!(
        s.stats().steps,
        8,
        "a session starts with the trained steps"
    );
    s.set_input("up", "dribble").unwrap();
    futures_lite::future::block_on(s.advance(75)).unwrap();
    let st = s.stats();
    assert!(
        [2, 4, 8].contains(&st.steps),
        "steps {} are not a respacing of 8",
        st.steps
    );
    // The interval may grow on a loaded machine (adaptive replan, up to 40
    // frames) and shrink again, so the interval in force at the end does not
    // bound the plans made before it; the widest one does (75 frames at one
    // plan per 40 at most: 2 plans).
    assert!(
        (15..=40).contains(&st.replan_every),
        "replan interval {}",
        st.replan_every
    );
    assert!(
        st.counters.accepted as usize >= 75usize.div_ceil(40),
        "{} plans in 75 frames at one per {} frames ({:?})",
        st.counters.accepted,
        st.replan_every,
        st.counters
    );
}

#[test]
fn an_input_change_replaces_the_frames_not_yet_shown_and_plays_on_smoothly() {
    const SHOWN: u64 = 60;
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let opts = golden::options();
    // Dribbling up the screen for two seconds, 30 frames generated ahead.
    let session = || {
        let mut s = Session::new(&t, &m, &opts, &Device::flex(), "cpu").unwrap();
        s.set_input("up", "dribble").unwrap();
        let frames = futures_lite::future::block_on(s.advance(SHOWN as usize + 30)).unwrap();
        (s, frames)
    };
    let (mut a, ahead) = session();
    // The page shows frame SHOWN when the player presses right.
    let first = a.set_input_at("right", "dribble", SHOWN).unwrap();
    let margin = a.splice_margin();
    assert_eq!(
        first,
        Some(SHOWN + MESSAGE_FRAMES),
        "the frames after the messages are replaced"
    );
    // The next advance returns the frames up to the new plan at once, from the
    // plan in play turned towards the new arrows, and stops before it replans.
    let steered = futures_lite::future::block_on(a.advance(40)).unwrap();
    assert_eq!(steered.len() as u64, margin, "frames up to the new plan");
    assert_eq!(
        steered[0].index,
        SHOWN + MESSAGE_FRAMES,
        "frames resume at the splice"
    );
    let replanned = futures_lite::future::block_on(a.advance(20)).unwrap();
    assert_eq!(replanned[0].index, SHOWN + MESSAGE_FRAMES + margin);
    let stats = a.stats();
    assert_eq!(
        (stats.splices, stats.replaced_frames),
        (1, 30 - MESSAGE_FRAMES)
    );
    assert!(
        stats.counters.steered_frames > 0,
        "the plan in play was turned"
    );
    // The steered frames travel in another direction than the ones they replace.
    let travel = |frames: &[FrameOut]| {
        let (a, b) = (&frames[0].joints, &frames[frames.len() - 1].joints);
        (b[2] - a[2]).atan2(b[0] - a[0])
    };
    let old = &ahead[(SHOWN + MESSAGE_FRAMES) as usize..(SHOWN + MESSAGE_FRAMES + margin) as usize];
    let turned = (travel(&steered) - travel(old)).abs().to_degrees();
    assert!(turned > 2.0, "the steered frames turn {turned:.1}°");
    // The first new frame continues the last kept one and the new plan the
    // steered frames: no joint moves further than it did between frames.
    let jump = |x: &[f32], y: &[f32]| {
        x.chunks(3)
            .zip(y.chunks(3))
            .map(|(p, q)| {
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
            })
            .fold(0.0f32, f32::max)
    };
    // A joint moves at most this far from one frame to the next while dribbling.
    let stride = ahead
        .windows(2)
        .map(|w| jump(&w[0].joints, &w[1].joints))
        .fold(0.0f32, f32::max);
    let kept = &ahead[(SHOWN - 1 + MESSAGE_FRAMES) as usize];
    for (x, y, what) in [
        (kept, &steered[0], "at the splice"),
        (
            &steered[steered.len() - 1],
            &replanned[0],
            "at the new plan",
        ),
    ] {
        let j = jump(&x.joints, &y.joints);
        assert!(
            j < stride + 0.05,
            "a joint jumps {j:.2} m {what} (at most {stride:.2} m a frame before)"
        );
    }
    // Same seed, same presses at the same frames: the same frames (the
    // margin follows measured replan times, so the replay names the frames).
    let (mut b, _) = session();
    b.set_input_from(
        "right",
        "dribble",
        SHOWN + MESSAGE_FRAMES,
        SHOWN + MESSAGE_FRAMES + margin,
    )
    .unwrap();
    assert_eq!(
        futures_lite::future::block_on(b.advance(40)).unwrap(),
        steered
    );
    assert_eq!(
        futures_lite::future::block_on(b.advance(20)).unwrap(),
        replanned
    );
    // Holding the same input again changes nothing; a press beyond what was
    // generated replaces nothing: it applies from the next frame played, and
    // while running the next batch is the plan in play steered (the page is
    // about to run out), the new plan after it.
    assert_eq!(
        a.set_input_at("right", "dribble", SHOWN + 15).unwrap(),
        None
    );
    let steered_before = a.stats().counters.steered_frames;
    assert_eq!(a.set_input_at("up", "dribble", 500).unwrap(), None);
    let next = futures_lite::future::block_on(a.advance(40)).unwrap();
    assert_eq!(next.len() as u64, a.splice_margin(), "steered frames first");
    assert!(a.stats().counters.steered_frames > steered_before);
}

#[test]
fn an_input_arriving_during_a_replan_stops_it_a_few_times_in_a_row_at_most() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let opts = golden::options();
    let session = || {
        let mut s = Session::new(&t, &m, &opts, &Device::flex(), "cpu").unwrap();
        s.set_input("up", "dribble").unwrap();
        // Replans every 15 frames: the next one is due 10 frames on.
        let frames = futures_lite::future::block_on(s.advance(50)).unwrap();
        (s, frames)
    };
    let (mut a, _) = session();
    let (mut plain, _) = session();
    let uninterrupted = futures_lite::future::block_on(plain.advance(40)).unwrap();
    // The worker raises the flag as an input arrives during the next advance:
    // its replan stops before a denoising step, and the advance returns the
    // frames it had, exactly those of the uninterrupted run, none planned since.
    let accepted = a.stats().counters.accepted;
    a.interrupt().request();
    let before_input = futures_lite::future::block_on(a.advance(40)).unwrap();
    assert_eq!(before_input.len(), 10, "the advance stopped at its replan");
    assert_eq!(before_input[..], uninterrupted[..10]);
    assert_eq!(a.stats().interrupted_plans, 1);
    assert_eq!(
        a.stats().counters.accepted,
        accepted,
        "no plan was accepted"
    );
    // The input is applied (which lowers the flag) and the next batch is the
    // plan in play steered. Inputs keep arriving during each replan after
    // that: they stop it up to MAX_INTERRUPTS_IN_A_ROW times, then one runs.
    let mut last = before_input[9].index;
    for (k, direction) in ["right", "up", "right"].into_iter().enumerate() {
        let shown = last - 3;
        assert!(a
            .set_input_at(direction, "dribble", shown)
            .unwrap()
            .is_some());
        assert!(!a.interrupt().is_requested());
        let steered = futures_lite::future::block_on(a.advance(40)).unwrap();
        assert_eq!(steered[0].index, shown + MESSAGE_FRAMES);
        last = steered[steered.len() - 1].index;
        a.interrupt().request();
        let stopped = k + 1 < MAX_INTERRUPTS_IN_A_ROW as usize;
        let next = futures_lite::future::block_on(a.advance(5)).unwrap();
        assert_eq!(next.is_empty(), stopped, "input {k}");
        let interrupted = if stopped { k + 2 } else { k + 1 };
        assert_eq!(a.stats().interrupted_plans, interrupted as u64);
        if !stopped {
            assert_eq!(a.stats().counters.accepted, accepted + 1, "one replan ran");
            return;
        }
    }
    unreachable!("a replan ran");
}

#[test]
fn switching_the_backend_mid_session_plays_on_from_the_frame_reached() {
    // What the worker does when the WebGPU device is lost: the models load
    // again onto the CPU and play continues. Switched onto the same CPU
    // device, the motion is exactly the unswitched one.
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let run = |switch: bool| {
        let mut s = Session::new(&t, &m, &golden::options(), &Device::flex(), "webgpu").unwrap();
        s.set_input("right", "dribble").unwrap();
        let mut frames = futures_lite::future::block_on(s.advance(40)).unwrap();
        if switch {
            s.switch_backend(&t, &m, &Device::flex(), "cpu").unwrap();
        }
        frames.extend(futures_lite::future::block_on(s.advance(40)).unwrap());
        (Golden::from_frames(&frames), s.stats())
    };
    let (plain, plain_stats) = run(false);
    let (switched, stats) = run(true);
    assert_eq!(plain_stats.backend, "webgpu");
    assert_eq!((stats.backend.as_str(), stats.backend_switches), ("cpu", 1));
    assert_eq!(stats.counters.rejected, 0, "no plan lost to the switch");
    assert!(
        plain.max_difference(&switched) < 1e-6,
        "the switched session plays the same frames: {} m apart",
        plain.max_difference(&switched)
    );
    // Bad bytes leave the session as it was.
    let mut s = Session::new(&t, &m, &golden::options(), &Device::flex(), "webgpu").unwrap();
    assert!(s
        .switch_backend(&t[..4096], &m, &Device::flex(), "cpu")
        .is_err());
    assert_eq!(s.stats().backend, "webgpu");
}

#[test]
fn foot_locking_can_be_switched_off_by_the_page() {
    let options: SessionOptions =
        serde_json::from_str(r#"{"footLock": false}"#).expect("camelCase options");
    assert!(!options.foot_lock);
    assert!(
        SessionOptions::default().foot_lock,
        "on unless the page says off"
    );
    let run = |options: &SessionOptions| -> Vec<FrameOut> {
        let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
        let mut s = Session::new(&t, &m, options, &Device::flex(), "cpu").unwrap();
        s.set_input("right", "dribble").unwrap();
        futures_lite::future::block_on(s.advance(60)).unwrap()
    };
    let (locked, free) = (run(&SessionOptions::default()), run(&options));
    // Same plans (the model sees its own motion either way): the pelvis agrees,
    // the feet do not.
    let pelvis = |f: &FrameOut| [f.joints[0], f.joints[1], f.joints[2]];
    assert!(locked
        .iter()
        .zip(&free)
        .all(|(a, b)| pelvis(a) == pelvis(b)));
    assert!(locked.iter().zip(&free).any(|(a, b)| a.joints != b.joints));
}

/// Random arrows and skills every 0.3–3.6 s for 80 s, each pressed while the
/// page shows a frame `queue` frames behind the generated ones (as in the
/// page, so each press splices): no frame moves the ball faster than a kick.
/// Before the model's ball was released at 1.6 m, this session's ball hopped
/// round the player at up to 114 m/s (26 frames over 45 m/s), the page's
/// "107 m/s after Space".
#[test]
fn a_long_random_session_never_moves_the_ball_faster_than_a_kick() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let directions = [
        "",
        "up",
        "up-right",
        "right",
        "down-right",
        "down",
        "down-left",
        "left",
        "up-left",
    ];
    let skills = [
        "dribble",
        "shoot",
        "trick",
        "stand",
        "celebrate",
        "move",
        "dribble",
        "dribble",
    ];
    let seed = 3;
    let opts = SessionOptions {
        seed,
        steps: Some(2),
        ..Default::default()
    };
    let mut s = Session::new(&t, &m, &opts, &Device::flex(), "cpu").unwrap();
    s.set_input("up", "dribble").unwrap();
    let mut rng = smg_core::rng::Rng::new(seed);
    let queue = 24;
    let (mut shown, mut generated, mut press_at) = (0u64, 0u64, 30u64);
    let mut skill = "dribble";
    let mut frames = std::collections::BTreeMap::new();
    while shown < 2400 {
        while generated < shown + queue {
            for f in futures_lite::future::block_on(s.advance(5)).unwrap() {
                generated = f.index + 1;
                frames.insert(f.index, f);
            }
        }
        shown += 1;
        if shown == press_at {
            let direction = directions[rng.below(directions.len())];
            if rng.below(3) == 0 {
                skill = skills[rng.below(skills.len())];
            }
            if let Some(first) = s.set_input_at(direction, skill, shown).unwrap() {
                generated = first;
            }
            press_at = shown + 10 + rng.below(100) as u64;
        }
    }
    let c = s.stats().counters;
    assert!(s.stats().splices > 20, "the presses splice");
    assert_eq!(
        c.ball_jumps, 0,
        "the ball was moved: {:?}",
        c.last_ball_jump
    );
    let speed = |f: &FrameOut| {
        let v = f.ball_velocity;
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    };
    let fastest = frames.values().map(speed).fold(0.0f32, f32::max);
    assert!(
        fastest <= smg_runtime::controller::BALL_JUMP_MPS,
        "fastest ball {fastest:.1} m/s"
    );
}

/// Letting go of the arrows at a sprint and pressing Shoot, as the page does
/// it: the frames after the message are spliced and the new plan starts a
/// replan's margin later. The dribbled ball runs up to 0.8 m ahead of the
/// root there; the shot's approach (`ShotOptions::approach_speed_mps`) walks
/// the player to it, so the shot leaves whatever the stride's phase at the
/// press (without it, 2 of these 5 presses struck nothing).
#[test]
fn a_shot_pressed_after_letting_go_of_the_arrows_at_a_sprint_leaves() {
    let (t, m) = (weights("tgm.safetensors"), weights("mdm.safetensors"));
    let opts = SessionOptions {
        seed: 4,
        steps: Some(2),
        ..Default::default()
    };
    let mut missed = Vec::new();
    for shown in [84u64, 88, 92, 96, 100] {
        let mut s = Session::new(&t, &m, &opts, &Device::flex(), "cpu").unwrap();
        s.set_input("up", "dribble").unwrap();
        futures_lite::future::block_on(s.advance(shown as usize + 30)).unwrap();
        let first = shown + MESSAGE_FRAMES;
        s.set_input_from("", "shoot", first, first + 12).unwrap();
        let mut played = 0;
        while played < 150 && s.stats().counters.shots == 0 {
            played += futures_lite::future::block_on(s.advance(10)).unwrap().len();
        }
        if s.stats().counters.shots == 0 {
            missed.push(shown);
        }
    }
    assert!(
        missed.is_empty(),
        "no shot within 5 s of a press at frames {missed:?}"
    );
}
