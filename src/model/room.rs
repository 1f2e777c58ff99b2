//! The room a plan flies in (`[workspace]`): an axis-aligned box in `D` dimensions, what is left
//! of it for the centre of a body of radius r, the distance of a point to its walls, and its walls
//! as boxes. (What is measured on a path against it is `body`'s.)

use crate::model::aabb::Aabb;

/// `[workspace]`: the box `min` ≤ p ≤ `max` the body stays inside, `min < max` on every axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace<const D: usize> {
    pub min: [f64; D],
    pub max: [f64; D],
}

impl<const D: usize> Workspace<D> {
    /// The box the centre of a body of radius `r` stays inside: the workspace shrunk by r on
    /// every side (`None` when that leaves nothing: some side is shorter than 2r).
    pub fn for_centre(&self, r: f64) -> Option<Aabb<D>> {
        let b = Aabb { min: self.min.map(|c| c + r), max: self.max.map(|c| c - r) };
        (0..D).all(|i| b.min[i] <= b.max[i]).then_some(b)
    }

    /// The distance from `p` to the nearest wall (the smallest of p_i − min_i and max_i − p_i
    /// over the axes): positive inside, negative outside.
    pub fn wall_distance(&self, p: [f64; D]) -> f64 {
        (0..D).map(|i| (p[i] - self.min[i]).min(self.max[i] - p[i])).fold(f64::INFINITY, f64::min)
    }

    /// The walls as boxes around the workspace, `thickness` thick, overlapping at the edges (so
    /// their union is a closed shell): what the route search treats as obstacles.
    pub fn walls(&self, thickness: f64) -> Vec<Aabb<D>> {
        let (outer_min, outer_max) = (self.min.map(|c| c - thickness), self.max.map(|c| c + thickness));
        let mut out = Vec::with_capacity(2 * D);
        for i in 0..D {
            let mut low = Aabb { min: outer_min, max: outer_max };
            low.max[i] = self.min[i];
            let mut high = Aabb { min: outer_min, max: outer_max };
            high.min[i] = self.max[i];
            out.push(low);
            out.push(high);
        }
        out
    }
}
