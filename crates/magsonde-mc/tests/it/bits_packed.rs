//! The compact checkpoint encoding of runs of values
//! (`stats::bits::packed`, used by `bits::vec`): every bit pattern comes
//! back exactly (−0, NaN payloads, ±∞, subnormals), for every length; the
//! earlier form (a sequence of `u64` bit patterns) is still read; malformed
//! text is an error, never a silent change of value.

use magsonde_mc::stats::bits::{packed, vec as bits_vec};
use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize, Debug)]
struct Holder {
    #[serde(with = "bits_vec")]
    v: Vec<f64>,
}

fn specials() -> Vec<f64> {
    vec![
        0.0,
        -0.0,
        1.0,
        -1.5,
        f64::MIN_POSITIVE / 3.0,
        f64::MAX,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        f64::from_bits(0x7ff0_0000_0000_0001),
        f64::from_bits(0xfff8_dead_beef_0001),
        88.77,
    ]
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn packed_round_trips_every_bit_pattern_and_length() {
    let all = specials();
    for n in 0..=all.len() {
        let v = &all[..n];
        let s = packed::encode(v);
        assert_eq!(s.len(), (8 * n).div_ceil(3) * 4);
        assert_eq!(bits(&packed::decode(&s).unwrap()), bits(v), "n = {n}");
        let json = serde_json::to_string(&Holder { v: v.to_vec() }).unwrap();
        let back: Holder = serde_json::from_str(&json).unwrap();
        assert_eq!(bits(&back.v), bits(v));
    }
    // A known value: 1.0 is 0x3ff0000000000000, little-endian bytes
    // 00 00 00 00 00 00 f0 3f.
    assert_eq!(packed::encode(&[1.0]), "AAAAAAAA8D8=");
}

#[test]
fn the_sequence_form_is_still_read() {
    let v = specials();
    let json = format!("{{\"v\":{}}}", serde_json::to_string(&bits(&v)).unwrap());
    let back: Holder = serde_json::from_str(&json).unwrap();
    assert_eq!(bits(&back.v), bits(&v));
}

#[test]
fn malformed_packed_text_is_an_error() {
    let good = packed::encode(&[1.0, 2.0]);
    for bad in [
        "A",                     // not a multiple of 4
        "AAAAAAAA8D8",           // missing padding
        "AAAAAAAA8D*=",          // not a digit
        "AAAA",                  // 3 bytes: not a whole value
        "AAAAAAAA8D9=",          // non-canonical trailing bits
        "AAAAAAAA8D8=AAAA",      // padding before the end
        &good[..good.len() - 4], // truncated
    ] {
        assert!(packed::decode(bad).is_err(), "{bad:?} accepted");
        let json = format!("{{\"v\":\"{bad}\"}}");
        assert!(
            serde_json::from_str::<Holder>(&json).is_err(),
            "{bad:?} accepted"
        );
    }
}
