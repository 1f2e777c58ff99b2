//! Occupied cells of a regular grid (an occupancy map's pixels, a point cloud's voxels) merged
//! into few axis-aligned boxes whose union is exactly the occupied set, in any dimension `D`.
//!
//! Cells are integer coordinates `[i64; D]`; cell `c` is the box `origin + c·resolution` to
//! `origin + (c + 1)·resolution`. [`merge`] is the greedy maximal-box cover: the occupied cells
//! are visited in lexicographic order (the last axis slowest); a cell not yet covered starts a
//! box, which grows along axis 0 while the next cell is occupied and uncovered, then along axis 1
//! while the whole next row is, and so on. Every cell of a box is occupied, every occupied cell
//! ends up in exactly one box: the boxes are disjoint and their union is the occupied set, no
//! more, no less. Corners are computed as `origin + index·resolution` from the integer bounds, so
//! two boxes that touch share their face bit for bit.

use std::collections::HashMap;

/// A box of cells: `lo` to `hi` exclusive on every axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellBox<const D: usize> {
    pub lo: [i64; D],
    pub hi: [i64; D],
}

impl<const D: usize> CellBox<D> {
    /// Cells in the box.
    pub fn cells(&self) -> u64 {
        (0..D).map(|a| (self.hi[a] - self.lo[a]) as u64).product()
    }

    /// Whether the box holds cell `c`.
    pub fn contains(&self, c: &[i64; D]) -> bool {
        (0..D).all(|a| self.lo[a] <= c[a] && c[a] < self.hi[a])
    }

    /// The box's corners in metres on a grid of `resolution` whose cell 0 starts at `origin`.
    pub fn corners(&self, origin: [f64; D], resolution: f64) -> ([f64; D], [f64; D]) {
        let at = |i: i64, a: usize| origin[a] + i as f64 * resolution;
        (std::array::from_fn(|a| at(self.lo[a], a)), std::array::from_fn(|a| at(self.hi[a], a)))
    }
}

/// Lexicographic order with the last axis most significant (the order cells are visited in).
fn visit_order<const D: usize>(a: &[i64; D], b: &[i64; D]) -> std::cmp::Ordering {
    for axis in (0..D).rev() {
        match a[axis].cmp(&b[axis]) {
            std::cmp::Ordering::Equal => continue,
            other => return other,
        }
    }
    std::cmp::Ordering::Equal
}

/// The greedy maximal-box cover of a set of occupied cells (duplicates allowed): disjoint boxes
/// whose union is exactly the set, in the order their first cell is visited.
pub fn merge<const D: usize>(cells: impl IntoIterator<Item = [i64; D]>) -> Vec<CellBox<D>> {
    // false: occupied and not yet covered; true: covered by a box made.
    let mut state: HashMap<[i64; D], bool> = HashMap::new();
    for c in cells {
        state.insert(c, false);
    }
    let mut order: Vec<[i64; D]> = state.keys().copied().collect();
    order.sort_unstable_by(visit_order);
    let mut boxes = Vec::new();
    for first in order {
        if state[&first] {
            continue;
        }
        let mut b = CellBox { lo: first, hi: first.map(|i| i + 1) };
        for axis in 0..D {
            // Grow along `axis` while the whole next layer is occupied and uncovered.
            loop {
                let mut layer = b;
                layer.lo[axis] = b.hi[axis];
                layer.hi[axis] = b.hi[axis] + 1;
                if !all_free_to_take(&state, &layer) {
                    break;
                }
                b.hi[axis] += 1;
            }
        }
        mark(&mut state, &b);
        boxes.push(b);
    }
    boxes
}

/// Calls `f` on every cell of `b`.
fn for_each_cell<const D: usize>(b: &CellBox<D>, mut f: impl FnMut(&[i64; D]) -> bool) -> bool {
    if (0..D).any(|a| b.hi[a] <= b.lo[a]) {
        return true;
    }
    let mut c = b.lo;
    loop {
        if !f(&c) {
            return false;
        }
        let mut axis = 0;
        loop {
            c[axis] += 1;
            if c[axis] < b.hi[axis] {
                break;
            }
            c[axis] = b.lo[axis];
            axis += 1;
            if axis == D {
                return true;
            }
        }
    }
}

fn all_free_to_take<const D: usize>(state: &HashMap<[i64; D], bool>, b: &CellBox<D>) -> bool {
    for_each_cell(b, |c| state.get(c) == Some(&false))
}

fn mark<const D: usize>(state: &mut HashMap<[i64; D], bool>, b: &CellBox<D>) {
    for_each_cell(b, |c| {
        state.insert(*c, true);
        true
    });
}

/// The cell of a point on a grid of `resolution` whose cell 0 starts at `origin`:
/// `floor((p − origin)/resolution)` per axis, or `None` for a non-finite point or one whose
/// index does not fit in an `i64`.
pub fn cell_of<const D: usize>(p: [f64; D], origin: [f64; D], resolution: f64) -> Option<[i64; D]> {
    let mut c = [0i64; D];
    for a in 0..D {
        let i = ((p[a] - origin[a]) / resolution).floor();
        if !i.is_finite() || i.abs() > (1i64 << 52) as f64 {
            return None;
        }
        c[a] = i as i64;
    }
    Some(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_block_is_one_box_and_an_l_two() {
        let block: Vec<[i64; 3]> =
            (0..4).flat_map(|x| (0..3).flat_map(move |y| (0..2).map(move |z| [x, y, z]))).collect();
        assert_eq!(merge(block), [CellBox { lo: [0, 0, 0], hi: [4, 3, 2] }]);
        let l = [[0, 0], [1, 0], [2, 0], [0, 1], [0, 2]];
        let boxes = merge(l);
        assert_eq!(boxes, [CellBox { lo: [0, 0], hi: [3, 1] }, CellBox { lo: [0, 1], hi: [1, 3] }]);
        assert_eq!(merge(Vec::<[i64; 2]>::new()), []);
    }

    #[test]
    fn corners_are_origin_plus_index_times_resolution() {
        let b = CellBox { lo: [-2, 3], hi: [1, 4] };
        assert_eq!(b.corners([1.0, -1.0], 0.5), ([0.0, 0.5], [1.5, 1.0]));
        assert_eq!(b.cells(), 3);
        assert_eq!(cell_of([0.24, -0.01], [0.0, 0.0], 0.1), Some([2, -1]));
        assert_eq!(cell_of([f64::NAN, 0.0], [0.0, 0.0], 0.1), None);
    }
}
