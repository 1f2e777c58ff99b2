//! The plain `[[obstacles]]` tables of a config read without the TOML library: a map written
//! out as 10⁴ boxes is 10⁴ tables of `min = [..]` and `max = [..]`, which cost the general
//! parser and serde tens of milliseconds (issue 23: ten times the seed's whole run).
//!
//! Only a table whose every line is blank, `min = [numbers]` or `max = [numbers]` (each once,
//! one line each, numbers in TOML's plain decimal spelling) is read here; anything else — a
//! comment, a quoted key, an underscore in a number, `inf`, an array over several lines —
//! sends the whole config down the general path. The lines read are blanked with spaces (the
//! header stays), so the TOML parser still sees every header where the file has it, reports any
//! other error at the same line and column, and yields one empty table per block, which the
//! caller checks before taking these values instead. The values are those TOML and serde give:
//! a float as Rust's correctly rounded `str::parse`, an integer as `i64` then `as f64` (so `-0`
//! is `+0.0`, as serde's `f64` reads an integer).

use super::raw::RawObstacle;

/// The config text with the plain obstacle lines blanked, and those obstacles in file order.
pub(super) struct Plain {
    pub text: String,
    pub obstacles: Vec<RawObstacle>,
}

/// The obstacle being read: its `min` and `max` so far.
type Block = (Option<Vec<f64>>, Option<Vec<f64>>);

/// [`Plain`] of `text` when it has `[[obstacles]]` tables and every one is plain; `None`
/// otherwise (then the general parser reads everything, as before).
pub(super) fn plain_obstacles(text: &str) -> Option<Plain> {
    // A line inside a multi-line string could look like a header.
    if !text.contains("[[obstacles]]") || text.contains("\"\"\"") || text.contains("'''") {
        return None;
    }
    let mut blanked = String::with_capacity(text.len());
    let mut obstacles = Vec::new();
    let mut block: Option<Block> = None;
    for line in text.split_inclusive('\n') {
        let content = line.strip_suffix('\n').map_or(line, |l| l.strip_suffix('\r').unwrap_or(l));
        let trimmed = content.trim_matches([' ', '\t']);
        if trimmed.starts_with('[') {
            if let Some(done) = block.take() {
                obstacles.push(finished(done)?);
            }
            if trimmed == "[[obstacles]]" {
                block = Some((None, None));
            }
            blanked.push_str(line);
            continue;
        }
        let Some((min, max)) = block.as_mut() else {
            blanked.push_str(line);
            continue;
        };
        if !trimmed.is_empty() {
            let (key, value) = trimmed.split_once('=')?;
            let slot = match key.trim_end_matches([' ', '\t']) {
                "min" => min,
                "max" => max,
                _ => return None,
            };
            if slot.is_some() {
                return None;
            }
            *slot = Some(array(value.trim_start_matches([' ', '\t']))?);
        }
        blanked.extend(std::iter::repeat_n(' ', content.len()));
        blanked.push_str(&line[content.len()..]);
    }
    if let Some(done) = block.take() {
        obstacles.push(finished(done)?);
    }
    Some(Plain { text: blanked, obstacles })
}

/// A block with both corners, as the obstacle they give.
fn finished((min, max): Block) -> Option<RawObstacle> {
    Some(RawObstacle { min: min?, max: max? })
}

/// `[n, n, …]` on one line (at least one number, no trailing comma).
fn array(text: &str) -> Option<Vec<f64>> {
    let inner = text.strip_prefix('[')?.strip_suffix(']')?;
    inner.split(',').map(|n| number(n.trim_matches([' ', '\t']))).collect()
}

/// A TOML decimal integer or float without underscores: `[+-]?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?`.
fn number(text: &str) -> Option<f64> {
    let bytes = text.as_bytes();
    let digits = |from: usize| bytes[from..].iter().take_while(|b| b.is_ascii_digit()).count();
    let mut at = usize::from(matches!(bytes.first(), Some(b'+' | b'-')));
    let int = digits(at);
    if int == 0 || (int > 1 && bytes[at] == b'0') {
        return None;
    }
    at += int;
    let mut float = false;
    if bytes.get(at) == Some(&b'.') {
        let frac = digits(at + 1);
        if frac == 0 {
            return None;
        }
        at += 1 + frac;
        float = true;
    }
    if matches!(bytes.get(at), Some(b'e' | b'E')) {
        at += 1;
        at += usize::from(matches!(bytes.get(at), Some(b'+' | b'-')));
        let exp = digits(at);
        if exp == 0 {
            return None;
        }
        at += exp;
        float = true;
    }
    if at != bytes.len() {
        return None;
    }
    if float { text.parse().ok() } else { text.parse::<i64>().ok().map(|i| i as f64) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_tomls_plain_decimals_or_nothing() {
        for (text, value) in [("1", 1.0), ("-0", 0.0), ("+2.5", 2.5), ("1e3", 1000.0), ("1.5E-02", 0.015), ("0.1", 0.1)]
        {
            assert_eq!(number(text).map(f64::to_bits), Some(f64::to_bits(value)), "{text}");
        }
        assert_eq!(number("-0.0").map(f64::to_bits), Some((-0.0f64).to_bits()));
        for text in ["", "01", "1.", ".5", "1_000", "inf", "nan", "1e", "0x10", "1.0 ", "--1", "99999999999999999999"] {
            assert_eq!(number(text), None, "{text:?}");
        }
    }

    #[test]
    fn only_configs_whose_every_obstacle_table_is_plain_are_read() {
        let text = "[start]\nposition = [0, 0]\n\n[[obstacles]]\nmin = [1.0, 2]\r\nmax=[3, 4.5]\n\n[[obstacles]]\nmax = [9, 9]\nmin = [8, 8]\n[goal]\nx = 1\n";
        let plain = plain_obstacles(text).unwrap();
        assert_eq!(plain.text.len(), text.len());
        assert_eq!(plain.text.lines().count(), text.lines().count());
        assert!(plain.text.contains("[[obstacles]]\n              \r\n            \n"), "{:?}", plain.text);
        let got: Vec<_> = plain.obstacles.iter().map(|o| (o.min.clone(), o.max.clone())).collect();
        assert_eq!(got, [(vec![1.0, 2.0], vec![3.0, 4.5]), (vec![8.0, 8.0], vec![9.0, 9.0])]);
        for not_plain in [
            "[[obstacles]]\nmin = [1, 2] # a comment\nmax = [3, 4]\n",
            "[[obstacles]]\nmin = [1, 2]\n",
            "[[obstacles]]\nmin = [1, 2]\nmin = [1, 2]\nmax = [3, 4]\n",
            "[[obstacles]]\n\"min\" = [1, 2]\nmax = [3, 4]\n",
            "[[obstacles]]\nmin = [1, 2,]\nmax = [3, 4]\n",
            "[[obstacles]]\nmin = [\n1, 2]\nmax = [3, 4]\n",
            "s = '''\n[[obstacles]]\n'''\n",
            "[goal]\nx = 1\n",
        ] {
            assert!(plain_obstacles(not_plain).is_none(), "{not_plain:?}");
        }
    }
}
