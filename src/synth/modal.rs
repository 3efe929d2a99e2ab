//! Modal impacts: a body as a set of exact two-pole resonators (material presets for
//! wood, metal, glass, stone and plastic), struck at a position with a force pulse or a
//! nonlinear Hunt–Crossley contact.

use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};

/// Settings of the modal model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        Vec::new()
    }

    fn render(&self, _ctx: &SynthContext, _rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        Err(Problem::new("", "the modal model is not built yet"))
    }
}
