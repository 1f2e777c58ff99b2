//! `[map]`: obstacles from the maps users have. A ROS map_server occupancy grid (YAML + PGM/PNG)
//! for a 2D plan, a point cloud (`.ply`, `.pcd`) voxelised at `map.resolution` for a 3D one; the
//! occupied cells are merged into few boxes covering exactly the occupied set
//! (`model::voxels::merge`) and added to the config's `[[obstacles]]`. This module owns the
//! `[map]` keys, the dispatch on the file's kind and the errors; `ros`, `ply` and `pcd` parse.

mod image;
mod pcd;
mod ply;
mod ros;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::model::aabb::Aabb;
use crate::model::voxels::{CellBox, cell_of, merge};

/// `[map]` as written in the config.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMap {
    /// The map file, relative to the config's directory.
    pub file: PathBuf,
    /// A point cloud's voxel size, m (an occupancy grid's YAML gives its own).
    pub resolution: Option<f64>,
    pub crop_min: Option<Vec<f64>>,
    pub crop_max: Option<Vec<f64>>,
    /// `"occupied"` (the default) or `"free"`: what an occupancy grid's unknown cells are.
    pub unknown: Option<String>,
}

/// A bad `[map]`: the key to name and what is wrong (the file is named in the message).
#[derive(Debug, Clone, PartialEq)]
pub struct MapError {
    pub key: String,
    pub message: String,
}

fn bad(key: &str, message: impl Into<String>) -> MapError {
    MapError { key: key.to_string(), message: message.into() }
}

/// What the summary's `map` object reports of the map read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapInfo {
    /// The map file as read (the config's directory joined to `map.file`).
    #[serde(serialize_with = "crate::io::json::lossy_path")]
    pub file: PathBuf,
    /// `"occupancy-grid"` or `"point-cloud"`.
    pub kind: &'static str,
    /// The cell (grid) or voxel (cloud) size, m.
    pub resolution: f64,
    /// Cells in the grid (width × height); `null` for a cloud.
    pub cells_read: Option<u64>,
    /// Points in the cloud (those with a non-finite coordinate included); `null` for a grid.
    pub points_read: Option<u64>,
    /// Of a grid, the cells that were unknown (counted as occupied unless `map.unknown = "free"`).
    pub unknown_cells: Option<u64>,
    /// Occupied cells or voxels kept (inside the crop), each covered by exactly one box.
    pub occupied_cells: u64,
    /// Boxes the occupied cells were merged into (appended to `[[obstacles]]`).
    pub boxes: usize,
}

/// A map read: its boxes (to append to the obstacles) and what the summary says of it.
#[derive(Debug, Clone)]
pub struct Map<const D: usize> {
    pub boxes: Vec<Aabb<D>>,
    pub info: MapInfo,
}

/// The largest map file read, bytes (a LiDAR cloud of 40 million points in binary).
pub const MAX_MAP_BYTES: u64 = 1 << 30;

/// Reads `[map]` for a `D`-dimensional plan; `base` is the config's directory. `room` is how many
/// more boxes the problem accepts (what the merged map may add).
pub fn load<const D: usize>(base: &Path, raw: &RawMap, room: usize) -> Result<Map<D>, MapError> {
    let path = if raw.file.is_relative() { base.join(&raw.file) } else { raw.file.clone() };
    let shown = path.display().to_string();
    let extension = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    let grid = match extension.as_str() {
        "yaml" | "yml" => true,
        "ply" | "pcd" => false,
        _ => {
            return Err(bad(
                "map.file",
                format!(
                    "{shown}: not a map plan reads: give a ROS map_server .yaml (2D plans) or a .ply or .pcd point \
                     cloud (3D plans)"
                ),
            ));
        }
    };
    let this =
        if D == 2 { "a 2D plan (start.position has 2 numbers)" } else { "a 3D plan (start.position has 3 numbers)" };
    if grid && D != 2 {
        return Err(bad(
            "map.file",
            format!("{shown} is a 2D occupancy grid, but this is {this}: give a .ply or .pcd point cloud"),
        ));
    }
    if !grid && D != 3 {
        return Err(bad(
            "map.file",
            format!("{shown} is a 3D point cloud, but this is {this}: give a ROS map_server .yaml occupancy grid"),
        ));
    }
    let crop = crop::<D>(raw)?;
    let unknown_occupied = match raw.unknown.as_deref() {
        None | Some("occupied") => true,
        Some("free") => false,
        Some(other) => {
            return Err(bad(
                "map.unknown",
                format!("\"{other}\" is not allowed; use \"occupied\" (the default) or \"free\""),
            ));
        }
    };
    let bytes = read(&path, &shown)?;
    let (cells, origin, resolution, mut info) = if grid {
        if let Some(r) = raw.resolution {
            return Err(bad(
                "map.resolution",
                format!(
                    "{r} is not used: an occupancy grid's cell size is the `resolution` of its YAML ({shown}); \
                     remove the key"
                ),
            ));
        }
        let grid = ros::read(&path, &bytes).map_err(|m| bad("map.file", format!("{shown}: {m}")))?;
        let crop2 = crop.map(|(lo, hi)| ([lo[0], lo[1]], [hi[0], hi[1]]));
        let (cells, unknown) = grid.occupied(unknown_occupied, crop2.as_ref());
        let info = MapInfo {
            file: path.clone(),
            kind: "occupancy-grid",
            resolution: grid.resolution,
            cells_read: Some(grid.width as u64 * grid.height as u64),
            points_read: None,
            unknown_cells: Some(unknown),
            occupied_cells: 0,
            boxes: 0,
        };
        let mut origin = [0.0; D];
        origin[..2].copy_from_slice(&grid.origin);
        let cells: Vec<[i64; D]> =
            cells.into_iter().map(|c| std::array::from_fn(|a| if a < 2 { c[a] } else { 0 })).collect();
        (cells, origin, grid.resolution, info)
    } else {
        if raw.unknown.is_some() {
            return Err(bad(
                "map.unknown",
                format!("applies to occupancy grids' unknown cells; a point cloud ({shown}) has none: remove the key"),
            ));
        }
        let resolution = match raw.resolution {
            None => {
                return Err(bad(
                    "map.resolution",
                    format!("is missing: a point cloud ({shown}) needs the voxel size in metres, e.g. 0.1"),
                ));
            }
            Some(r) if !(r.is_finite() && r > 0.0) => {
                return Err(bad(
                    "map.resolution",
                    format!("{r} is out of range; it must be a voxel size in metres > 0"),
                ));
            }
            Some(r) => r,
        };
        let points = if extension == "ply" { ply::read(&bytes) } else { pcd::read(&bytes) }
            .map_err(|m| bad("map.file", format!("{shown}: {m}")))?;
        let origin = [0.0; D];
        let mut cells = Vec::with_capacity(points.len());
        for p in &points {
            let p: [f64; D] = std::array::from_fn(|a| p[a]);
            if let Some(c) = &crop
                && !(0..D).all(|a| c.0[a] <= p[a] && p[a] <= c.1[a])
            {
                continue;
            }
            if let Some(c) = cell_of(p, origin, resolution) {
                cells.push(c);
            }
        }
        let info = MapInfo {
            file: path.clone(),
            kind: "point-cloud",
            resolution,
            cells_read: None,
            points_read: Some(points.len() as u64),
            unknown_cells: None,
            occupied_cells: 0,
            boxes: 0,
        };
        (cells, origin, resolution, info)
    };
    let merged: Vec<CellBox<D>> = merge(cells);
    info.occupied_cells = merged.iter().map(CellBox::cells).sum();
    info.boxes = merged.len();
    if merged.len() > room {
        return Err(bad(
            "map.file",
            format!(
                "{shown}: its {} occupied cells merge into {} boxes, more than the {room} the problem can still take; \
                 crop it (map.crop_min, map.crop_max) or use a coarser resolution",
                info.occupied_cells,
                merged.len()
            ),
        ));
    }
    let boxes = merged
        .iter()
        .map(|b| {
            let (min, max) = b.corners(origin, resolution);
            Aabb { min, max }
        })
        .collect();
    Ok(Map { boxes, info })
}

/// `map.crop_min` and `map.crop_max`: both or neither, `D` finite numbers each, min < max.
/// A crop box's lower and upper corners.
type Crop<const D: usize> = ([f64; D], [f64; D]);

fn crop<const D: usize>(raw: &RawMap) -> Result<Option<Crop<D>>, MapError> {
    let vector = |key: &str, v: &Vec<f64>| -> Result<[f64; D], MapError> {
        let a: [f64; D] = v.as_slice().try_into().map_err(|_| {
            bad(key, format!("has {} numbers; it must be an array of {D}, one per axis of the plan", v.len()))
        })?;
        if let Some(x) = a.iter().find(|x| !x.is_finite()) {
            return Err(bad(key, format!("{x} is not a finite number")));
        }
        Ok(a)
    };
    match (&raw.crop_min, &raw.crop_max) {
        (None, None) => Ok(None),
        (Some(_), None) => Err(bad("map.crop_max", "is missing: map.crop_min and map.crop_max go together")),
        (None, Some(_)) => Err(bad("map.crop_min", "is missing: map.crop_min and map.crop_max go together")),
        (Some(lo), Some(hi)) => {
            let (lo, hi) = (vector("map.crop_min", lo)?, vector("map.crop_max", hi)?);
            if !(0..D).all(|a| lo[a] < hi[a]) {
                return Err(bad("map.crop_max", format!("{hi:?} must be above map.crop_min {lo:?} on every axis")));
            }
            Ok(Some((lo, hi)))
        }
    }
}

/// The bytes of a map file (bounded), or what stopped them being read.
fn read(path: &Path, shown: &str) -> Result<Vec<u8>, MapError> {
    let meta = std::fs::metadata(path).map_err(|e| bad("map.file", format!("{shown}: cannot read it: {e}")))?;
    if meta.is_dir() {
        return Err(bad("map.file", format!("{shown} is a directory, not a map file")));
    }
    match crate::io::output::read_bounded(path, MAX_MAP_BYTES) {
        Ok(Some(bytes)) => Ok(bytes),
        Ok(None) => Err(bad("map.file", format!("{shown} is larger than {MAX_MAP_BYTES} bytes"))),
        Err(e) => Err(bad("map.file", format!("{shown}: cannot read it: {e}"))),
    }
}

/// A cursor over a file's bytes for the binary readers: every read names what it was reading
/// when the data ran out.
pub(super) struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    pub(super) fn new(data: &'a [u8]) -> Self {
        Bytes { data, at: 0 }
    }

    pub(super) fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n)?;
        let out = self.data.get(self.at..end)?;
        self.at = end;
        Some(out)
    }

    /// One header line (up to `\n`, without it and a `\r`), or `None` at the end of the data.
    pub(super) fn line(&mut self) -> Option<&'a str> {
        let rest = self.data.get(self.at..)?;
        if rest.is_empty() {
            return None;
        }
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        self.at += (end + 1).min(rest.len());
        let line = &rest[..end];
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        Some(std::str::from_utf8(line).unwrap_or("\u{fffd}"))
    }

    pub(super) fn rest(&self) -> &'a [u8] {
        &self.data[self.at.min(self.data.len())..]
    }
}

/// A scalar type of a binary point cloud field (PLY and PCD share them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Scalar {
    pub(super) fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::I64 | Scalar::U64 | Scalar::F64 => 8,
        }
    }

    /// The value of `bytes` (`size()` of them), little- or big-endian.
    pub(super) fn value(self, bytes: &[u8], little: bool) -> f64 {
        macro_rules! num {
            ($t:ty) => {{
                let a: [u8; std::mem::size_of::<$t>()] = bytes.try_into().expect("size() bytes");
                (if little { <$t>::from_le_bytes(a) } else { <$t>::from_be_bytes(a) }) as f64
            }};
        }
        match self {
            Scalar::I8 => num!(i8),
            Scalar::U8 => num!(u8),
            Scalar::I16 => num!(i16),
            Scalar::U16 => num!(u16),
            Scalar::I32 => num!(i32),
            Scalar::U32 => num!(u32),
            Scalar::I64 => num!(i64),
            Scalar::U64 => num!(u64),
            Scalar::F32 => num!(f32),
            Scalar::F64 => num!(f64),
        }
    }
}
