//! JSON conventions shared by every JSON plan writes (the summary, the compare report): numbers
//! that are never `null` (a non-finite value is the string `"inf"`, `"-inf"` or `"nan"`; −0.0
//! is 0.0) and paths as strings even when they are not UTF-8.

use std::path::Path;

use serde::Serialize;
use serde::ser::Serializer;

/// Serialises an f64 as a JSON number, or as `"inf"`, `"-inf"`, `"nan"` when it is not finite;
/// −0.0 is written as 0.0.
pub fn number<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    if x.is_finite() {
        s.serialize_f64(if *x == 0.0 { 0.0 } else { *x })
    } else if x.is_nan() {
        s.serialize_str("nan")
    } else if *x > 0.0 {
        s.serialize_str("inf")
    } else {
        s.serialize_str("-inf")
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
    fn non_finite_numbers_are_explicit_strings_and_negative_zero_is_zero() {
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
        assert_eq!(text, r#"{"a":"inf","b":"-inf","c":"nan","d":0.0,"e":[1.5,"nan"]}"#);
    }
}
