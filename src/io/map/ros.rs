//! A ROS map_server occupancy grid: the YAML (`image`, `resolution`, `origin`, `negate`,
//! `occupied_thresh`, `free_thresh`, `mode`) and its image, classified as map_server does:
//! p = (255 − grey)/255 (grey inverted first with `negate: 1`), occupied when p > occupied_thresh,
//! free when p < free_thresh, unknown otherwise (and where a PNG pixel is not opaque). Cell
//! (i, j) is image column i and row height − 1 − j, so row 0 of the image is the top of the map
//! and `origin` is the lower-left corner of the lower-left pixel.

use std::path::Path;

use super::image;

/// An occupancy grid read from a YAML and its image.
#[derive(Debug, Clone)]
pub(super) struct Grid {
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    /// The lower-left corner of cell (0, 0), m.
    pub origin: [f64; 2],
    /// Per cell, row-major from the image's top-left pixel.
    pub cells: Vec<Cell>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Cell {
    Free,
    Occupied,
    Unknown,
}

impl Grid {
    /// The cells that count as occupied (unknown ones too when `unknown_occupied`) and whose
    /// centre lies in `crop`, as (column, row from the bottom); and how many cells were unknown.
    pub fn occupied(&self, unknown_occupied: bool, crop: Option<&([f64; 2], [f64; 2])>) -> (Vec<[i64; 2]>, u64) {
        let mut out = Vec::new();
        let mut unknown = 0;
        for (n, cell) in self.cells.iter().enumerate() {
            unknown += u64::from(*cell == Cell::Unknown);
            let take = *cell == Cell::Occupied || (*cell == Cell::Unknown && unknown_occupied);
            if !take {
                continue;
            }
            let (i, j) = ((n % self.width) as i64, (self.height - 1 - n / self.width) as i64);
            if let Some((lo, hi)) = crop {
                let centre = [
                    self.origin[0] + (i as f64 + 0.5) * self.resolution,
                    self.origin[1] + (j as f64 + 0.5) * self.resolution,
                ];
                if !(0..2).all(|a| lo[a] <= centre[a] && centre[a] <= hi[a]) {
                    continue;
                }
            }
            out.push([i, j]);
        }
        (out, unknown)
    }
}

/// A scalar of the flat YAML map_server writes: a number, a string, or a flow or block sequence.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Scalar(String),
    List(Vec<String>),
}

/// Strips a trailing comment (a `#` outside quotes, at the start or after whitespace).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut previous = ' ';
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && previous.is_whitespace() => return &line[..i],
            None => {}
        }
        previous = c;
    }
    line
}

fn unquote(s: &str) -> String {
    let s = s.trim();
    for q in ['"', '\''] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            return s[1..s.len() - 1].to_string();
        }
    }
    s.to_string()
}

/// The top-level `key: value` pairs of a map_server YAML, in order.
fn parse_yaml(text: &str) -> Result<Vec<(String, Value)>, String> {
    let mut out: Vec<(String, Value)> = Vec::new();
    let mut block: Option<usize> = None;
    for (n, raw) in text.lines().enumerate() {
        let line = strip_comment(raw).trim_end();
        if line.trim().is_empty() || line.trim() == "---" {
            continue;
        }
        let trimmed = line.trim_start();
        if let Some(item) = trimmed.strip_prefix("- ").or((trimmed == "-").then_some("")) {
            match block.and_then(|b| out.get_mut(b)) {
                Some((_, Value::List(items))) => {
                    items.push(unquote(item));
                    continue;
                }
                _ => return Err(format!("line {}: a list item `- ...` not under a key", n + 1)),
            }
        }
        if trimmed.len() != line.len() {
            return Err(format!("line {}: nested YAML is not a map_server map (every key is at the top level)", n + 1));
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(format!("line {}: {:?} is not `key: value`", n + 1, line));
        };
        let (key, value) = (key.trim().to_string(), value.trim());
        block = None;
        let value = if value.is_empty() {
            block = Some(out.len());
            Value::List(Vec::new())
        } else if let Some(inner) = value.strip_prefix('[') {
            let inner = inner.strip_suffix(']').ok_or_else(|| format!("line {}: `{key}: [` is not closed", n + 1))?;
            Value::List(inner.split(',').map(unquote).filter(|s| !s.is_empty()).collect())
        } else {
            Value::Scalar(unquote(value))
        };
        if out.iter().any(|(k, _)| *k == key) {
            return Err(format!("line {}: `{key}` is given twice", n + 1));
        }
        out.push((key, value));
    }
    Ok(out)
}

fn number(key: &str, v: &Value) -> Result<f64, String> {
    match v {
        Value::Scalar(s) => s
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{key}: {s}` is not a finite number")),
        Value::List(_) => Err(format!("`{key}` is a list; it must be a number")),
    }
}

/// Reads the YAML at `path` (its `bytes`) and the image it names (relative to the YAML).
pub(super) fn read(path: &Path, bytes: &[u8]) -> Result<Grid, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "corrupt: the YAML is not UTF-8 text".to_string())?;
    let pairs = parse_yaml(text).map_err(|e| format!("corrupt YAML: {e}"))?;
    let get = |key: &str| pairs.iter().find(|(k, _)| k == key).map(|(_, v)| v);
    let required = |key: &str| {
        get(key).ok_or_else(|| format!("has no `{key}`: a map_server YAML gives image, resolution and origin"))
    };
    let image_name = match required("image")? {
        Value::Scalar(s) if !s.is_empty() => s.clone(),
        _ => return Err("`image` must be the image file's name".into()),
    };
    let resolution = number("resolution", required("resolution")?)?;
    if resolution <= 0.0 {
        return Err(format!("`resolution: {resolution}` is out of range; the cell size must be > 0 m"));
    }
    let origin = match required("origin")? {
        Value::List(items) if items.len() == 3 || items.len() == 2 => {
            let mut o = [0.0; 3];
            for (slot, item) in o.iter_mut().zip(items) {
                *slot = number("origin", &Value::Scalar(item.clone()))?;
            }
            o
        }
        _ => return Err("`origin` must be [x, y, yaw]".into()),
    };
    if origin[2] != 0.0 {
        return Err(format!(
            "`origin` has a yaw of {} rad; plan takes axis-aligned maps only (yaw 0): rotate the plan's frame instead",
            origin[2]
        ));
    }
    let negate = match get("negate") {
        None => false,
        Some(Value::Scalar(s)) if s == "0" || s.eq_ignore_ascii_case("false") => false,
        Some(Value::Scalar(s)) if s == "1" || s.eq_ignore_ascii_case("true") => true,
        Some(_) => return Err("`negate` must be 0 or 1".into()),
    };
    let threshold = |key: &str, default: f64| -> Result<f64, String> {
        let t = get(key).map_or(Ok(default), |v| number(key, v))?;
        if !(0.0..=1.0).contains(&t) {
            return Err(format!("`{key}: {t}` is out of range; it must be from 0 to 1"));
        }
        Ok(t)
    };
    let occupied_thresh = threshold("occupied_thresh", 0.65)?;
    let free_thresh = threshold("free_thresh", 0.196)?;
    if free_thresh > occupied_thresh {
        return Err(format!("`free_thresh: {free_thresh}` is above `occupied_thresh: {occupied_thresh}`"));
    }
    match get("mode") {
        None => {}
        Some(Value::Scalar(m)) if m == "trinary" || m == "scale" => {}
        Some(Value::Scalar(m)) => {
            return Err(format!(
                "`mode: {m}` is not read: plan takes \"trinary\" (the default) or \"scale\", whose cells between \
                 the thresholds count as unknown"
            ));
        }
        Some(_) => return Err("`mode` must be a word".into()),
    }
    let image_path = if Path::new(&image_name).is_relative() {
        path.parent().unwrap_or(Path::new("")).join(&image_name)
    } else {
        image_name.clone().into()
    };
    let shown = image_path.display();
    let image_bytes = match crate::io::output::read_bounded(&image_path, super::MAX_MAP_BYTES) {
        Ok(Some(b)) => b,
        Ok(None) => return Err(format!("its image {shown} is larger than {} bytes", super::MAX_MAP_BYTES)),
        Err(e) => return Err(format!("its image {shown} cannot be read: {e}")),
    };
    let grey = image::read(&image_bytes).map_err(|e| format!("its image {shown} {e}"))?;
    let cells = grey
        .levels
        .iter()
        .enumerate()
        .map(|(n, &level)| {
            let level = if negate { 255.0 - level } else { level };
            let p = (255.0 - level) / 255.0;
            if p > occupied_thresh {
                Cell::Occupied
            } else if grey.translucent.as_ref().is_some_and(|t| t[n]) {
                Cell::Unknown
            } else if p < free_thresh {
                Cell::Free
            } else {
                Cell::Unknown
            }
        })
        .collect();
    Ok(Grid { width: grey.width, height: grey.height, resolution, origin: [origin[0], origin[1]], cells })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flat_yaml_of_map_server_with_flow_and_block_lists_and_comments() {
        let pairs = parse_yaml(
            "image: \"maze.pgm\"  # the image\nresolution: 0.05\norigin: [-1.5, 2, 0.0]\nnegate: 0\n\
             list:\n  - 1\n  - 2\n",
        )
        .unwrap();
        assert_eq!(pairs[0], ("image".into(), Value::Scalar("maze.pgm".into())));
        assert_eq!(pairs[2].1, Value::List(vec!["-1.5".into(), "2".into(), "0.0".into()]));
        assert_eq!(pairs[4].1, Value::List(vec!["1".into(), "2".into()]));
        assert!(parse_yaml("a: 1\na: 2\n").unwrap_err().contains("twice"));
        assert!(parse_yaml("a:\n  b: 1\n").unwrap_err().contains("nested"));
    }

    #[test]
    fn cells_are_classified_as_map_server_does_and_row_0_is_the_top() {
        let dir = tempfile::tempdir().unwrap();
        // 0 black = occupied, 254 white = free, 205 = unknown (p = 0.196 is not < 0.196).
        std::fs::write(dir.path().join("m.pgm"), b"P5 2 2 255\n\x00\xfe\xcd\x00").unwrap();
        let yaml = dir.path().join("m.yaml");
        let grid = read(&yaml, b"image: m.pgm\nresolution: 0.5\norigin: [1, 2, 0]\n").unwrap();
        assert_eq!(grid.cells, [Cell::Occupied, Cell::Free, Cell::Unknown, Cell::Occupied]);
        let (cells, unknown) = grid.occupied(false, None);
        assert_eq!((cells, unknown), (vec![[0, 1], [1, 0]], 1));
        assert_eq!(grid.occupied(true, None).0.len(), 3);
        // Negated, black is free and white occupied.
        let grid = read(&yaml, b"image: m.pgm\nresolution: 0.5\norigin: [1, 2, 0]\nnegate: 1\n").unwrap();
        assert_eq!(grid.cells[..2], [Cell::Free, Cell::Occupied]);
        // Crop by cell centres: (1.25, 2.25) is cell (0, 0)'s.
        let crop = ([1.0, 2.0], [1.3, 2.3]);
        assert_eq!(grid.occupied(true, Some(&crop)).0, vec![[0, 0]]);
        assert!(
            read(&yaml, b"image: none.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n").unwrap_err().contains("none.pgm")
        );
        assert!(read(&yaml, b"image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\n").unwrap_err().contains("> 0"));
        assert!(read(&yaml, b"image: m.pgm\nresolution: 1\n").unwrap_err().contains("no `origin`"));
    }
}
