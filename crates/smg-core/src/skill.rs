//! Skill and trick labels.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The six soccer skills of the paper, in the index order the models use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
pub enum Skill {
    /// Running with the ball under close or speed control.
    Dribble = 0,
    /// One of the five named tricks ([`Trick`]).
    Trick = 1,
    /// Approach, plant, strike; the ball leaves at 20–35 m/s.
    Shoot = 2,
    /// Idle with the ball at the feet.
    Stand = 3,
    /// Celebrations (arms raised, fist pump, jump, airplane run).
    Celebrate = 4,
    /// Off-the-ball movement: running without the ball.
    Move = 5,
}

impl Skill {
    /// Number of skills.
    pub const COUNT: usize = 6;
    /// All skills in index order.
    pub const ALL: [Skill; 6] = [
        Skill::Dribble,
        Skill::Trick,
        Skill::Shoot,
        Skill::Stand,
        Skill::Celebrate,
        Skill::Move,
    ];

    /// Index used by the models (0..6).
    pub fn index(self) -> usize {
        self as usize
    }

    /// Skill from its index.
    pub fn from_index(i: usize) -> Option<Skill> {
        Skill::ALL.get(i).copied()
    }

    /// Lower-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Skill::Dribble => "dribble",
            Skill::Trick => "trick",
            Skill::Shoot => "shoot",
            Skill::Stand => "stand",
            Skill::Celebrate => "celebrate",
            Skill::Move => "move",
        }
    }

    /// Whether the ball is part of this skill's motion (all but off-the-ball movement).
    pub fn has_ball(self) -> bool {
        self != Skill::Move
    }

    /// Maps a Soccer-X `motion_label` to a skill. Soccer-X has eight labels;
    /// the demo uses six: `fancy` is a trick, `beat` (taking on a defender) is a
    /// dribble and `stop` (stopping the ball) is a stand.
    pub fn from_soccer_x_label(label: &str) -> Option<Skill> {
        match label.trim().to_ascii_lowercase().as_str() {
            "dribble" | "beat" => Some(Skill::Dribble),
            "fancy" | "trick" => Some(Skill::Trick),
            "shoot" => Some(Skill::Shoot),
            "stand" | "stop" => Some(Skill::Stand),
            "celebrate" => Some(Skill::Celebrate),
            "move" => Some(Skill::Move),
            _ => None,
        }
    }
}

impl fmt::Display for Skill {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error for an unknown skill or trick name.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("unknown {kind} name {name:?} (expected one of: {expected})")]
pub struct UnknownLabel {
    /// "skill" or "trick".
    pub kind: &'static str,
    /// The name that was given.
    pub name: String,
    /// The accepted names.
    pub expected: String,
}

impl FromStr for Skill {
    type Err = UnknownLabel;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Skill::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| UnknownLabel {
                kind: "skill",
                name: s.to_string(),
                expected: Skill::ALL
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

/// The five named tricks of the trick skill.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
pub enum Trick {
    /// The foot circles over the ball without touching it, then the other foot takes it away.
    StepOver = 0,
    /// The sole pulls the ball back and the body turns 180°.
    DragBack = 1,
    /// A fake kick, then an inside-foot cut behind the standing leg.
    Cruyff = 2,
    /// Outside touch, then inside touch in quick succession.
    Elastico = 3,
    /// A 360° spin dragging the ball with one sole, then the other.
    Roulette = 4,
}

impl Trick {
    /// Number of tricks.
    pub const COUNT: usize = 5;
    /// All tricks in index order.
    pub const ALL: [Trick; 5] = [
        Trick::StepOver,
        Trick::DragBack,
        Trick::Cruyff,
        Trick::Elastico,
        Trick::Roulette,
    ];

    /// Index (0..5).
    pub fn index(self) -> usize {
        self as usize
    }

    /// Trick from its index.
    pub fn from_index(i: usize) -> Option<Trick> {
        Trick::ALL.get(i).copied()
    }

    /// Lower-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Trick::StepOver => "step_over",
            Trick::DragBack => "drag_back",
            Trick::Cruyff => "cruyff",
            Trick::Elastico => "elastico",
            Trick::Roulette => "roulette",
        }
    }
}

impl fmt::Display for Trick {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Trick {
    type Err = UnknownLabel;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Trick::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| UnknownLabel {
                kind: "trick",
                name: s.to_string(),
                expected: Trick::ALL
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Skill::ALL {
            assert_eq!(s.name().parse::<Skill>().unwrap(), s);
            assert_eq!(Skill::from_index(s.index()), Some(s));
        }
        for t in Trick::ALL {
            assert_eq!(t.name().parse::<Trick>().unwrap(), t);
            assert_eq!(Trick::from_index(t.index()), Some(t));
        }
        assert!("juggle".parse::<Skill>().is_err());
    }

    #[test]
    fn soccer_x_labels_map() {
        assert_eq!(Skill::from_soccer_x_label("fancy"), Some(Skill::Trick));
        assert_eq!(Skill::from_soccer_x_label("Beat"), Some(Skill::Dribble));
        assert_eq!(Skill::from_soccer_x_label("dance"), None);
    }
}
