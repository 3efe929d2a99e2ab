//! A gunshot: a combustion blast through a barrel, the mechanism's click and a tail.

use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};

/// Settings of the blast model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        Vec::new()
    }

    fn render(&self, _ctx: &SynthContext, _rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        Err(Problem::new("", "the blast model is not built yet"))
    }
}
