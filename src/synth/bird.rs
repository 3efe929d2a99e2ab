//! Bird-like chirps: a syrinx (a membrane driven by airflow) whose tension sweeps.

use serde::{Deserialize, Serialize};

use super::{Field, Model, Problem, SynthContext, SynthRng, Take};

/// Settings of the bird model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {}

impl Model for Settings {
    fn fields(&self) -> Vec<Field> {
        Vec::new()
    }

    fn render(&self, _ctx: &SynthContext, _rng: &mut SynthRng) -> Result<Vec<Take>, Problem> {
        Err(Problem::new("", "the bird model is not built yet"))
    }
}
