//! Which denoising steps are guided: the paper's "Start M" (the first M
//! steps, noisiest first) and "End N" (the last N steps).

use serde::{Deserialize, Serialize};

/// A guidance schedule: the first `start` and the last `end` denoising steps are guided.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GuidanceSchedule {
    /// Guided steps at the start (noisiest).
    pub start: usize,
    /// Guided steps at the end (cleanest).
    pub end: usize,
}

impl GuidanceSchedule {
    /// No guidance.
    pub const NONE: GuidanceSchedule = GuidanceSchedule { start: 0, end: 0 };
    /// The paper's default: the last two steps.
    pub const END2: GuidanceSchedule = GuidanceSchedule { start: 0, end: 2 };

    /// Whether step `k` (0 = noisiest) of `steps` is guided.
    pub fn guided(&self, k: usize, steps: usize) -> bool {
        k < self.start || k + self.end >= steps
    }
}

impl std::fmt::Display for GuidanceSchedule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.start, self.end) {
            (0, 0) => write!(f, "none"),
            (s, 0) => write!(f, "start{s}"),
            (0, e) => write!(f, "end{e}"),
            (s, e) => write!(f, "start{s}+end{e}"),
        }
    }
}

impl std::str::FromStr for GuidanceSchedule {
    type Err = String;
    /// Parses `none`, `endN`, `startM` or `startM+endN` (case-insensitive, spaces ignored).
    fn from_str(s: &str) -> Result<Self, String> {
        let norm = s.to_lowercase().replace(char::is_whitespace, "");
        if norm == "none" || norm.is_empty() {
            return Ok(GuidanceSchedule::NONE);
        }
        let mut out = GuidanceSchedule::NONE;
        for part in norm.split('+') {
            let (field, digits) = if let Some(d) = part.strip_prefix("start") {
                (&mut out.start, d)
            } else if let Some(d) = part.strip_prefix("end") {
                (&mut out.end, d)
            } else {
                return Err(format!(
                    "guidance schedule {s:?}: expected none, endN, startM or startM+endN"
                ));
            };
            *field = digits
                .parse()
                .map_err(|_| format!("guidance schedule {s:?}: {digits:?} is not a step count"))?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_parse_and_select_steps() {
        let s: GuidanceSchedule = "Start 1 + End 1".parse().unwrap();
        assert_eq!(s, GuidanceSchedule { start: 1, end: 1 });
        let guided: Vec<usize> = (0..8).filter(|k| s.guided(*k, 8)).collect();
        assert_eq!(guided, vec![0, 7]);
        assert_eq!("end2".parse(), Ok(GuidanceSchedule::END2));
        let end2 = GuidanceSchedule::END2;
        assert!(end2.guided(6, 8) && end2.guided(7, 8) && !end2.guided(5, 8));
        assert_eq!("none".parse(), Ok(GuidanceSchedule::NONE));
        assert!("middle3".parse::<GuidanceSchedule>().is_err());
        assert_eq!(GuidanceSchedule { start: 2, end: 0 }.to_string(), "start2");
    }
}
