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
}
