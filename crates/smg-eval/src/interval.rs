//! How far a score measured on a few held-out clips can be trusted:
//! bootstrap intervals over clips, for one row and for the difference of two
//! rows on the same clips.
//!
//! A row's skill accuracy counts windows, but the windows of one clip (its
//! three windows × its seeds) rise and fall together, so the clip is the
//! unit that is resampled. With 24 clips the 90 % interval of a 50 % score
//! spans about ± 15 points: two weight files 4 points apart on one judge are
//! not told apart by it. Two weight files replayed on the same clips and
//! seeds are compared clip by clip ([`paired_difference`]), which cancels
//! what the clips themselves contribute.

use smg_core::Rng;

/// Resamples of every interval.
pub const RESAMPLES: usize = 2000;

/// The seed of every interval: the same numbers give the same interval.
const SEED: u64 = 0x5EED_C1A5;

/// The central `level` interval (e.g. 0.9) of `statistic` over `n` clips
/// drawn with replacement (`statistic` is given the drawn clip indices and
/// may decline a draw with `None`); `None` when no draw gave a value.
pub fn bootstrap(
    n: usize,
    level: f32,
    statistic: impl Fn(&[usize]) -> Option<f32>,
) -> Option<(f32, f32)> {
    if n == 0 {
        return None;
    }
    let mut rng = Rng::new(SEED);
    let mut drawn = vec![0usize; n];
    let mut values = Vec::with_capacity(RESAMPLES);
    for _ in 0..RESAMPLES {
        for d in drawn.iter_mut() {
            *d = rng.below(n);
        }
        if let Some(v) = statistic(&drawn).filter(|v| v.is_finite()) {
            values.push(v);
        }
    }
    if values.is_empty() {
        return None;
    }
    values.sort_by(f32::total_cmp);
    let tail = (1.0 - level.clamp(0.0, 1.0)) / 2.0;
    let last = values.len() - 1;
    let at = |q: f32| values[((q * last as f32).round() as usize).min(last)];
    Some((at(tail), at(1.0 - tail)))
}

/// `Σ hits / Σ windows` over the clips `at`, from one `(hits, windows)`
/// pair per clip; `None` with no windows.
fn ratio(per_clip: &[(u32, u32)], at: impl Iterator<Item = usize>) -> Option<f32> {
    let (hits, windows) = at.fold((0u32, 0u32), |(h, w), k| {
        (h + per_clip[k].0, w + per_clip[k].1)
    });
    (windows > 0).then(|| hits as f32 / windows as f32)
}

/// The central `level` interval of a share of windows (`Σ hits / Σ windows`)
/// over clips drawn with replacement, one `(hits, windows)` pair per clip;
/// `None` with no windows at all.
pub fn bootstrap_ratio(per_clip: &[(u32, u32)], level: f32) -> Option<(f32, f32)> {
    ratio(per_clip, 0..per_clip.len())?;
    bootstrap(per_clip.len(), level, |drawn| {
        ratio(per_clip, drawn.iter().copied())
    })
}

/// A difference of two rows on the same clips, with its interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Difference {
    /// The first row's value minus the second's.
    pub value: f32,
    /// The central interval of the difference over clips drawn with replacement.
    pub interval: (f32, f32),
}

impl Difference {
    /// Whether the interval leaves out zero (the clips tell the rows apart).
    pub fn is_clear(&self) -> bool {
        self.interval.0 > 0.0 || self.interval.1 < 0.0
    }
}

/// The difference of two rows' per-clip means, clip by clip (the clips where
/// both have a value), with its `level` interval; `None` with no such clip.
pub fn paired_difference(a: &[Option<f32>], b: &[Option<f32>], level: f32) -> Option<Difference> {
    let d: Vec<f32> = a
        .iter()
        .zip(b)
        .filter_map(|(x, y)| Some((*x)? - (*y)?))
        .filter(|v| v.is_finite())
        .collect();
    if d.is_empty() {
        return None;
    }
    let mean = |at: &mut dyn Iterator<Item = f32>| {
        let (s, n) = at.fold((0.0f32, 0usize), |(s, n), v| (s + v, n + 1));
        s / n.max(1) as f32
    };
    let value = mean(&mut d.iter().copied());
    let interval = bootstrap(d.len(), level, |drawn| {
        Some(mean(&mut drawn.iter().map(|&k| d[k])))
    })?;
    Some(Difference { value, interval })
}

/// The difference of two rows' shares of windows on the same clips (one
/// `(hits, windows)` pair per clip in each, in the same clip order), with its
/// `level` interval; `None` when either has no windows.
pub fn paired_ratio_difference(
    a: &[(u32, u32)],
    b: &[(u32, u32)],
    level: f32,
) -> Option<Difference> {
    let n = a.len().min(b.len());
    let value = ratio(a, 0..n)? - ratio(b, 0..n)?;
    let interval = bootstrap(n, level, |drawn| {
        Some(ratio(a, drawn.iter().copied())? - ratio(b, drawn.iter().copied())?)
    })?;
    Some(Difference { value, interval })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_that_all_score_the_same_give_a_point() {
        let (lo, hi) = bootstrap_ratio(&[(3, 6); 12], 0.9).expect("windows");
        assert_eq!((lo, hi), (0.5, 0.5));
    }

    #[test]
    fn the_interval_holds_the_score_and_narrows_with_more_clips() {
        // Half the clips right in every window, half wrong in every window.
        let few: Vec<(u32, u32)> = (0..12).map(|k| (6 * (k % 2), 6)).collect();
        let many: Vec<(u32, u32)> = (0..120).map(|k| (6 * (k % 2), 6)).collect();
        let (lo, hi) = bootstrap_ratio(&few, 0.9).expect("windows");
        assert!(lo < 0.5 && hi > 0.5, "{lo}..{hi}");
        assert!(
            hi - lo > 0.3,
            "12 such clips leave a wide interval: {lo}..{hi}"
        );
        let (lo_many, hi_many) = bootstrap_ratio(&many, 0.9).expect("windows");
        assert!(lo_many < 0.5 && hi_many > 0.5);
        assert!(hi_many - lo_many < (hi - lo) / 2.0, "{lo_many}..{hi_many}");
    }

    #[test]
    fn no_windows_give_no_interval_and_the_same_counts_the_same_interval() {
        assert_eq!(bootstrap_ratio(&[], 0.9), None);
        assert_eq!(bootstrap_ratio(&[(0, 0), (0, 0)], 0.9), None);
        let counts = [(1, 6), (5, 6), (2, 6), (6, 6)];
        assert_eq!(bootstrap_ratio(&counts, 0.9), bootstrap_ratio(&counts, 0.9));
    }

    #[test]
    fn pairing_tells_apart_a_small_steady_gain_that_the_clips_hide() {
        // Clips from easy to hard; the second row is 0.05 worse on each.
        let a: Vec<Option<f32>> = (0..24).map(|k| Some(k as f32 * 0.1)).collect();
        let b: Vec<Option<f32>> = a.iter().map(|v| v.map(|v| v + 0.05)).collect();
        let d = paired_difference(&a, &b, 0.9).expect("pairs");
        assert!((d.value + 0.05).abs() < 1e-5, "{d:?}");
        assert!(d.is_clear() && d.interval.1 < 0.0, "{d:?}");
        // Unpaired, the rows' own intervals overlap almost entirely.
        let spread = |v: &[Option<f32>]| {
            bootstrap(v.len(), 0.9, |drawn| {
                Some(drawn.iter().filter_map(|&k| v[k]).sum::<f32>() / drawn.len() as f32)
            })
        };
        let (alo, ahi) = spread(&a).expect("a");
        let (blo, bhi) = spread(&b).expect("b");
        assert!(alo < bhi && blo < ahi);
    }

    #[test]
    fn a_difference_of_noise_is_not_clear_and_missing_clips_are_skipped() {
        let a: Vec<Option<f32>> = (0..24).map(|k| Some(((k * 7) % 5) as f32)).collect();
        let b: Vec<Option<f32>> = (0..24).map(|k| Some(((k * 3) % 5) as f32)).collect();
        let d = paired_difference(&a, &b, 0.9).expect("pairs");
        assert!(!d.is_clear(), "{d:?}");
        let only_one = [Some(1.0), None, Some(3.0)];
        let other = [Some(0.5), Some(9.0), None];
        let d = paired_difference(&only_one, &other, 0.9).expect("one pair");
        assert_eq!(d.value, 0.5);
        assert_eq!(paired_difference(&[None], &[Some(1.0)], 0.9), None);
    }

    #[test]
    fn a_ratio_difference_is_paired_by_clip() {
        let a = [(3, 6), (6, 6), (0, 6), (6, 6)];
        let b = [(2, 6), (5, 6), (0, 6), (5, 6)];
        let d = paired_ratio_difference(&a, &b, 0.9).expect("windows");
        assert!((d.value - 3.0 / 24.0).abs() < 1e-6, "{d:?}");
        assert!(d.interval.0 >= 0.0, "no draw makes b better: {d:?}");
        assert_eq!(paired_ratio_difference(&[(0, 0)], &[(1, 2)], 0.9), None);
    }
}
