//! Waypoints in any dimension: the `[[waypoints]]` a trajectory passes exactly at given knots
//! (in order), and the rule that spreads knots over the waypoints without a `step`. The legs of a
//! tour and its starting point are `model::tour`.

use crate::model::kinematics::{Point, Vector, distance};

/// A point the trajectory passes at knot `step` (1..N−1), with the velocity it passes at when
/// one is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint<const D: usize> {
    pub position: Point<D>,
    pub velocity: Option<Vector<D>>,
    pub step: usize,
}

/// Why the knots of a tour cannot be laid out.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    /// Waypoint `index`'s `step` is 0 or at least N.
    #[error("{step} is out of range; a waypoint's step must be an integer from 1 to horizon.steps − 1 = {last}")]
    OutOfRange { index: usize, step: usize, last: usize },
    /// Waypoint `index`'s `step` is not after the previous waypoint's knot.
    #[error(
        "{step} is not after the knot {previous} of the waypoint before it; waypoints are visited in order, \
         so their steps must be strictly increasing"
    )]
    NotIncreasing { index: usize, step: usize, previous: usize },
    /// Too many waypoints between two fixed knots for one knot each.
    #[error(
        "leaves no knot of its own: {count} waypoint(s) must fit strictly between knots {from} and {to}; \
         raise horizon.steps or give fewer waypoints"
    )]
    NoRoom { index: usize, count: usize, from: usize, to: usize },
}

impl StepError {
    /// The waypoint the error is about.
    pub fn index(&self) -> usize {
        match *self {
            StepError::OutOfRange { index, .. }
            | StepError::NotIncreasing { index, .. }
            | StepError::NoRoom { index, .. } => index,
        }
    }
}

/// The knot of each waypoint of a tour start → `positions` → goal over `steps` intervals: a given
/// step (`steps_given[i]`) is kept; the waypoints without one between two fixed knots (the
/// start's 0, a given step, the goal's N) are placed by straight-line distance along the tour,
/// k = round(k_a + (k_b − k_a)·s/L) with s the distance from the fixed point a through the
/// waypoints in between and L the distance to b (evenly by index when L = 0), then moved the
/// least so that every knot is at least one after the one before (a forward then a backward
/// pass). Errors name the first waypoint that cannot be placed.
pub fn resolve_steps<const D: usize>(
    start: Point<D>,
    goal: Point<D>,
    positions: &[Point<D>],
    steps_given: &[Option<usize>],
    steps: usize,
) -> Result<Vec<usize>, StepError> {
    assert_eq!(positions.len(), steps_given.len());
    let last = steps.saturating_sub(1);
    let mut previous = 0;
    for (index, given) in steps_given.iter().enumerate() {
        if let Some(step) = *given {
            if step == 0 || step >= steps {
                return Err(StepError::OutOfRange { index, step, last });
            }
            if step <= previous {
                return Err(StepError::NotIncreasing { index, step, previous });
            }
            previous = step;
        }
    }
    // Fixed anchors: (index into the tour's points, knot); tour point 0 is the start, i + 1 is
    // waypoint i, m + 1 the goal.
    let m = positions.len();
    let point = |t: usize| {
        if t == 0 {
            start
        } else if t == m + 1 {
            goal
        } else {
            positions[t - 1]
        }
    };
    let mut anchors = vec![(0, 0)];
    anchors.extend(steps_given.iter().enumerate().filter_map(|(i, s)| s.map(|s| (i + 1, s))));
    anchors.push((m + 1, steps));
    let mut knots: Vec<usize> = vec![0; m];
    for pair in anchors.windows(2) {
        let ((ta, ka), (tb, kb)) = (pair[0], pair[1]);
        if tb + 1 < m + 2 {
            knots[tb - 1] = kb;
        }
        let free = tb - ta - 1;
        if free == 0 {
            continue;
        }
        if kb - ka < free + 1 {
            return Err(StepError::NoRoom { index: ta, count: free, from: ka, to: kb });
        }
        let mut along = vec![0.0; free + 2];
        for t in ta + 1..=tb {
            along[t - ta] = along[t - ta - 1] + distance(point(t), point(t - 1));
        }
        let total = along[free + 1];
        let span = (kb - ka) as f64;
        let mut placed: Vec<usize> = (1..=free)
            .map(|j| {
                let f = if total > 0.0 { along[j] / total } else { j as f64 / (free + 1) as f64 };
                ka + (f * span).round() as usize
            })
            .collect();
        for j in 0..free {
            let floor = if j == 0 { ka + 1 } else { placed[j - 1] + 1 };
            placed[j] = placed[j].max(floor);
        }
        for j in (0..free).rev() {
            let ceiling = if j + 1 == free { kb - 1 } else { placed[j + 1] - 1 };
            placed[j] = placed[j].min(ceiling);
        }
        for (j, k) in placed.into_iter().enumerate() {
            knots[ta + j] = k;
        }
    }
    Ok(knots)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_without_a_given_knot_follow_the_straight_line_distance() {
        // Start (0,0), goal (10,0), N = 10: waypoints at x = 2 and x = 7 go to knots 2 and 7.
        let got = resolve_steps([0.0, 0.0], [10.0, 0.0], &[[2.0, 0.0], [7.0, 0.0]], &[None, None], 10);
        assert_eq!(got, Ok(vec![2, 7]));
        // A given knot splits the tour: between it (5) and the goal (10), x = 8 of 5..10 m → 5 + 3.
        let got = resolve_steps([0.0, 0.0], [10.0, 0.0], &[[5.0, 0.0], [8.0, 0.0]], &[Some(5), None], 10);
        assert_eq!(got, Ok(vec![5, 8]));
        // Coincident points still get distinct knots.
        let got = resolve_steps([0.0; 3], [0.0; 3], &[[0.0; 3]; 3], &[None; 3], 4);
        assert_eq!(got, Ok(vec![1, 2, 3]));
        let got = resolve_steps([0.0, 0.0], [10.0, 0.0], &[[0.1, 0.0], [0.2, 0.0]], &[None, None], 10);
        assert_eq!(got, Ok(vec![1, 2]));
    }

    #[test]
    fn impossible_knots_name_the_waypoint() {
        let p = [[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        let bad = |given: [Option<usize>; 3], n| resolve_steps([0.0, 0.0], [4.0, 0.0], &p, &given, n).unwrap_err();
        assert_eq!(bad([None, Some(0), None], 10).index(), 1);
        assert_eq!(bad([None, None, Some(10)], 10).index(), 2);
        assert_eq!(bad([Some(5), Some(5), None], 10).index(), 1);
        assert_eq!(bad([Some(6), None, Some(4)], 10).index(), 2);
        assert!(matches!(bad([None, None, None], 3), StepError::NoRoom { .. }));
    }
}
