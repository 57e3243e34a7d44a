//! Timed input scripts for headless rollouts:
//!
//! ```json
//! { "events": [
//!     { "t": 0.0, "skill": "dribble", "direction": "right" },
//!     { "t": 3.0, "direction": "up-right" },
//!     { "t": 5.0, "skill": "shoot" },
//!     { "t": 6.0, "skill": "stand", "direction": null } ] }
//! ```
//!
//! Each event changes what it names from time `t` (seconds) on; a field
//! left out keeps its value, `"direction": null` releases the arrows.

use crate::input::{ControlInput, Direction8};
use serde::{Deserialize, Serialize};
use smg_core::Skill;

/// One scripted change of input.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScriptEvent {
    /// Time, seconds.
    pub t: f32,
    /// New skill, if it changes.
    #[serde(
        default,
        deserialize_with = "skill_name",
        skip_serializing_if = "Option::is_none"
    )]
    pub skill: Option<Skill>,
    /// New direction: absent keeps it, `null` releases the arrows.
    #[serde(
        default,
        deserialize_with = "present",
        skip_serializing_if = "Option::is_none"
    )]
    pub direction: Option<Option<Direction8>>,
}

fn skill_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Skill>, D::Error> {
    let name = String::deserialize(d)?;
    name.parse::<Skill>()
        .map(Some)
        .map_err(|_| serde::de::Error::custom(format!("unknown skill {name:?}")))
}

fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Option<Direction8>>, D::Error> {
    Option::<Direction8>::deserialize(d).map(Some)
}

/// A timed input script.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InputScript {
    /// Events in time order.
    pub events: Vec<ScriptEvent>,
}

/// A script that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    /// Bad JSON, an unknown skill or direction name.
    #[error("input script: {0} (skills: dribble, trick, shoot, stand, celebrate, move; directions: up, up-right, right, down-right, down, down-left, left, up-left or null)")]
    Json(#[from] serde_json::Error),
    /// Times that go backwards or are not finite.
    #[error("input script: event {0} has a time that is negative, not finite or earlier than the one before")]
    Time(usize),
}

impl InputScript {
    /// Parses and checks a script.
    pub fn from_json(text: &str) -> Result<Self, ScriptError> {
        let s: InputScript = serde_json::from_str(text)?;
        let mut prev = 0.0f32;
        for (i, e) in s.events.iter().enumerate() {
            if !e.t.is_finite() || e.t < prev {
                return Err(ScriptError::Time(i));
            }
            prev = e.t;
        }
        Ok(s)
    }

    /// The input in force at time `t`.
    pub fn input_at(&self, t: f32) -> ControlInput {
        let mut input = ControlInput::default();
        for e in self.events.iter().take_while(|e| e.t <= t) {
            if let Some(s) = e.skill {
                input.skill = s;
            }
            if let Some(d) = e.direction {
                input.direction = d;
            }
        }
        input
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_apply_in_time_order_and_null_releases() {
        let s = InputScript::from_json(r#"{"events":[{"t":0,"skill":"dribble","direction":"right"},{"t":2,"direction":null},{"t":3,"skill":"shoot"}]}"#).unwrap();
        assert_eq!(
            s.input_at(1.0),
            ControlInput {
                direction: Some(Direction8::Right),
                skill: Skill::Dribble
            }
        );
        assert_eq!(
            s.input_at(2.5),
            ControlInput {
                direction: None,
                skill: Skill::Dribble
            }
        );
        assert_eq!(s.input_at(3.5).skill, Skill::Shoot);
    }

    #[test]
    fn bad_scripts_say_what_is_wrong() {
        let e = InputScript::from_json(r#"{"events":[{"t":0,"skill":"juggle"}]}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("juggle") || e.contains("unknown variant"), "{e}");
        assert!(matches!(
            InputScript::from_json(r#"{"events":[{"t":2},{"t":1}]}"#),
            Err(ScriptError::Time(1))
        ));
    }
}
