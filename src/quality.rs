//! The quality tiers a user chooses from (`--quality`), product-wide: each
//! component (interpolation, every synth model, later codecs and effects) maps a
//! tier to its own accuracy knobs, and the accuracy report measures each.

use serde::{Deserialize, Serialize};

use crate::interp::Interpolation;

/// The three quality tiers users choose from (`--quality`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Quality {
    /// Linear interpolation: for previews and low-end platforms.
    Draft,
    /// Cubic Hermite: the default for games.
    #[default]
    Game,
    /// Band-limited windowed sinc: offline renders and reference comparisons.
    Reference,
}

impl Quality {
    /// The interpolation tier this quality uses.
    pub fn interpolation(self) -> Interpolation {
        match self {
            Quality::Draft => Interpolation::Linear,
            Quality::Game => Interpolation::Cubic,
            Quality::Reference => Interpolation::Sinc,
        }
    }
}
