//! JSON conventions shared by every JSON plan writes (the summary, the compare report): one type
//! per field, so jq, Python and pandas read every value as what it is. A number field is always
//! a JSON number: ±∞ (a clearance with no obstacle, an overflowed cost) is written as
//! ±1.7976931348623157e308, the largest double, which compares as infinity does with any
//! threshold (`jq '.path_clearance >= 0.1'`, Python `s["path_clearance"] >= 0.1`); NaN, a value
//! that could not be computed, is `null`, the only null a document holds; −0.0 is 0.0. Paths
//! are strings even when they are not UTF-8.

use std::path::Path;

use serde::Serialize;
use serde::ser::Serializer;

/// Serialises an f64 as a JSON number, ±∞ as ±`f64::MAX` and NaN as `null`; −0.0 is written as
/// 0.0.
pub fn number<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_nan() {
        s.serialize_none()
    } else if *x == 0.0 {
        s.serialize_f64(0.0)
    } else {
        s.serialize_f64(x.clamp(f64::MIN, f64::MAX))
    }
}

pub fn numbers<S: Serializer>(xs: &[f64], s: S) -> Result<S::Ok, S::Error> {
    struct N(f64);
    impl Serialize for N {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            number(&self.0, s)
        }
    }
    s.collect_seq(xs.iter().map(|&x| N(x)))
}

/// A path as a JSON string; bytes that are not UTF-8 (valid in Linux file names) become U+FFFD.
pub(crate) fn lossy_path<S: Serializer>(p: &Path, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&p.to_string_lossy())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infinities_are_the_largest_doubles_nan_is_null_and_negative_zero_is_zero() {
        #[derive(Serialize)]
        struct T {
            #[serde(serialize_with = "number")]
            a: f64,
            #[serde(serialize_with = "number")]
            b: f64,
            #[serde(serialize_with = "number")]
            c: f64,
            #[serde(serialize_with = "number")]
            d: f64,
            #[serde(serialize_with = "numbers")]
            e: [f64; 2],
        }
        let text = serde_json::to_string(&T {
            a: f64::INFINITY,
            b: f64::NEG_INFINITY,
            c: f64::NAN,
            d: -0.0,
            e: [1.5, f64::NAN],
        })
        .unwrap();
        assert_eq!(
            text,
            r#"{"a":1.7976931348623157e+308,"b":-1.7976931348623157e+308,"c":null,"d":0.0,"e":[1.5,null]}"#
        );
        // Python reads the largest double back as itself, above any threshold.
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["a"].as_f64(), Some(f64::MAX));
    }
}
