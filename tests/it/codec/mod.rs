//! The export codecs: round trips, agreement with independent decoders (committed
//! fixtures from `tools/scripts/codec_fixtures.sh`), quality margins, loops, hostile
//! input.

mod agreement;
mod decoder;
mod dsp_design;
mod hostile;
mod loops;
mod quality;
mod refusals;
mod roundtrip;
mod spu_flags;
