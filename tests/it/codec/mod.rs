//! The export codecs: round trips, agreement with independent decoders (committed
//! fixtures from `tools/scripts/codec_fixtures.sh`), quality margins, loops, hostile
//! input.

mod agreement;
mod decoder;
mod hostile;
mod loops;
mod quality;
mod refusals;
mod roundtrip;
