//! Identity of a run for checkpoints and shards.
//!
//! A checkpoint (`--resume`) or a shard (`--shard K/N`, `magsonde merge`) is
//! only meaningful together with the exact run it belongs to. [`RunIdentity`]
//! records that run: the program version, the resolved scenario TOML and a
//! hash of it, the seed and the chunk size (the determinism contract: the
//! results are a function of the scenario, the seed and the chunk size). The
//! binary stores it in `checkpoint.json` and `shard.json` next to the
//! engine's [`ResumeState`](crate::engine::ResumeState) or
//! [`ShardResult`](crate::engine::ShardResult); this module does no I/O.
//!
//! # Hash
//!
//! [`scenario_hash`] is the 64-bit FNV-1a hash of the resolved TOML's UTF-8
//! bytes,
//!
//! ```text
//! h₀ = 0xcbf29ce484222325,   hᵢ₊₁ = (hᵢ ⊕ bᵢ) · 0x100000001b3  (mod 2⁶⁴)
//! ```
//!
//! written as `fnv1a64:` and 16 hex digits. It detects an edited copy of the
//! scenario (it is not a cryptographic hash; nothing here defends against a
//! forged file).
//!
//! # Example
//!
//! ```
//! use magsonde_mc::checkpoint::{RunIdentity, scenario_hash};
//! assert_eq!(scenario_hash(""), "fnv1a64:cbf29ce484222325");
//! let a = RunIdentity::new("0.1.0", "name = \"x\"\n", 7, 500);
//! assert!(a.verify_hash().is_ok());
//! let mut b = a.clone();
//! b.seed = 8;
//! assert_eq!(a.mismatch(&b).unwrap(), "seed: 7 vs 8");
//! ```
//!
//! # References
//!
//! - G. Fowler, L. C. Noll, K.-P. Vo, D. Eastlake, "The FNV Non-Cryptographic
//!   Hash Algorithm", IETF draft-eastlake-fnv (2019).

use serde::{Deserialize, Serialize};

/// The 64-bit FNV-1a hash of `text`, as `fnv1a64:` + 16 lower-case hex
/// digits (see the [module docs](self)).
pub fn scenario_hash(text: &str) -> String {
    let mut h = Fnv1a64::new();
    h.update(text.as_bytes());
    h.finish()
}

/// The 64-bit FNV-1a hash of bytes fed in pieces ([`scenario_hash`] of all of
/// them at once): `h ← (h ⊕ b)·p` for each byte `b`, from the offset basis
/// `0xcbf29ce484222325`, with the prime `p = 2⁴⁰ + 2⁸ + 0xb3`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Self::new()
    }
}

impl Fnv1a64 {
    /// The hash of no bytes.
    #[must_use]
    pub fn new() -> Self {
        Fnv1a64(0xcbf2_9ce4_8422_2325)
    }

    /// Feed `bytes`.
    pub fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The hash so far, as `fnv1a64:` + 16 lower-case hex digits.
    #[must_use]
    pub fn finish(&self) -> String {
        format!("fnv1a64:{:016x}", self.0)
    }
}

/// What a checkpoint or shard belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunIdentity {
    /// Version of the program that wrote the file.
    pub version: String,
    /// [`scenario_hash`] of `scenario_toml`.
    pub scenario_hash: String,
    /// The resolved scenario (every default filled in, seed and trials as
    /// run).
    pub scenario_toml: String,
    /// Master seed.
    pub seed: u64,
    /// Trials per chunk.
    pub chunk_size: usize,
}

impl RunIdentity {
    /// The identity of a run of `scenario_toml` (resolved) by program
    /// `version`.
    pub fn new(version: &str, scenario_toml: &str, seed: u64, chunk_size: usize) -> Self {
        RunIdentity {
            version: version.to_owned(),
            scenario_hash: scenario_hash(scenario_toml),
            scenario_toml: scenario_toml.to_owned(),
            seed,
            chunk_size,
        }
    }

    /// Check that `scenario_hash` is the hash of `scenario_toml`.
    ///
    /// # Errors
    /// A message with both hashes.
    pub fn verify_hash(&self) -> Result<(), String> {
        let h = scenario_hash(&self.scenario_toml);
        if h == self.scenario_hash {
            Ok(())
        } else {
            Err(format!(
                "the stored scenario hashes to {h}, but the file records {}",
                self.scenario_hash
            ))
        }
    }

    /// The first field in which `other` differs from `self` (`None` if they
    /// describe the same run), as `field: self vs other`, checked in the
    /// order version, seed, chunk size, scenario hash (the resolved scenario
    /// contains the seed, so a different seed is named as such).
    pub fn mismatch(&self, other: &RunIdentity) -> Option<String> {
        if self.version != other.version {
            return Some(format!("version: {} vs {}", self.version, other.version));
        }
        if self.seed != other.seed {
            return Some(format!("seed: {} vs {}", self.seed, other.seed));
        }
        if self.chunk_size != other.chunk_size {
            return Some(format!(
                "chunk size: {} vs {}",
                self.chunk_size, other.chunk_size
            ));
        }
        if self.scenario_hash != other.scenario_hash {
            return Some(format!(
                "scenario: {} vs {}",
                self.scenario_hash, other.scenario_hash
            ));
        }
        None
    }
}
