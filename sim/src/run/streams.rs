//! Independent random streams: recording, evaluation, selection and the start
//! spread each draw from their own ChaCha generator, so no two share draws.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Independent random streams, so recording and evaluation never share draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    Record = 1,
    Evaluate = 2,
    Select = 3,
    /// The extra start spread of a diagnostic run ([`spread_starts`](crate::run::spread::spread_starts)).
    Spread = 4,
    /// The choices of an injected fault (the lost study): drawn apart from the trial's
    /// stream, so that a run with a fault and its clean twin are the same up to it.
    Inject = 5,
}

/// The generator for item `index` of `stream` under `seed`; distinct
/// (seed, stream, index) triples give independent ChaCha streams.
pub fn stream_rng(seed: u64, stream: Stream, index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&(stream as u64).to_le_bytes());
    key[16..24].copy_from_slice(&index.to_le_bytes());
    ChaCha8Rng::from_seed(key)
}
