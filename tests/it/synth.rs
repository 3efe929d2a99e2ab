//! The synthesis models, one module each, and the patch files that drive them.

mod bird;
mod blast;
mod combustion;
mod friction;
mod mass_spring;
mod modal;
mod patch;
mod settings;
mod stochastic;
mod string;
mod wind;
