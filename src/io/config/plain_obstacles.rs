//! The plain `[[obstacles]]` tables of a config read without the TOML library: a map written
//! out as 10⁴ boxes is 10⁴ tables of `min = [..]` and `max = [..]`, which cost the general
//! parser and serde tens of milliseconds (issue 23: ten times the seed's whole run).
//!
//! Only a table whose every line is blank, `min = [numbers]` or `max = [numbers]` (each once,
//! one line each, numbers in TOML's plain decimal spelling) is read here; anything else — a
//! comment, a quoted key, an underscore in a number, `inf`, an array over several lines —
//! sends the whole config down the general path. The lines read are emptied (their line ending
//! stays), and so is the header of a table that follows another plain one straight away: the
//! TOML parser still sees every other line where the file has it (so it reports any other error
//! at the same line and column) and the first header of each run of plain tables, which yields
//! one empty table per run; the caller checks that before taking these values instead. (A
//! header right after a plain table is at the top level as surely as that table's own: between
//! them are only complete one-line arrays; a header inside a multi-line string cannot occur, as
//! a config with `"""` or `'''` outside these tables goes down the general path.) The values are
//! those TOML and serde give: a float as Rust's correctly rounded `str::parse`, an integer as
//! `i64` then `as f64` (so `-0` is `+0.0`, as serde's `f64` reads an integer).

use super::raw::RawObstacle;

/// The config text with the plain obstacle lines emptied, and those obstacles in file order.
pub(super) struct Plain {
    pub text: String,
    pub obstacles: Vec<RawObstacle>,
    /// Runs of consecutive plain tables: the empty `[[obstacles]]` tables the parser will see.
    pub runs: usize,
}

/// The obstacle being read: its `min` and `max` so far.
type Block = (Option<Vec<f64>>, Option<Vec<f64>>);

/// [`Plain`] of `text` when it has `[[obstacles]]` tables and every one is plain; `None`
/// otherwise (then the general parser reads everything, as before).
pub(super) fn plain_obstacles(text: &str) -> Option<Plain> {
    if !text.contains("[[obstacles]]") {
        return None;
    }
    // A line inside a multi-line string could look like a header: such a string opens on a line
    // outside the plain tables (inside one, the line is not plain).
    let multi_line_string = |line: &str| line.contains("\"\"\"") || line.contains("'''");
    let mut kept = String::with_capacity(text.len() / 8);
    let mut obstacles = Vec::new();
    let mut runs = 0;
    let mut block: Option<Block> = None;
    let mut rest = text;
    while !rest.is_empty() {
        let end = rest.as_bytes().iter().position(|&b| b == b'\n').map_or(rest.len(), |i| i + 1);
        let (line, after) = rest.split_at(end);
        rest = after;
        let content = line.strip_suffix('\n').map_or(line, |l| l.strip_suffix('\r').unwrap_or(l));
        let ending = &line[content.len()..];
        let trimmed = trim(content.as_bytes());
        if trimmed.first() == Some(&b'[') {
            let after_block = block.is_some();
            if let Some(done) = block.take() {
                obstacles.push(finished(done)?);
            }
            if trimmed == b"[[obstacles]]" {
                block = Some((None, None));
                if after_block {
                    kept.push_str(ending);
                    continue;
                }
                runs += 1;
            } else if multi_line_string(content) {
                return None;
            }
            kept.push_str(line);
            continue;
        }
        let Some((min, max)) = block.as_mut() else {
            if multi_line_string(content) {
                return None;
            }
            kept.push_str(line);
            continue;
        };
        if !trimmed.is_empty() {
            let (is_min, values) = corner(trimmed)?;
            let slot = if is_min { min } else { max };
            if slot.is_some() {
                return None;
            }
            *slot = Some(values);
        }
        kept.push_str(ending);
    }
    if let Some(done) = block.take() {
        obstacles.push(finished(done)?);
    }
    Some(Plain { text: kept, obstacles, runs })
}

/// `text` without the spaces and tabs at either end.
fn trim(text: &[u8]) -> &[u8] {
    let blank = |b: &u8| *b == b' ' || *b == b'\t';
    let start = text.iter().position(|b| !blank(b)).unwrap_or(text.len());
    let end = text.iter().rposition(|b| !blank(b)).map_or(start, |i| i + 1);
    &text[start..end]
}

/// A trimmed line `min = [n, n, …]` (true) or `max = …` (false): the key, blanks, `=`, blanks
/// and [`array`].
fn corner(line: &[u8]) -> Option<(bool, Vec<f64>)> {
    let is_min = match line.get(..3)? {
        b"min" => true,
        b"max" => false,
        _ => return None,
    };
    let rest = trim(&line[3..]);
    let value = trim(rest.strip_prefix(b"=")?);
    Some((is_min, array(value)?))
}

/// A block with both corners, as the obstacle they give.
fn finished((min, max): Block) -> Option<RawObstacle> {
    Some(RawObstacle { min: min?, max: max? })
}

/// `[n, n, …]` on one line (at least one number, no trailing comma).
fn array(text: &[u8]) -> Option<Vec<f64>> {
    let inner = text.strip_prefix(b"[")?.strip_suffix(b"]")?;
    let mut out = Vec::with_capacity(3);
    for n in inner.split(|&b| b == b',') {
        out.push(number(trim(n))?);
    }
    Some(out)
}

/// A TOML decimal integer or float without underscores: `[+-]?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?`.
fn number(bytes: &[u8]) -> Option<f64> {
    let digits = |from: usize| bytes[from..].iter().take_while(|b| b.is_ascii_digit()).count();
    let negative = bytes.first() == Some(&b'-');
    let mut at = usize::from(matches!(bytes.first(), Some(b'+' | b'-')));
    let int = digits(at);
    if int == 0 || (int > 1 && bytes[at] == b'0') {
        return None;
    }
    let int_digits = &bytes[at..at + int];
    at += int;
    let mut float = false;
    let mut frac_digits: &[u8] = &[];
    if bytes.get(at) == Some(&b'.') {
        let frac = digits(at + 1);
        if frac == 0 {
            return None;
        }
        frac_digits = &bytes[at + 1..at + 1 + frac];
        at += 1 + frac;
        float = true;
    }
    let mut exponent = false;
    if matches!(bytes.get(at), Some(b'e' | b'E')) {
        at += 1;
        at += usize::from(matches!(bytes.get(at), Some(b'+' | b'-')));
        let exp = digits(at);
        if exp == 0 {
            return None;
        }
        at += exp;
        float = true;
        exponent = true;
    }
    if at != bytes.len() {
        return None;
    }
    // At most 15 digits in all (below 2^53, so exact as a double) and no exponent: the integer,
    // or the digits over a power of ten (exact up to 10^22), one correctly rounded division —
    // the value `str::parse` gives (its own fast path).
    if !exponent && int_digits.len() + frac_digits.len() <= 15 {
        let m = int_digits.iter().chain(frac_digits).fold(0u64, |m, d| m * 10 + u64::from(d - b'0'));
        let magnitude = m as f64 / POWERS_OF_TEN[frac_digits.len()];
        return Some(match (float, negative) {
            // An integer is an i64 first: -0 is 0.
            (false, true) => -(m as i64) as f64,
            (_, true) => -magnitude,
            _ => magnitude,
        });
    }
    // ASCII only by now (the grammar), so the bytes are a str.
    let text = std::str::from_utf8(bytes).ok()?;
    if float { text.parse().ok() } else { text.parse::<i64>().ok().map(|i| i as f64) }
}

/// 10^0 to 10^15, each exact as a double.
const POWERS_OF_TEN: [f64; 16] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_tomls_plain_decimals_or_nothing() {
        for (text, value) in [("1", 1.0), ("-0", 0.0), ("+2.5", 2.5), ("1e3", 1000.0), ("1.5E-02", 0.015), ("0.1", 0.1)]
        {
            assert_eq!(number(text.as_bytes()).map(f64::to_bits), Some(f64::to_bits(value)), "{text}");
        }
        // The fast path's values are str::parse's, bit for bit (a pseudo-random sweep of the
        // spellings it takes, with the digit counts around its 15-digit limit).
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let digits = (state % 17) as usize + 1;
            let point = (state >> 8) as usize % (digits + 1);
            let mut text: String =
                (0..digits).map(|i| char::from(b'0' + ((state >> (i * 3 + 12)) % 10) as u8)).collect();
            if text.len() > 1 {
                text = text.trim_start_matches('0').to_string();
                if text.is_empty() {
                    text = "0".into();
                }
            }
            let spelled = if point > 0 && point < text.len() {
                format!("{}.{}", &text[..point], &text[point..])
            } else {
                text.clone()
            };
            let sign = ["", "-", "+"][(state >> 60) as usize % 3];
            let spelled = format!("{sign}{spelled}");
            let want: f64 =
                if spelled.contains('.') { spelled.parse().unwrap() } else { spelled.parse::<i64>().unwrap() as f64 };
            assert_eq!(number(spelled.as_bytes()).map(f64::to_bits), Some(want.to_bits()), "{spelled}");
        }
        assert_eq!(number(b"-0.0").map(f64::to_bits), Some((-0.0f64).to_bits()));
        for text in ["", "01", "1.", ".5", "1_000", "inf", "nan", "1e", "0x10", "1.0 ", "--1", "99999999999999999999"] {
            assert_eq!(number(text.as_bytes()), None, "{text:?}");
        }
    }

    #[test]
    fn only_configs_whose_every_obstacle_table_is_plain_are_read() {
        let text = "[start]\nposition = [0, 0]\n\n[[obstacles]]\nmin = [1.0, 2]\r\nmax=[3, 4.5]\n\n[[obstacles]]\nmax = [9, 9]\nmin = [8, 8]\n[goal]\nx = 1\n";
        let plain = plain_obstacles(text).unwrap();
        // Every line is still there; the tables' lines and the second header are empty.
        assert_eq!(plain.text.lines().count(), text.lines().count());
        assert_eq!(plain.text, "[start]\nposition = [0, 0]\n\n[[obstacles]]\n\r\n\n\n\n\n\n[goal]\nx = 1\n");
        assert_eq!(plain.runs, 1);
        // A header after another table starts a new run, which the parser sees.
        let two = "[[obstacles]]\nmin = [0, 0]\nmax = [1, 1]\n[goal]\n[[obstacles]]\nmin = [2, 2]\nmax = [3, 3]\n";
        let runs = plain_obstacles(two).unwrap();
        assert_eq!((runs.runs, runs.obstacles.len()), (2, 2));
        assert_eq!(runs.text, "[[obstacles]]\n\n\n[goal]\n[[obstacles]]\n\n\n");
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
            "[[obstacles]]\nmin = [0, 0]\nmax = [1, 1]\n[a]\ns = \"\"\"\n[[obstacles]]\n\"\"\"\n",
            "[goal]\nx = 1\n",
        ] {
            assert!(plain_obstacles(not_plain).is_none(), "{not_plain:?}");
        }
    }
}
