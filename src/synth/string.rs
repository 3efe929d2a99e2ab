//! Plucked and struck strings (Karplus–Strong family) with fractional-delay tuning that
//! accounts for every filter's phase delay.

use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};

/// Settings of the string model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        Vec::new()
    }

    fn render(&self, _ctx: &SynthContext, _rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        Err(Problem::new("", "the string model is not built yet"))
    }
}
