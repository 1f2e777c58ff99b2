//! PCD point clouds (PCL's format, v0.7 and older headers): the `x`, `y`, `z` fields of `DATA
//! ascii`, `DATA binary` (point-major records) and `DATA binary_compressed` (LZF-compressed,
//! field-major), little-endian as PCL writes them.

use super::{Bytes, Scalar};

#[derive(Debug, Clone)]
struct Field {
    name: String,
    kind: Scalar,
    count: usize,
}

fn kind(size: &str, letter: &str) -> Option<Scalar> {
    Some(match (letter, size) {
        ("I", "1") => Scalar::I8,
        ("U", "1") => Scalar::U8,
        ("I", "2") => Scalar::I16,
        ("U", "2") => Scalar::U16,
        ("I", "4") => Scalar::I32,
        ("U", "4") => Scalar::U32,
        ("I", "8") => Scalar::I64,
        ("U", "8") => Scalar::U64,
        ("F", "4") => Scalar::F32,
        ("F", "8") => Scalar::F64,
        _ => return None,
    })
}

/// The points of a PCD file.
pub(super) fn read(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    let mut input = Bytes::new(bytes);
    let mut names: Option<Vec<String>> = None;
    let mut sizes: Option<Vec<String>> = None;
    let mut types: Option<Vec<String>> = None;
    let mut counts: Option<Vec<String>> = None;
    let (mut width, mut height, mut points) = (None, None, None);
    let data = loop {
        let Some(line) = input.line() else {
            return Err("truncated: the PCD header has no `DATA` line".into());
        };
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<String> = words.map(str::to_string).collect();
        let integer = |what: &str| -> Result<u64, String> {
            rest.first()
                .and_then(|w| w.parse().ok())
                .ok_or_else(|| format!("corrupt PCD header: `{what}` needs a non-negative integer"))
        };
        match key.to_ascii_uppercase().as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = Some(rest),
            "SIZE" => sizes = Some(rest),
            "TYPE" => types = Some(rest),
            "COUNT" => counts = Some(rest),
            "WIDTH" => width = Some(integer("WIDTH")?),
            "HEIGHT" => height = Some(integer("HEIGHT")?),
            "POINTS" => points = Some(integer("POINTS")?),
            "DATA" => break rest.first().cloned().unwrap_or_default(),
            other => return Err(format!("corrupt PCD header: unknown line {other:?}")),
        }
    };
    let names = names.ok_or("corrupt PCD header: no FIELDS line")?;
    let sizes = sizes.ok_or("corrupt PCD header: no SIZE line")?;
    let types = types.ok_or("corrupt PCD header: no TYPE line")?;
    let counts = counts.unwrap_or_else(|| vec!["1".into(); names.len()]);
    if sizes.len() != names.len() || types.len() != names.len() || counts.len() != names.len() {
        return Err(format!(
            "corrupt PCD header: {} FIELDS but {} SIZE, {} TYPE and {} COUNT entries",
            names.len(),
            sizes.len(),
            types.len(),
            counts.len()
        ));
    }
    let mut fields = Vec::with_capacity(names.len());
    for i in 0..names.len() {
        let kind = kind(&sizes[i], &types[i])
            .ok_or_else(|| format!("corrupt PCD header: field {} has SIZE {} TYPE {}", names[i], sizes[i], types[i]))?;
        let count = counts[i]
            .parse::<usize>()
            .ok()
            .filter(|&c| c >= 1)
            .ok_or_else(|| format!("corrupt PCD header: field {} has COUNT {}", names[i], counts[i]))?;
        fields.push(Field { name: names[i].clone(), kind, count });
    }
    let n = match (points, width, height) {
        (Some(p), _, _) => p,
        (None, Some(w), h) => w.checked_mul(h.unwrap_or(1)).ok_or("corrupt PCD header: WIDTH × HEIGHT overflows")?,
        (None, None, _) => return Err("corrupt PCD header: neither POINTS nor WIDTH".into()),
    };
    if let (Some(w), Some(h)) = (width, height)
        && w.checked_mul(h) != Some(n)
    {
        return Err(format!("corrupt PCD header: WIDTH {w} × HEIGHT {h} is not POINTS {n}"));
    }
    let axis = |name: &str| {
        fields.iter().position(|f| f.name == name).ok_or_else(|| format!("corrupt PCD header: no `{name}` field"))
    };
    let xyz = [axis("x")?, axis("y")?, axis("z")?];
    let record: usize = fields.iter().map(|f| f.kind.size() * f.count).sum();
    let offsets: Vec<usize> = fields
        .iter()
        .scan(0, |at, f| {
            let here = *at;
            *at += f.kind.size() * f.count;
            Some(here)
        })
        .collect();
    match data.as_str() {
        "ascii" => ascii(input.rest(), &fields, xyz, n),
        "binary" => {
            let mut out = Vec::with_capacity(n.min(1 << 24) as usize);
            for k in 0..n {
                let r = input.take(record).ok_or_else(|| {
                    format!("truncated: the header promises {n} points of {record} bytes, the data ends in point {k}")
                })?;
                out.push(xyz.map(|i| fields[i].kind.value(&r[offsets[i]..offsets[i] + fields[i].kind.size()], true)));
            }
            Ok(out)
        }
        "binary_compressed" => compressed(input.rest(), &fields, xyz, n as usize),
        other => Err(format!("corrupt PCD header: DATA {other:?} (ascii, binary or binary_compressed)")),
    }
}

fn ascii(data: &[u8], fields: &[Field], xyz: [usize; 3], n: u64) -> Result<Vec<[f64; 3]>, String> {
    let text = std::str::from_utf8(data).map_err(|_| "corrupt: an ascii PCD holds non-text bytes".to_string())?;
    let columns: Vec<usize> = fields
        .iter()
        .scan(0, |at, f| {
            let here = *at;
            *at += f.count;
            Some(here)
        })
        .collect();
    let width: usize = fields.iter().map(|f| f.count).sum();
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let mut out = Vec::with_capacity(n.min(1 << 24) as usize);
    for k in 0..n {
        let line = lines
            .next()
            .ok_or_else(|| format!("truncated: the header promises {n} points, the data ends after {k}"))?;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        if words.len() != width {
            return Err(format!("corrupt: point {k} has {} values, the header {width}", words.len()));
        }
        let mut p = [0.0; 3];
        for (slot, &i) in p.iter_mut().zip(&xyz) {
            let word = words[columns[i]];
            *slot = match word.parse::<f64>() {
                Ok(v) => v,
                Err(_) if word.eq_ignore_ascii_case("nan") => f64::NAN,
                Err(_) => return Err(format!("corrupt: point {k} has {word:?} for a number")),
            };
        }
        out.push(p);
    }
    Ok(out)
}

/// `DATA binary_compressed`: u32 compressed size, u32 uncompressed size, then LZF data holding
/// every field's values for all points, field after field.
fn compressed(data: &[u8], fields: &[Field], xyz: [usize; 3], n: usize) -> Result<Vec<[f64; 3]>, String> {
    if data.len() < 8 {
        return Err("truncated: binary_compressed data without its two sizes".into());
    }
    let size = |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
    let (packed, unpacked) = (size(&data[0..4]), size(&data[4..8]));
    let body = data
        .get(8..8 + packed)
        .ok_or_else(|| format!("truncated: {packed} compressed bytes promised, {} in the file", data.len() - 8))?;
    let record: usize = fields.iter().map(|f| f.kind.size() * f.count).sum();
    if record.checked_mul(n) != Some(unpacked) {
        return Err(format!("corrupt: {unpacked} uncompressed bytes is not {n} points of {record} bytes"));
    }
    let raw = lzf(body, unpacked)?;
    let mut starts = Vec::with_capacity(fields.len());
    let mut at = 0;
    for f in fields {
        starts.push(at);
        at += f.kind.size() * f.count * n;
    }
    Ok((0..n)
        .map(|k| {
            xyz.map(|i| {
                let f = &fields[i];
                let s = starts[i] + k * f.kind.size() * f.count;
                f.kind.value(&raw[s..s + f.kind.size()], true)
            })
        })
        .collect())
}

/// LZF decompression to exactly `size` bytes.
fn lzf(input: &[u8], size: usize) -> Result<Vec<u8>, String> {
    let corrupt = || "corrupt: the LZF-compressed data does not decode".to_string();
    let mut out: Vec<u8> = Vec::with_capacity(size);
    let mut i = 0;
    while i < input.len() {
        let control = input[i] as usize;
        i += 1;
        if control < 32 {
            let run = control + 1;
            let literal = input.get(i..i + run).ok_or_else(corrupt)?;
            out.extend_from_slice(literal);
            i += run;
        } else {
            let mut length = control >> 5;
            if length == 7 {
                length += *input.get(i).ok_or_else(corrupt)? as usize;
                i += 1;
            }
            let back = ((control & 0x1f) << 8) + *input.get(i).ok_or_else(corrupt)? as usize + 1;
            i += 1;
            let from = out.len().checked_sub(back).ok_or_else(corrupt)?;
            for j in 0..length + 2 {
                let b = out[from + j];
                out.push(b);
            }
        }
        if out.len() > size {
            return Err(corrupt());
        }
    }
    if out.len() != size {
        return Err(format!("truncated: the LZF data decodes to {} bytes, not {size}", out.len()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(data: &str, n: usize) -> String {
        format!(
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 8 1\n\
             TYPE F F F U\nCOUNT 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
        )
    }

    #[test]
    fn ascii_binary_and_compressed_give_the_same_points() {
        let points = [[0.5f32, -1.25, 3.0], [1e3, 2.0, -0.125]];
        let mut ascii = header("ascii", 2);
        let mut binary = header("binary", 2).into_bytes();
        for p in &points {
            ascii.push_str(&format!("{} {} {} 9\n", p[0], p[1], p[2]));
            binary.extend(p[0].to_le_bytes());
            binary.extend(p[1].to_le_bytes());
            binary.extend((p[2] as f64).to_le_bytes());
            binary.push(9);
        }
        // Field-major, stored as LZF literals (a valid, if uncompressed, LZF stream).
        let mut columns = Vec::new();
        columns.extend(points.iter().flat_map(|p| p[0].to_le_bytes()));
        columns.extend(points.iter().flat_map(|p| p[1].to_le_bytes()));
        columns.extend(points.iter().flat_map(|p| (p[2] as f64).to_le_bytes()));
        columns.extend([9u8, 9]);
        let mut lzf = Vec::new();
        for chunk in columns.chunks(32) {
            lzf.push((chunk.len() - 1) as u8);
            lzf.extend(chunk);
        }
        let mut compressed = header("binary_compressed", 2).into_bytes();
        compressed.extend((lzf.len() as u32).to_le_bytes());
        compressed.extend((columns.len() as u32).to_le_bytes());
        compressed.extend(&lzf);
        let want: Vec<[f64; 3]> = points.iter().map(|p| p.map(f64::from)).collect();
        assert_eq!(read(ascii.as_bytes()).unwrap(), want);
        assert_eq!(read(&binary).unwrap(), want);
        assert_eq!(read(&compressed).unwrap(), want);
        binary.pop();
        assert!(read(&binary).unwrap_err().starts_with("truncated"));
        assert!(
            read(b"VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 0\nDATA ascii\n").unwrap_err().contains("`z`")
        );
    }

    #[test]
    fn lzf_back_references_repeat_earlier_bytes() {
        // "ab" literally, then a back-reference of length 4 (2 + 2) at distance 2: "ababab".
        assert_eq!(lzf(&[1, b'a', b'b', 2 << 5, 1], 6).unwrap(), b"ababab");
        assert!(lzf(&[2 << 5, 5], 4).is_err());
    }
}
