//! Per-sample seeds.
//!
//! A sample's random stream must depend only on the master seed, its split and its index: never on
//! sharding, thread count or how often the run was resumed. Hashing the three with SHA-256 gives
//! independent, well-mixed seeds whose derivation anyone can reproduce from the record alone.

use pdhuman_format::Split;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

/// The per-sample seed recorded in `samples/{split}.jsonl`: the first 8 bytes (little-endian) of
/// `SHA-256("pdhuman-sample-v1:{master}:{split}:{index}")`.
pub fn sample_seed(master: u64, split: Split, index: u64) -> u64 {
    let digest = Sha256::digest(format!("pdhuman-sample-v1:{master}:{split}:{index}"));
    let mut first = [0u8; 8];
    first.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(first)
}

/// The random stream of one sample.
pub fn sample_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn seed_matches_an_independent_sha256_derivation() {
        // Computed with Python's hashlib:
        // int.from_bytes(hashlib.sha256(b"pdhuman-sample-v1:7:test:3").digest()[:8], "little")
        assert_eq!(sample_seed(7, Split::Test, 3), 3148715137093983245);
    }

    #[test]
    fn seeds_differ_across_split_index_and_master() {
        let a = sample_seed(0, Split::Train, 0);
        assert_ne!(a, sample_seed(0, Split::Train, 1));
        assert_ne!(a, sample_seed(0, Split::Test, 0));
        assert_ne!(a, sample_seed(1, Split::Train, 0));
    }

    #[test]
    fn same_seed_gives_same_stream() {
        let mut x = sample_rng(42);
        let mut y = sample_rng(42);
        let a: Vec<u32> = (0..8).map(|_| x.random()).collect();
        let b: Vec<u32> = (0..8).map(|_| y.random()).collect();
        assert_eq!(a, b);
    }
}
