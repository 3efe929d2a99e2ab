//! The behaviour algorithms, rendered through `Program` and `Instance`.

mod burst;
mod crossfader;
mod crossfader_bands;
mod cycle;
mod flow;
mod moving;
mod particles;
