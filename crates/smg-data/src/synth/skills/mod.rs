//! Skill builders: each turns a random control program into a clip plan.

pub mod celebrate;
pub mod common;
pub mod dribble;
pub mod movement;
pub mod shoot;
pub mod stand;
pub mod trick;
