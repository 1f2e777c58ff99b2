//! `--export-crazyflie`: the plan as the Crazyswarm/Crazyflie piecewise-polynomial trajectory
//! CSV that `uploadTrajectory` loads (`[export]` settings, the checks before solving, the rows).
//!
//! The format: a header `Duration,x^0,…,x^7,y^0,…,y^7,z^0,…,z^7,yaw^0,…,yaw^7` (33 columns),
//! then one row per piece: its duration in seconds and, per axis, the 8 coefficients of a
//! polynomial in ascending powers of the time since the piece began (the loader evaluates them by
//! Horner's rule from the highest). plan's motion on interval k is exactly p_k + v_k τ + ½ u_k τ²
//! (`kinematics::position_after`), so piece k is that motion and nothing is fitted:
//! x^0 = p, x^1 = v, x^2 = a/2, x^3..x^7 = 0. With `model.input = "jerk"` the motion is the
//! cubic p + vτ + ½aτ² + ⅙jτ³ (x^3 = j/6) and with snap the quartic (x^3 = j/6, x^4 = s/24):
//! still exact, degree ≤ 4 ≤ 7. Consecutive pieces then meet with equal position, velocity and
//! acceleration (C²: the acceleration is a state, continuous by the dynamics), with snap also
//! equal jerk (C³); the first starts at `start.acceleration` and the last ends at the solved
//! x_N's (the goal's `goal.acceleration`, 0 by default, to the terminal tolerance). Axes the plan does not have (z of a 2D plan) are
//! flown at the constant `export.altitude`; yaw is the constant `export.yaw`. A 3D plan has every
//! flight axis, so its config may not set `export.altitude` (refused when validated: a key with
//! no effect). The plan comes in as its [`Piece`]s, of 2 or 3 axes.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

use crate::io::output::{csv_io_error, format_float};
use crate::io::piece_timing;
use crate::model::kinematics::{DIM, State, link_after};
use crate::model::trajectory::Trajectory;

/// Coefficients per axis and piece (degree 7 polynomials).
pub const COEFFICIENTS: usize = 8;
/// The axes of a piece: x, y, z, yaw.
pub const AXES: [&str; 4] = ["x", "y", "z", "yaw"];
/// Columns of a row: the duration and 8 coefficients for each of the 4 axes.
pub const COLUMNS: usize = 1 + COEFFICIENTS * AXES.len();
/// The space the Crazyflie flies in has three position axes.
const FLIGHT_DIM: usize = 3;
/// Pieces the Crazyflie firmware's default trajectory memory holds (4 KiB of 132-byte raw pieces).
pub const DEFAULT_MAX_PIECES: usize = 31;

const _: () = assert!(COLUMNS == 33);

/// `[export]`: how the plan is flown. Not part of the problem solved (nor of `problem_hash`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportSettings {
    /// `export.altitude`: z in metres for the axes a plan of fewer than 3 dimensions lacks.
    pub altitude: Option<f64>,
    /// `export.yaw`: the constant heading, radians.
    pub yaw: f64,
    /// `export.max_pieces`: the most pieces the vehicle's trajectory memory holds.
    pub max_pieces: usize,
}

impl Default for ExportSettings {
    fn default() -> ExportSettings {
        ExportSettings { altitude: None, yaw: 0.0, max_pieces: DEFAULT_MAX_PIECES }
    }
}

/// Why a plan cannot be exported; found before solving.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ExportError {
    #[error(
        "{config}: export.altitude is not set, and --export-crazyflie needs it to fly this {dimension}D plan: \
         set the flight height in metres in [export] (e.g. --set export.altitude=1.0)",
        config = config.display()
    )]
    MissingAltitude { config: PathBuf, dimension: usize },
    #[error(
        "--export-crazyflie: the plan has {pieces} pieces (one per interval, horizon.steps = {pieces}) but \
         export.max_pieces is {max_pieces} (the Crazyflie firmware's default trajectory memory holds \
         {DEFAULT_MAX_PIECES}): lower horizon.steps, or raise export.max_pieces in {config} if the vehicle holds more",
        config = config.display()
    )]
    TooManyPieces { pieces: usize, max_pieces: usize, config: PathBuf },
}

/// One interval of a plan of `D` axes: its motion p + v τ + ½ a τ², τ the time since it began;
/// with jerk or snap input also the state's acceleration and jerk and the input (`higher`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece<const D: usize> {
    pub position: [f64; D],
    pub velocity: [f64; D],
    /// The acceleration: the input of the double integrator, the state's a_k otherwise.
    pub accel: [f64; D],
    /// With jerk or snap input: the piece's state chain x_k (order 3 or 4) and input u_k.
    pub higher: Option<(State<D>, [f64; D])>,
}

impl<const D: usize> Piece<D> {
    /// The piece of the chain `x` under the input `u` (the double integrator's without `higher`).
    pub fn of_chain(x: &State<D>, u: [f64; D]) -> Piece<D> {
        if x.order() == 2 {
            return Piece { position: x[0], velocity: x[1], accel: u, higher: None };
        }
        Piece { position: x[0], velocity: x[1], accel: x[2], higher: Some((*x, u)) }
    }

    /// The position coefficients 0..=4 on one axis, ascending: p, v, a/2 and, with jerk or snap
    /// input, j/6 and s/24 (zero above the piece's degree).
    fn coefficients(&self, axis: usize) -> [f64; 5] {
        let mut c = [self.position[axis], self.velocity[axis], 0.5 * self.accel[axis], 0.0, 0.0];
        if let Some((x, u)) = &self.higher {
            let (order, third) = (x.order(), if x.order() == 3 { u[axis] } else { x[3][axis] });
            c[3] = third / 6.0;
            if order == 4 {
                c[4] = u[axis] / 24.0;
            }
        }
        c
    }

    /// The piece that continues this one after `tau` seconds (the second half of a split one).
    fn advanced(&self, tau: f64) -> Piece<D> {
        match &self.higher {
            None => {
                let (position, velocity) = piece_timing::advance(self.position, self.velocity, self.accel, tau);
                Piece { position, velocity, higher: None, ..*self }
            }
            Some((x, u)) => {
                let links: Vec<[f64; D]> = (0..x.order()).map(|r| link_after(x, u, r, tau)).collect();
                Piece::of_chain(&State::from_links(&links), *u)
            }
        }
    }
}

/// The pieces of a trajectory of a plan in `D` dimensions (its states rolled out from the
/// start), one per interval.
pub fn pieces<const D: usize>(trajectory: &Trajectory) -> impl Iterator<Item = Piece<D>> + '_ {
    let z = trajectory.stages::<D>();
    (0..trajectory.steps).map(move |k| Piece::of_chain(&z.state(k), z.control(k)))
}

/// What an export of a plan of `D` axes needs to be written, checked before solving: the
/// altitude (for a plan of fewer than 3 axes) and a piece count within `max_pieces`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Export<const D: usize = DIM> {
    /// The value of each flight axis (x, y, z) the plan does not have.
    missing_axes: [f64; FLIGHT_DIM],
    yaw: f64,
    /// A one-piece plan is written as two halves (`piece_timing`) when the memory holds two.
    split_single: bool,
}

impl<const D: usize> Export<D> {
    const FITS: () = assert!(D <= FLIGHT_DIM);

    /// Checks the settings against a plan of `steps` pieces; `config` names the file in messages.
    /// With `D` = 3 `settings.altitude` has no effect (a 3D config may not set it).
    pub fn new(settings: &ExportSettings, steps: usize, config: &Path) -> Result<Export<D>, ExportError> {
        let () = Self::FITS;
        let altitude = match settings.altitude {
            Some(a) => a,
            None if D < FLIGHT_DIM => {
                return Err(ExportError::MissingAltitude { config: config.to_path_buf(), dimension: D });
            }
            None => 0.0, // unused: every flight axis is the plan's own
        };
        if steps > settings.max_pieces {
            return Err(ExportError::TooManyPieces {
                pieces: steps,
                max_pieces: settings.max_pieces,
                config: config.to_path_buf(),
            });
        }
        Ok(Export { missing_axes: [altitude; FLIGHT_DIM], yaw: settings.yaw, split_single: settings.max_pieces >= 2 })
    }

    /// One row per piece (each lasting `dt`, the last adjusted so the durations sum to exactly
    /// N·dt; one piece as two halves: `piece_timing`): the duration, then x, y, z, yaw, each 8
    /// coefficients in ascending powers of the time since the piece began.
    pub fn rows(&self, dt: f64, pieces: impl IntoIterator<Item = Piece<D>>) -> Vec<[f64; COLUMNS]> {
        let pieces: Vec<Piece<D>> = pieces.into_iter().collect();
        let durations = piece_timing::exact_durations(pieces.len(), dt);
        self.rows_lasting(&durations, pieces)
    }

    /// [`Export::rows`] with piece k lasting `durations[k]` (a free-time plan's own intervals,
    /// whose sum in file order is the plan's duration `Trajectory::time(N)` exactly).
    pub fn rows_lasting(&self, durations: &[f64], pieces: impl IntoIterator<Item = Piece<D>>) -> Vec<[f64; COLUMNS]> {
        let pieces: Vec<Piece<D>> = pieces.into_iter().collect();
        let timed: Vec<(Piece<D>, f64)> = match pieces[..] {
            [p] if self.split_single => {
                let dt = durations[0];
                let h = 0.5 * dt;
                vec![(p, h), (p.advanced(h), dt - h)]
            }
            _ => pieces.into_iter().zip(durations.iter().copied()).collect(),
        };
        timed
            .into_iter()
            .map(|(piece, duration)| {
                let mut row = [0.0; COLUMNS];
                row[0] = duration;
                for axis in 0..FLIGHT_DIM {
                    let c = &mut row[1 + axis * COEFFICIENTS..1 + (axis + 1) * COEFFICIENTS];
                    if axis < D {
                        // p + v τ + ½ a τ², the order of `position_after`: Horner gives it to the bit
                        // (and j/6, s/24 of a jerk or snap piece above).
                        c[..5].copy_from_slice(&piece.coefficients(axis));
                    } else {
                        c[0] = self.missing_axes[axis];
                    }
                }
                row[1 + FLIGHT_DIM * COEFFICIENTS] = self.yaw;
                row
            })
            .collect()
    }

    /// Writes the header and the rows, numbers in their shortest round-trip form.
    pub fn write(&self, out: impl Write, dt: f64, pieces: impl IntoIterator<Item = Piece<D>>) -> io::Result<()> {
        let pieces: Vec<Piece<D>> = pieces.into_iter().collect();
        self.write_lasting(out, &piece_timing::exact_durations(pieces.len(), dt), pieces)
    }

    /// [`Export::write`] with the durations of [`Export::rows_lasting`].
    pub fn write_lasting(
        &self,
        out: impl Write,
        durations: &[f64],
        pieces: impl IntoIterator<Item = Piece<D>>,
    ) -> io::Result<()> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(header()).map_err(csv_io_error)?;
        for row in self.rows_lasting(durations, pieces) {
            w.write_record(row.iter().map(|&x| format_float(x))).map_err(csv_io_error)?;
        }
        w.flush()
    }
}

/// `Duration,x^0,…,x^7,y^0,…,yaw^7`.
pub fn header() -> Vec<String> {
    let mut names = vec!["Duration".to_string()];
    for axis in AXES {
        names.extend((0..COEFFICIENTS).map(|i| format!("{axis}^{i}")));
    }
    names
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::trajectory::variable_count;

    fn settings(altitude: Option<f64>, max_pieces: usize) -> ExportSettings {
        ExportSettings { altitude, yaw: 0.5, max_pieces }
    }

    #[test]
    fn the_header_has_33_columns_in_the_loaders_order() {
        let h = header();
        assert_eq!(h.len(), 33);
        assert_eq!((h[0].as_str(), h[1].as_str(), h[8].as_str(), h[9].as_str()), ("Duration", "x^0", "x^7", "y^0"));
        assert_eq!((h[17].as_str(), h[25].as_str(), h[32].as_str()), ("z^0", "yaw^0", "yaw^7"));
    }

    #[test]
    fn a_piece_is_the_intervals_motion() {
        // One step: x_0 = (1, 2, 3, 4), u_0 = (−2, 6); x_1 is not used by the piece.
        let mut z = vec![0.0; variable_count::<2>(2, 1)];
        z[..6].copy_from_slice(&[1.0, 2.0, 3.0, 4.0, -2.0, 6.0]);
        let t = Trajectory { steps: 1, dt: 0.25, z, intervals: Vec::new() };
        // One piece of memory: written as one row (with room for two, as its two halves).
        let e: Export = Export::new(&settings(Some(1.5), 1), 1, Path::new("c.toml")).unwrap();
        let row = e.rows(t.dt, pieces::<2>(&t))[0];
        assert_eq!(row[0], 0.25);
        assert_eq!(&row[1..9], &[1.0, 3.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(&row[9..17], &[2.0, 4.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(&row[17..25], &[1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(&row[25..33], &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn a_2d_plan_needs_an_altitude_and_at_most_max_pieces() {
        let c = Path::new("c.toml");
        assert_eq!(
            Export::<2>::new(&settings(None, 31), 20, c),
            Err(ExportError::MissingAltitude { config: c.to_path_buf(), dimension: 2 })
        );
        assert!(Export::<2>::new(&settings(Some(1.0), 31), 31, c).is_ok());
        let e = Export::<2>::new(&settings(Some(1.0), 31), 32, c).unwrap_err();
        assert_eq!(e, ExportError::TooManyPieces { pieces: 32, max_pieces: 31, config: c.to_path_buf() });
        let text = e.to_string();
        assert!(text.contains("32 pieces") && text.contains("export.max_pieces is 31") && text.contains("c.toml"));
        // A 3D plan flies its own z: no altitude needed, the same piece limit.
        assert!(Export::<3>::new(&settings(None, 31), 31, c).is_ok());
        assert!(matches!(
            Export::<3>::new(&settings(None, 31), 32, c),
            Err(ExportError::TooManyPieces { pieces: 32, max_pieces: 31, .. })
        ));
    }

    #[test]
    fn a_3d_piece_is_the_intervals_motion_on_every_axis() {
        let e = Export::<3>::new(&settings(None, 1), 1, Path::new("c.toml")).unwrap();
        let piece =
            Piece { position: [1.0, 2.0, 3.0], velocity: [4.0, 5.0, 6.0], accel: [-2.0, 6.0, 1.0], higher: None };
        let row = e.rows(0.5, [piece])[0];
        assert_eq!(row[0], 0.5);
        assert_eq!(&row[1..4], &[1.0, 4.0, -1.0]);
        assert_eq!(&row[9..12], &[2.0, 5.0, 3.0]);
        assert_eq!(&row[17..20], &[3.0, 6.0, 0.5]);
        assert_eq!(&row[25..33], &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }
}
