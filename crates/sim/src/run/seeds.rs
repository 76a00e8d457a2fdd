//! Every random stream of a run, derived from one seed.
//!
//! A run has one seed (the scenario's `seed`, `slung run --seed`, or a batch replicate's). Each
//! source of randomness draws from its own stream, `derive(seed, stream)`, so adding noise to
//! one (a noisier sensor) never shifts the draws of another (the gusts). A batch gives
//! replicate r of its spec seed s the run seed `derive(s, r)`, and grows replicate r's forest
//! from `derive(run seed, FOREST)`: every grid point flies the same forests, noise and gusts
//! (common random numbers).

/// One random stream of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Sensor noise and latency draws (the run seed itself, for compatibility with logs made
    /// before the streams had names).
    Sensor,
    /// Wind gusts.
    Gusts,
    /// LIDAR range noise.
    Lidar,
    /// A batch replicate's forest.
    Forest,
    /// A batch replicate's random parameter draws (the run seed itself).
    Draws,
}

impl Stream {
    /// Index of the stream in [`derive`]; fixed forever, since changing one changes every
    /// logged run that uses it.
    const fn index(self) -> Option<usize> {
        match self {
            Self::Sensor | Self::Draws => None,
            Self::Gusts => Some(0x5717),
            Self::Lidar => Some(0x11DA),
            Self::Forest => Some(usize::MAX),
        }
    }
}

/// The seed of `stream` in the run seeded `run_seed`.
pub fn stream_seed(run_seed: u64, stream: Stream) -> u64 {
    match stream.index() {
        None => run_seed,
        // TOML integers are i64: a forest seed must fit in one to be written into a scenario.
        Some(index) if stream == Stream::Forest => derive(run_seed, index) >> 1,
        Some(index) => derive(run_seed, index),
    }
}

/// The seed of `stream` for vehicle `vehicle` (in a team's order) in the run seeded
/// `run_seed`: the first vehicle's is the run's own stream (one vehicle's runs keep their
/// draws), each other's derived from it.
pub fn vehicle_stream_seed(run_seed: u64, stream: Stream, vehicle: usize) -> u64 {
    let seed = stream_seed(run_seed, stream);
    if vehicle == 0 { seed } else { derive(seed, 0x7EA0 + vehicle) }
}

/// SplitMix64 of (`seed`, `index`): independent, well-mixed seeds for a batch's replicates
/// and a run's streams.
pub fn derive(seed: u64, index: usize) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replicate_seeds_are_distinct_and_stable() {
        let seeds: std::collections::BTreeSet<u64> = (0..10_000).map(|i| derive(42, i)).collect();
        assert_eq!(seeds.len(), 10_000);
        assert_eq!(derive(42, 7), derive(42, 7));
        assert_ne!(derive(42, 7), derive(43, 7));
    }

    #[test]
    fn streams_differ_from_each_other_and_forest_seeds_fit_in_toml() {
        // Not seed 0: its forest stream is 0 too (usize::MAX times the increment cancels the
        // increment, and SplitMix64 maps 0 to 0). Harmless, and pinned by logged batches.
        assert_eq!(stream_seed(0, Stream::Forest), 0);
        for seed in [1, 42, 7_777, u64::MAX] {
            let streams = [Stream::Gusts, Stream::Lidar, Stream::Forest].map(|s| stream_seed(seed, s));
            assert!(streams.iter().all(|s| *s != seed));
            assert!(streams[0] != streams[1] && streams[1] != streams[2] && streams[0] != streams[2]);
            assert!(i64::try_from(stream_seed(seed, Stream::Forest)).is_ok());
        }
        // Pinned: logged runs depend on these values.
        assert_eq!(stream_seed(7, Stream::Gusts), derive(7, 0x5717));
        assert_eq!(stream_seed(7, Stream::Sensor), 7);
    }
}
