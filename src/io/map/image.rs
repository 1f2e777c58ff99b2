//! The images an occupancy grid is stored in: PGM (`P2` text, `P5` binary, 8 or 16 bits) and
//! PNG (through the `png` crate), read into one grey level 0–255 per pixel, row 0 at the top,
//! as map_server reads them (the mean of the colour channels; a pixel that is not fully opaque
//! is marked, map_server's `alpha < 1`).

/// An image as grey levels, row-major from the top-left pixel.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Grey {
    pub width: usize,
    pub height: usize,
    /// 0 (black) to 255 (white), `width × height` of them.
    pub levels: Vec<f64>,
    /// Per pixel, whether it is not fully opaque (only a PNG with alpha has such pixels).
    pub translucent: Option<Vec<bool>>,
}

/// Most pixels an image may have (a 40 000 × 25 000 grid).
const MAX_PIXELS: usize = 1_000_000_000;

/// Reads a PGM or PNG by its first bytes.
pub(super) fn read(bytes: &[u8]) -> Result<Grey, String> {
    if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
        pgm(bytes)
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        png(bytes)
    } else if bytes.is_empty() {
        Err("is empty: not a PGM or PNG image".into())
    } else {
        Err("is not a PGM (P2, P5) or PNG image: its first bytes are neither `P2`/`P5` nor the PNG signature".into())
    }
}

/// Splits a PGM header into its four fields (magic, width, height, maxval), skipping comments,
/// and returns the offset just past the single whitespace byte that ends the header.
fn pgm_header(bytes: &[u8]) -> Result<([u64; 3], usize), String> {
    let mut fields = Vec::with_capacity(3);
    let mut i = 2;
    while fields.len() < 3 {
        match bytes.get(i) {
            None => return Err("truncated: the PGM header ends before width, height and maxval".into()),
            Some(b'#') => {
                while bytes.get(i).is_some_and(|&b| b != b'\n') {
                    i += 1;
                }
            }
            Some(b) if b.is_ascii_whitespace() => i += 1,
            Some(b) if b.is_ascii_digit() => {
                let start = i;
                while bytes.get(i).is_some_and(u8::is_ascii_digit) {
                    i += 1;
                }
                let text = std::str::from_utf8(&bytes[start..i]).expect("digits");
                let n: u64 = text.parse().map_err(|_| format!("corrupt PGM header: {text} is too large"))?;
                fields.push(n);
            }
            Some(&b) => {
                return Err(format!(
                    "corrupt PGM header: byte {:?} where width, height and maxval should be",
                    char::from(b)
                ));
            }
        }
    }
    match bytes.get(i) {
        Some(b) if b.is_ascii_whitespace() => Ok(([fields[0], fields[1], fields[2]], i + 1)),
        None => Ok(([fields[0], fields[1], fields[2]], i)),
        Some(_) => Err("corrupt PGM header: no whitespace after maxval".into()),
    }
}

fn pgm(bytes: &[u8]) -> Result<Grey, String> {
    let binary = bytes.starts_with(b"P5");
    if !bytes.get(2).is_some_and(u8::is_ascii_whitespace) {
        return Err("corrupt PGM header: the magic number P2/P5 is not followed by whitespace".into());
    }
    let ([width, height, maxval], data) = pgm_header(bytes)?;
    if width == 0 || height == 0 {
        return Err(format!("corrupt PGM header: the image is {width} × {height} pixels"));
    }
    if !(1..=65535).contains(&maxval) {
        return Err(format!("corrupt PGM header: maxval {maxval} is not from 1 to 65535"));
    }
    let pixels =
        width.checked_mul(height).filter(|&n| n <= MAX_PIXELS as u64).ok_or_else(|| {
            format!("the image is {width} × {height} pixels, more than the {MAX_PIXELS} a map may have")
        })? as usize;
    let mut levels = Vec::with_capacity(pixels);
    let data = &bytes[data.min(bytes.len())..];
    if binary {
        let per = if maxval < 256 { 1 } else { 2 };
        if data.len() < pixels * per {
            return Err(format!(
                "truncated: the PGM header promises {width} × {height} pixels ({} bytes), the file holds {} bytes of them",
                pixels * per,
                data.len()
            ));
        }
        for chunk in data[..pixels * per].chunks_exact(per) {
            let v = if per == 1 { chunk[0] as u64 } else { u16::from_be_bytes([chunk[0], chunk[1]]) as u64 };
            if v > maxval {
                return Err(format!("corrupt: a pixel of {v} is above the header's maxval {maxval}"));
            }
            levels.push(v as f64 * 255.0 / maxval as f64);
        }
    } else {
        let text =
            std::str::from_utf8(data).map_err(|_| "corrupt: a P2 (text) PGM holds non-text bytes".to_string())?;
        for word in text.split_ascii_whitespace() {
            if levels.len() == pixels {
                break;
            }
            let v: u64 = word.parse().map_err(|_| format!("corrupt: {word:?} is not a pixel value"))?;
            if v > maxval {
                return Err(format!("corrupt: a pixel of {v} is above the header's maxval {maxval}"));
            }
            levels.push(v as f64 * 255.0 / maxval as f64);
        }
        if levels.len() < pixels {
            return Err(format!(
                "truncated: the PGM header promises {width} × {height} = {pixels} pixels, the file holds {}",
                levels.len()
            ));
        }
    }
    Ok(Grey { width: width as usize, height: height as usize, levels, translucent: None })
}

fn png(bytes: &[u8]) -> Result<Grey, String> {
    let mut decoder = ::png::Decoder::new(std::io::Cursor::new(bytes));
    // 16-bit samples come out as 8 bits, palettes as colour, grey below 8 bits as 8.
    decoder.set_transformations(::png::Transformations::EXPAND | ::png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| format!("corrupt PNG: {e}"))?;
    let info = reader.info();
    let (width, height) = (info.width as usize, info.height as usize);
    if width.saturating_mul(height) > MAX_PIXELS {
        return Err(format!("the image is {width} × {height} pixels, more than the {MAX_PIXELS} a map may have"));
    }
    let size = reader.output_buffer_size().ok_or_else(|| "corrupt PNG: its size overflows".to_string())?;
    let mut buffer = vec![0; size];
    let frame = reader.next_frame(&mut buffer).map_err(|e| format!("corrupt or truncated PNG: {e}"))?;
    let (colour, _) = reader.output_color_type();
    let channels = colour.samples();
    let has_alpha = matches!(colour, ::png::ColorType::GrayscaleAlpha | ::png::ColorType::Rgba);
    let colours = if has_alpha { channels - 1 } else { channels };
    let mut levels = Vec::with_capacity(width * height);
    let mut translucent = has_alpha.then(|| Vec::with_capacity(width * height));
    for row in buffer[..frame.buffer_size()].chunks_exact(frame.line_size).take(height) {
        for px in row.chunks_exact(channels).take(width) {
            let sum: f64 = px[..colours].iter().map(|&c| c as f64).sum();
            levels.push(sum / colours as f64);
            if let Some(t) = translucent.as_mut() {
                t.push(px[channels - 1] < 255);
            }
        }
    }
    if levels.len() != width * height {
        return Err("truncated PNG: fewer pixels than its header says".into());
    }
    Ok(Grey { width, height, levels, translucent })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p2_and_p5_read_alike_with_comments_and_maxval_scaling() {
        let p2 = b"P2\n# a comment\n3 2\n# another\n100\n0 50 100\n100 0 25\n";
        let mut p5 = b"P5 3 2 100\n".to_vec();
        p5.extend([0u8, 50, 100, 100, 0, 25]);
        let a = read(p2).unwrap();
        let b = read(&p5).unwrap();
        assert_eq!(a, b);
        assert_eq!((a.width, a.height), (3, 2));
        assert_eq!(a.levels, [0.0, 127.5, 255.0, 255.0, 0.0, 63.75]);
        let mut p16 = b"P5 1 1 65535\n".to_vec();
        p16.extend([0xff, 0xff]);
        assert_eq!(read(&p16).unwrap().levels, [255.0]);
    }

    #[test]
    fn truncated_and_corrupt_images_say_so() {
        assert!(read(b"P5 3 2 255\n\x00\x00").unwrap_err().starts_with("truncated"));
        assert!(read(b"P2 3 2 255\n1 2 3").unwrap_err().starts_with("truncated"));
        assert!(read(b"P5 3").unwrap_err().starts_with("truncated"));
        assert!(read(b"P5 x 2 255\n").unwrap_err().starts_with("corrupt PGM header"));
        assert!(read(b"P2 1 1 9\n10\n").unwrap_err().contains("above the header's maxval"));
        assert!(read(b"GIF89a").unwrap_err().contains("not a PGM"));
        assert!(read(b"\x89PNG\r\n\x1a\n\0\0").unwrap_err().starts_with("corrupt"));
    }
}
