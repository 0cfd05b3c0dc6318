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
//! `vec_vec`). Long runs of values (`vec`) are written in the compact
//! [`packed`] form: base64 of the same bit patterns.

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

/// The compact form of a run of values: the little-endian bytes of their bit
/// patterns in standard base64 (RFC 4648 §4, `=` padding), one JSON string
/// per run.
///
/// Why: a checkpoint of a long run holds hundreds of thousands of stored
/// values (quantile sketches, histogram samples). As decimal `u64`s they
/// are about 20 bytes each and cost an integer-to-decimal conversion per
/// value on the thread that writes the checkpoint (issue 15: ~7.6 MB and
/// most of the main thread's time after a resume). As base64 they are
/// 10⅔ bytes each and are encoded by table lookups, several times faster;
/// the values are still exact bit patterns.
pub mod packed {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

    /// `x` as base64 of its little-endian bit patterns. Three values (24
    /// bytes) make 32 digits; the output is the only allocation.
    #[expect(
        clippy::expect_used,
        reason = "every byte pushed is a digit of ALPHABET or `=`, so the text is ASCII"
    )]
    pub fn encode(x: &[f64]) -> String {
        let mut out = Vec::with_capacity((x.len() * 8).div_ceil(3) * 4);
        let mut triples = x.chunks_exact(3);
        for t in &mut triples {
            let mut b = [0u8; 24];
            for (d, v) in b.chunks_exact_mut(8).zip(t) {
                d.copy_from_slice(&v.to_bits().to_le_bytes());
            }
            push_bytes(&mut out, &b);
        }
        let rest = triples.remainder();
        let mut b = [0u8; 16];
        for (d, v) in b.chunks_exact_mut(8).zip(rest) {
            d.copy_from_slice(&v.to_bits().to_le_bytes());
        }
        push_bytes(&mut out, &b[..rest.len() * 8]);
        String::from_utf8(out).expect("base64 is ASCII")
    }

    /// Appends the base64 digits of `bytes` (padded at the end).
    fn push_bytes(out: &mut Vec<u8>, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(3);
        for c in &mut chunks {
            let n = u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2]);
            out.extend_from_slice(&[
                ALPHABET[(n >> 18) as usize & 63],
                ALPHABET[(n >> 12) as usize & 63],
                ALPHABET[(n >> 6) as usize & 63],
                ALPHABET[n as usize & 63],
            ]);
        }
        match *chunks.remainder() {
            [a] => {
                let n = u32::from(a) << 16;
                out.extend_from_slice(&[
                    ALPHABET[(n >> 18) as usize & 63],
                    ALPHABET[(n >> 12) as usize & 63],
                    b'=',
                    b'=',
                ]);
            }
            [a, b] => {
                let n = u32::from(a) << 16 | u32::from(b) << 8;
                out.extend_from_slice(&[
                    ALPHABET[(n >> 18) as usize & 63],
                    ALPHABET[(n >> 12) as usize & 63],
                    ALPHABET[(n >> 6) as usize & 63],
                    b'=',
                ]);
            }
            _ => {}
        }
    }

    fn sextet(c: u8) -> Option<u32> {
        Some(u32::from(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        }))
    }

    /// The values of [`encode`]'s output.
    ///
    /// # Errors
    /// A message if `s` is not canonical padded base64 of a whole number of
    /// 8-byte values.
    pub fn decode(s: &str) -> Result<Vec<f64>, String> {
        let b = s.as_bytes();
        if !b.len().is_multiple_of(4) {
            return Err(format!(
                "packed values: length {} is not a multiple of 4",
                b.len()
            ));
        }
        let mut bytes = Vec::with_capacity(b.len() / 4 * 3);
        for (i, q) in b.chunks_exact(4).enumerate() {
            let last = i + 1 == b.len() / 4;
            let pad = if last {
                q.iter().rev().take_while(|&&c| c == b'=').count()
            } else {
                0
            };
            if pad > 2 {
                return Err("packed values: bad padding".into());
            }
            let mut n = 0u32;
            for &c in &q[..4 - pad] {
                n = n << 6
                    | sextet(c).ok_or_else(|| {
                        format!("packed values: `{}` is not a base64 digit", char::from(c))
                    })?;
            }
            n <<= 6 * pad as u32;
            let three = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            bytes.extend_from_slice(&three[..3 - pad]);
        }
        if bytes.len() % 8 != 0 {
            return Err(format!(
                "packed values: {} bytes is not a whole number of values",
                bytes.len()
            ));
        }
        // The length is a multiple of 8, so there is no remainder.
        let out: Vec<f64> = bytes
            .as_chunks::<8>()
            .0
            .iter()
            .map(|c| f64::from_bits(u64::from_le_bytes(*c)))
            .collect();
        // Canonical: the same values encode to the same text.
        if encode(&out) != s {
            return Err("packed values: not in canonical form".into());
        }
        Ok(out)
    }

    /// A run of values read either as a packed string or as a sequence of
    /// bit patterns (the form written before the packed one).
    pub(super) struct Either;

    impl<'de> serde::de::Visitor<'de> for Either {
        type Value = Vec<f64>;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a base64 string of f64 bit patterns or a sequence of u64 bit patterns")
        }

        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Vec<f64>, E> {
            decode(v).map_err(E::custom)
        }

        fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Vec<f64>, A::Error> {
            let mut out = Vec::with_capacity(a.size_hint().unwrap_or(0).min(1 << 20));
            while let Some(u) = a.next_element::<u64>()? {
                out.push(f64::from_bits(u));
            }
            Ok(out)
        }
    }
}

/// `Vec<f64>` as one [`packed`] string (read also from a sequence of bit
/// patterns).
pub mod vec {
    use serde::{Deserializer, Serializer};

    /// Write the values packed.
    ///
    /// # Errors
    /// The serializer's.
    pub fn serialize<S: Serializer>(x: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::packed::encode(x))
    }

    /// Read packed values or a sequence of bit patterns.
    ///
    /// # Errors
    /// The deserializer's, or a malformed packed string.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        d.deserialize_any(super::packed::Either)
    }
}

/// `Vec<Vec<f64>>` as nested sequences of bit patterns (the quantile
/// sketches' levels; a checkpoint test edits single stored values in this
/// form, and their total size is bounded by the sketch capacity times the
/// logarithm of the count). Rows written as [`packed`] strings are read as
/// well.
pub mod vec_vec {
    use serde::de::{SeqAccess, Visitor};
    use serde::ser::SerializeSeq;
    use serde::{Deserializer, Serialize, Serializer};

    struct Row<'a>(&'a [f64]);

    impl Serialize for Row<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let mut seq = s.serialize_seq(Some(self.0.len()))?;
            for v in self.0 {
                seq.serialize_element(&v.to_bits())?;
            }
            seq.end()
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

    struct AnyRow(Vec<f64>);

    impl<'de> serde::Deserialize<'de> for AnyRow {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            d.deserialize_any(super::packed::Either).map(AnyRow)
        }
    }

    struct Rows;

    impl<'de> Visitor<'de> for Rows {
        type Value = Vec<Vec<f64>>;

        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a sequence of rows of f64 bit patterns")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Vec<Vec<f64>>, A::Error> {
            let mut out = Vec::new();
            while let Some(AnyRow(r)) = a.next_element()? {
                out.push(r);
            }
            Ok(out)
        }
    }

    /// Read nested sequences of bit patterns (or rows of packed strings).
    ///
    /// # Errors
    /// The deserializer's.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<f64>>, D::Error> {
        d.deserialize_seq(Rows)
    }
}
