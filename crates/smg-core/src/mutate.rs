//! Seeded mutations of good inputs, for the hostile-file tests of every
//! loader (importer, dataset, weights, scripts): truncations, bit flips,
//! overwritten spans, inserted junk, large length-like values and random
//! bytes. Deterministic in the generator's state, so a failing case replays.

use crate::Rng;

/// One seeded mutation of `good`; with `head` set, edits land in its first
/// `head` bytes (where headers and lengths live) half of the time.
pub fn mutate(good: &[u8], rng: &mut Rng, head: Option<usize>) -> Vec<u8> {
    let mut b = good.to_vec();
    let span = match head {
        Some(h) if rng.chance(0.5) => h.min(b.len()).max(1),
        _ => b.len().max(1),
    };
    match rng.below(6) {
        0 => b.truncate(rng.below(good.len().max(1))),
        1 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(span);
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.below(8);
                }
            }
        }
        2 => {
            let start = rng.below(span);
            let len = 1 + rng.below(64);
            for x in b.iter_mut().skip(start).take(len) {
                *x = rng.next_u32() as u8;
            }
        }
        3 => {
            let at = rng.below(span).min(b.len());
            let junk: Vec<u8> = (0..1 + rng.below(256))
                .map(|_| rng.next_u32() as u8)
                .collect();
            b.splice(at..at, junk);
        }
        4 => {
            let i = rng.below(span);
            let v = [u32::MAX, 0x7FFF_FFFF, 1 << 30, 0][rng.below(4)];
            if i + 4 <= b.len() {
                b[i..i + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        _ => b = (0..rng.below(4096)).map(|_| rng.next_u32() as u8).collect(),
    }
    b
}

/// What a loader did with a run of mutated inputs ([`fuzz`]).
#[derive(Clone, Debug, Default)]
pub struct FuzzReport {
    /// Inputs tried.
    pub cases: u64,
    /// Inputs the loader accepted (a mutation can leave a valid file).
    pub accepted: u64,
    /// Inputs it refused with an error.
    pub refused: u64,
    /// Cases (seeds) that panicked.
    pub panics: Vec<u64>,
    /// The first panics' messages (case, message).
    pub panic_messages: Vec<(u64, String)>,
    /// Refusals whose message does not name the file (case, message).
    pub unnamed: Vec<(u64, String)>,
    /// Distinct refusal messages (numbers and hex digests folded) and how often each came.
    pub errors: std::collections::BTreeMap<String, u64>,
    /// The largest input tried, bytes.
    pub max_input_bytes: usize,
    /// The largest peak allocation of one case, bytes (0 without a probe).
    pub max_peak_bytes: usize,
}

impl FuzzReport {
    /// One line: cases, accepted, refused, distinct errors.
    pub fn summary(&self) -> String {
        format!(
            "{} cases, {} accepted, {} refused, {} distinct errors",
            self.cases,
            self.accepted,
            self.refused,
            self.errors.len()
        )
    }

    /// What went wrong, if anything: panics (with their messages) or
    /// refusals that do not name the file.
    pub fn failure(&self) -> Option<String> {
        if !self.panics.is_empty() {
            return Some(format!(
                "cases {:?} panicked: {:?}",
                &self.panics[..self.panics.len().min(5)],
                self.panic_messages
            ));
        }
        if !self.unnamed.is_empty() {
            return Some(format!(
                "refusals that do not name the file: {:?}",
                self.unnamed
            ));
        }
        None
    }
}

/// Measures the memory one case allocates (the CLI's counting allocator);
/// `start` resets the peak, `peak` reads it.
pub trait AllocProbe {
    /// Resets the peak to what is allocated now.
    fn start(&self);
    /// Bytes allocated at the peak since `start`, beyond what was allocated then.
    fn peak(&self) -> usize;
}

/// No allocation measurement (tests).
pub struct NoProbe;

impl AllocProbe for NoProbe {
    fn start(&self) {}
    fn peak(&self) -> usize {
        0
    }
}

/// A refusal message with its numbers and digests folded, so that one kind
/// of error counts once however many offsets and hashes it mentions.
pub fn error_kind(message: &str) -> String {
    let mut out = String::new();
    let mut run = String::new();
    let flush = |run: &mut String, out: &mut String| {
        if run.is_empty() {
            return;
        }
        let all_digits = run.chars().all(|c| c.is_ascii_digit());
        out.push_str(if all_digits && run.len() < 8 {
            "#"
        } else {
            "<hex>"
        });
        run.clear();
    };
    for c in message.chars() {
        if c.is_ascii_hexdigit() {
            run.push(c);
            continue;
        }
        if run.len() >= 8 || run.chars().all(|c| c.is_ascii_digit()) {
            flush(&mut run, &mut out);
        } else {
            out.push_str(&run);
            run.clear();
        }
        out.push(c);
    }
    if run.len() >= 8 || run.chars().all(|c| c.is_ascii_digit()) {
        flush(&mut run, &mut out);
    } else {
        out.push_str(&run);
    }
    out.chars().take(140).collect()
}

/// Feeds the seeded mutations `cases` of `good` (see [`mutate`]; `head` as
/// there) to `load`, catching panics. A refusal must mention `file` (when
/// given) to count as named. Deterministic in `seed`: case `c` is always
/// the mutation of `Rng::derive(seed, c)`, so a failing case replays alone.
pub fn fuzz(
    good: &[u8],
    cases: std::ops::Range<u64>,
    seed: u64,
    head: Option<usize>,
    file: Option<&str>,
    probe: &dyn AllocProbe,
    load: impl Fn(&[u8]) -> Result<(), String>,
) -> FuzzReport {
    use std::panic::{catch_unwind, AssertUnwindSafe};
    let mut r = FuzzReport {
        cases: cases.end.saturating_sub(cases.start),
        ..FuzzReport::default()
    };
    for case in cases {
        let input = mutate(good, &mut Rng::derive(seed, case), head);
        r.max_input_bytes = r.max_input_bytes.max(input.len());
        probe.start();
        let outcome = catch_unwind(AssertUnwindSafe(|| load(&input)));
        r.max_peak_bytes = r.max_peak_bytes.max(probe.peak());
        match outcome {
            Ok(Ok(())) => r.accepted += 1,
            Ok(Err(message)) => {
                r.refused += 1;
                if file.is_some_and(|f| !message.contains(f)) && r.unnamed.len() < 20 {
                    r.unnamed.push((case, message.clone()));
                }
                *r.errors.entry(error_kind(&message)).or_default() += 1;
            }
            Err(payload) => {
                r.panics.push(case);
                if r.panic_messages.len() < 5 {
                    let message = payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "(a panic without a message)".into());
                    r.panic_messages.push((case, message));
                }
            }
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_repeatable_and_vary() {
        let good: Vec<u8> = (0..200u8).collect();
        let a = mutate(&good, &mut Rng::derive(1, 2), Some(16));
        let b = mutate(&good, &mut Rng::derive(1, 2), Some(16));
        assert_eq!(a, b);
        let differing = (0..50)
            .filter(|s| mutate(&good, &mut Rng::derive(3, *s), None) != good)
            .count();
        assert!(
            differing > 40,
            "{differing} of 50 mutations changed the input"
        );
    }

    #[test]
    fn error_kinds_fold_numbers_and_digests() {
        assert_eq!(
            error_kind("offset 1234 past the end (5678 bytes)"),
            "offset # past the end (# bytes)"
        );
        assert_eq!(
            error_kind("sha cc62e90450db00933bb3 is not deadbeef00"),
            "sha <hex> is not <hex>"
        );
        assert_eq!(error_kind("a bad header"), "a bad header");
    }

    #[test]
    fn fuzz_counts_refusals_panics_and_unnamed_errors() {
        let good: Vec<u8> = (0..64u8).collect();
        let r = fuzz(&good, 0..200, 7, None, Some("f.bin"), &NoProbe, |b| {
            if b.len() < 10 {
                panic!("too short");
            }
            match b.len() % 3 {
                0 => Ok(()),
                1 => Err(format!("f.bin: {} bytes", b.len())),
                _ => Err("no name".into()),
            }
        });
        assert_eq!(r.cases, 200);
        assert_eq!(r.accepted + r.refused + r.panics.len() as u64, 200, "{r:?}");
        assert!(!r.panics.is_empty() && !r.unnamed.is_empty());
        assert_eq!(r.panic_messages[0].1, "too short");
        assert!(r.errors.contains_key("f.bin: # bytes"));
    }
}
