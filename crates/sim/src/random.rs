//! The random numbers of the simulations and studies: stream i of a seed (ChaCha8, 2⁶⁴
//! independent streams per seed), so a draw depends on (seed, stream) only — never on the
//! order or the thread that asks. The camera's pixel noise is stream 0 of the scenario's
//! seed; run j of a sweep draws its random axes from stream j of the sweep's seed; the
//! tuning study's arm i is stream i of its seed. (The image pipeline's sensor noise is the
//! other generator, by design: a counter-based hash of (seed, frame, pixel) in `vision`,
//! so that any region of a frame has the bits of the full frame.)

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Stream `i` of `seed`.
///
/// ```
/// use rand::Rng;
/// let (mut a, mut b) = (sim::stream(7, 3), sim::stream(7, 3));
/// assert_eq!(a.random::<u64>(), b.random::<u64>());
/// assert_ne!(sim::stream(7, 3).random::<u64>(), sim::stream(7, 4).random::<u64>());
/// ```
pub fn stream(seed: u64, i: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i);
    rng
}
