//! PLY point clouds (`ascii 1.0`, `binary_little_endian 1.0`, `binary_big_endian 1.0`): the
//! `x`, `y`, `z` of the `vertex` element; elements before it (with list properties too) are read
//! past, elements after it are not read.

use super::{Bytes, Scalar};

fn scalar(name: &str) -> Option<Scalar> {
    Some(match name {
        "char" | "int8" => Scalar::I8,
        "uchar" | "uint8" => Scalar::U8,
        "short" | "int16" => Scalar::I16,
        "ushort" | "uint16" => Scalar::U16,
        "int" | "int32" => Scalar::I32,
        "uint" | "uint32" => Scalar::U32,
        "float" | "float32" => Scalar::F32,
        "double" | "float64" => Scalar::F64,
        _ => return None,
    })
}

#[derive(Debug, Clone)]
enum Property {
    Scalar { name: String, kind: Scalar },
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Binary { little: bool },
}

/// The points of a PLY file's `vertex` element.
pub(super) fn read(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    let mut input = Bytes::new(bytes);
    if input.line() != Some("ply") {
        return Err("corrupt PLY header: the file does not start with the line `ply`".into());
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(line) = input.line() else {
            return Err("truncated: the PLY header has no `end_header` line".into());
        };
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words.as_slice() {
            ["end_header"] => break,
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, version] => {
                if *version != "1.0" {
                    return Err(format!("corrupt PLY header: format version {version} (1.0 is read)"));
                }
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Binary { little: true },
                    "binary_big_endian" => Format::Binary { little: false },
                    other => return Err(format!("corrupt PLY header: unknown format {other:?}")),
                });
            }
            ["element", name, count] => {
                let count = count.parse().map_err(|_| format!("corrupt PLY header: element count {count:?}"))?;
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            ["property", "list", count, item, _name] => {
                let (Some(count), Some(item)) = (scalar(count), scalar(item)) else {
                    return Err(format!("corrupt PLY header: unknown type in {line:?}"));
                };
                let element = elements.last_mut().ok_or("corrupt PLY header: a property before any element")?;
                element.properties.push(Property::List { count, item });
            }
            ["property", kind, name] => {
                let kind = scalar(kind).ok_or_else(|| format!("corrupt PLY header: unknown type {kind:?}"))?;
                let element = elements.last_mut().ok_or("corrupt PLY header: a property before any element")?;
                element.properties.push(Property::Scalar { name: name.to_string(), kind });
            }
            _ => return Err(format!("corrupt PLY header: cannot read the line {line:?}")),
        }
    }
    let format = format.ok_or("corrupt PLY header: no `format` line")?;
    let Some(at) = elements.iter().position(|e| e.name == "vertex") else {
        return Err("corrupt PLY header: no `element vertex`".into());
    };
    let vertex = &elements[at];
    let axis = |name: &str| {
        vertex
            .properties
            .iter()
            .position(|p| matches!(p, Property::Scalar { name: n, .. } if n == name))
            .ok_or_else(|| format!("corrupt PLY header: the vertex element has no `{name}` property"))
    };
    let xyz = [axis("x")?, axis("y")?, axis("z")?];
    match format {
        Format::Ascii => ascii(input.rest(), &elements[..at], vertex, xyz),
        Format::Binary { little } => binary(&mut input, &elements[..at], vertex, xyz, little),
    }
}

fn ascii(data: &[u8], before: &[Element], vertex: &Element, xyz: [usize; 3]) -> Result<Vec<[f64; 3]>, String> {
    let text = std::str::from_utf8(data).map_err(|_| "corrupt: an ascii PLY holds non-text bytes".to_string())?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    for element in before {
        for _ in 0..element.count {
            lines.next().ok_or_else(|| format!("truncated: the data ends inside element {:?}", element.name))?;
        }
    }
    let mut points = Vec::with_capacity(vertex.count.min(1 << 24) as usize);
    for n in 0..vertex.count {
        let line = lines.next().ok_or_else(|| {
            format!("truncated: the header promises {} vertices, the data ends after {n}", vertex.count)
        })?;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        let mut p = [0.0; 3];
        for (slot, &i) in p.iter_mut().zip(&xyz) {
            let word = words.get(i).ok_or_else(|| format!("corrupt: vertex {n} has {} values", words.len()))?;
            *slot = word.parse().map_err(|_| format!("corrupt: vertex {n} has {word:?} for a number"))?;
        }
        if words.len() < vertex.properties.len() {
            return Err(format!(
                "corrupt: vertex {n} has {} values, the header {}",
                words.len(),
                vertex.properties.len()
            ));
        }
        points.push(p);
    }
    Ok(points)
}

fn binary(
    input: &mut Bytes<'_>,
    before: &[Element],
    vertex: &Element,
    xyz: [usize; 3],
    little: bool,
) -> Result<Vec<[f64; 3]>, String> {
    let short = |what: &str| format!("truncated: the data ends inside {what}");
    for element in before {
        for _ in 0..element.count {
            for property in &element.properties {
                match property {
                    Property::Scalar { kind, .. } => {
                        input.take(kind.size()).ok_or_else(|| short(&format!("element {:?}", element.name)))?;
                    }
                    Property::List { count, item } => {
                        let c =
                            input.take(count.size()).ok_or_else(|| short(&format!("element {:?}", element.name)))?;
                        let c = count.value(c, little);
                        if !(c >= 0.0 && c < (1u64 << 32) as f64) {
                            return Err(format!("corrupt: a list of {c} items in element {:?}", element.name));
                        }
                        input
                            .take(c as usize * item.size())
                            .ok_or_else(|| short(&format!("element {:?}", element.name)))?;
                    }
                }
            }
        }
    }
    // The vertex element's properties are scalars with fixed offsets unless it has a list.
    let mut points = Vec::with_capacity(vertex.count.min(1 << 24) as usize);
    for n in 0..vertex.count {
        let mut p = [0.0; 3];
        for (i, property) in vertex.properties.iter().enumerate() {
            let ended =
                || format!("truncated: the header promises {} vertices, the data ends in vertex {n}", vertex.count);
            match property {
                Property::Scalar { kind, .. } => {
                    let b = input.take(kind.size()).ok_or_else(ended)?;
                    if let Some(axis) = xyz.iter().position(|&j| j == i) {
                        p[axis] = kind.value(b, little);
                    }
                }
                Property::List { count, item } => {
                    let c = count.value(input.take(count.size()).ok_or_else(ended)?, little);
                    if !(c >= 0.0 && c < (1u64 << 32) as f64) {
                        return Err(format!("corrupt: a list of {c} items in vertex {n}"));
                    }
                    input.take(c as usize * item.size()).ok_or_else(ended)?;
                }
            }
        }
        points.push(p);
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(format: &str, n: usize) -> String {
        format!(
            "ply\nformat {format} 1.0\ncomment made by a test\nelement vertex {n}\nproperty float x\nproperty float y\n\
             property double z\nproperty uchar red\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
        )
    }

    #[test]
    fn the_three_encodings_give_the_same_points() {
        let points = [[0.5f32, -1.25, 3.0], [1e3, 2.0, -0.125]];
        let mut ascii = header("ascii", 2);
        for p in &points {
            ascii.push_str(&format!("{} {} {} 7\n", p[0], p[1], p[2]));
        }
        let mut le = header("binary_little_endian", 2).into_bytes();
        let mut be = header("binary_big_endian", 2).into_bytes();
        for p in &points {
            le.extend(p[0].to_le_bytes());
            le.extend(p[1].to_le_bytes());
            le.extend((p[2] as f64).to_le_bytes());
            le.push(7);
            be.extend(p[0].to_be_bytes());
            be.extend(p[1].to_be_bytes());
            be.extend((p[2] as f64).to_be_bytes());
            be.push(7);
        }
        let want: Vec<[f64; 3]> = points.iter().map(|p| p.map(f64::from)).collect();
        assert_eq!(read(ascii.as_bytes()).unwrap(), want);
        assert_eq!(read(&le).unwrap(), want);
        assert_eq!(read(&be).unwrap(), want);
        le.truncate(le.len() - 3);
        assert!(read(&le).unwrap_err().starts_with("truncated"), "{:?}", read(&le));
        assert!(
            read(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n")
                .unwrap_err()
                .contains("no `y`")
        );
        assert!(read(b"plyx\n").unwrap_err().starts_with("corrupt PLY header"));
    }
}
