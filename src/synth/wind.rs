//! Wind: filtered noise with gusts and a speed parameter; a whoosh driven by an object's speed.

use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};

/// Settings of the wind model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        Vec::new()
    }

    fn render(&self, _ctx: &SynthContext, _rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        Err(Problem::new("", "the wind model is not built yet"))
    }
}
