//! Lossless serde encodings of `f64` as IEEE-754 bit patterns.
//!
//! Checkpoints and shard files must restore an accumulator *exactly*: a
//! resumed or merged run is byte-identical to one uninterrupted run only if
//! every mean, M₂ and stored quantile value comes back with the same 64 bits.
//! A decimal float in JSON is not enough for that: serde_json's default
//! parser is not correctly rounded (its `float_roundtrip` feature is), and
//! NaN and ±∞ have no JSON form at all. Each `f64` is therefore written as
//! the `u64` of [`f64::to_bits`] and read back with [`f64::from_bits`], which
//! is exact in every serde format for every value, including −0, NaN
//! payloads, ±∞ and subnormals.
//!
//! Use with `#[serde(with = "bits::scalar")]` (or `option`, `vec`,
//! `vec_vec`).

/// `f64` as its bit pattern.
pub mod scalar {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Write `x` as `x.to_bits()`.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(x.to_bits())
    }

    /// Read a bit pattern.
    ///
    /// # Errors
    /// The deserializer's (not a `u64`).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        u64::deserialize(d).map(f64::from_bits)
    }
}

/// `Option<f64>` as an optional bit pattern (`null` for `None`).
pub mod option {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Write `x` as `x.map(f64::to_bits)`.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match x {
            Some(v) => s.serialize_some(&v.to_bits()),
            None => s.serialize_none(),
        }
    }

    /// Read an optional bit pattern.
    ///
    /// # Errors
    /// The deserializer's.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        Option::<u64>::deserialize(d).map(|o| o.map(f64::from_bits))
    }
}

/// `Vec<f64>` as a sequence of bit patterns.
pub mod vec {
    use serde::ser::SerializeSeq;
    use serde::{Deserialize, Deserializer, Serializer};

    /// Write every value as its bit pattern.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(x: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(x.len()))?;
        for v in x {
            seq.serialize_element(&v.to_bits())?;
        }
        seq.end()
    }

    /// Read a sequence of bit patterns.
    ///
    /// # Errors
    /// The deserializer's.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<u64>::deserialize(d).map(|v| v.into_iter().map(f64::from_bits).collect())
    }
}

/// `Vec<Vec<f64>>` as nested sequences of bit patterns.
pub mod vec_vec {
    use serde::ser::SerializeSeq;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    struct Row<'a>(&'a [f64]);

    impl Serialize for Row<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            super::vec::serialize(self.0, s)
        }
    }

    /// Write every row as a sequence of bit patterns.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(x: &[Vec<f64>], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(x.len()))?;
        for row in x {
            seq.serialize_element(&Row(row))?;
        }
        seq.end()
    }

    /// Read nested sequences of bit patterns.
    ///
    /// # Errors
    /// The deserializer's.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        Vec::<Vec<u64>>::deserialize(d).map(|v| {
            v.into_iter()
                .map(|row| row.into_iter().map(f64::from_bits).collect())
                .collect()
        })
    }
}
