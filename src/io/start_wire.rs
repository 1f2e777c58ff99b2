//! The bytes a start's result crosses a process boundary in (a `plan --jobs` worker sends each
//! `StartRun` it solved to the run that asked for it): every field, floats by their bits (so NaN,
//! infinities and the last bit survive), as lowercase hex on one protocol line.
//!
//! Encoding destructures every struct, and decoding builds it field by field, so a field added
//! to a result type fails to compile here until the wire carries it.

use crate::model::cost::CostTerms;
use crate::model::trajectory::{ObstacleClearance, Trajectory};
use crate::solver::ipopt::SolveOutcome;
use crate::solver::status::{IPOPT_RETURN_CODES, SolveStatus};
use crate::strategy::StartRun;
use crate::strategy::result::{Endpoint, Inflation, RefinementStop, Round, Solution, Start};

/// Why bytes from a worker are not a start's result.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("a start's result is not hex text")]
    NotHex,
    #[error("a start's result ends early")]
    Truncated,
    #[error("a start's result has {0} bytes left over")]
    Trailing(usize),
    #[error("a start's result holds an unknown {what} ({value})")]
    Unknown { what: &'static str, value: u64 },
    #[error("a start's result holds text that is not UTF-8")]
    NotUtf8,
}

/// `run` as hex text, for one protocol line.
pub fn encode<const D: usize>(run: &StartRun<D>) -> String {
    let mut w = Writer(Vec::with_capacity(64 + 8 * run.start.solution.trajectory.z.len()));
    w.start_run(run);
    let mut text = String::with_capacity(2 * w.0.len());
    for b in &w.0 {
        text.push(char::from(HEX[usize::from(b >> 4)]));
        text.push(char::from(HEX[usize::from(b & 15)]));
    }
    text
}

/// The `StartRun` [`encode`] wrote, exactly.
pub fn decode<const D: usize>(text: &str) -> Result<StartRun<D>, WireError> {
    let hex = text.as_bytes();
    if !hex.len().is_multiple_of(2) {
        return Err(WireError::NotHex);
    }
    let nibble = |c: u8| match c {
        b'0'..=b'9' => Ok(c - b'0'),
        b'a'..=b'f' => Ok(c - b'a' + 10),
        _ => Err(WireError::NotHex),
    };
    let bytes = hex.chunks(2).map(|p| Ok(nibble(p[0])? << 4 | nibble(p[1])?)).collect::<Result<Vec<u8>, _>>()?;
    let mut r = Reader { bytes: &bytes, at: 0 };
    let run = r.start_run()?;
    match bytes.len() - r.at {
        0 => Ok(run),
        left => Err(WireError::Trailing(left)),
    }
}

const HEX: &[u8; 16] = b"0123456789abcdef";

struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn usize(&mut self, x: usize) {
        self.u64(x as u64);
    }
    fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    fn bool(&mut self, x: bool) {
        self.0.push(u8::from(x));
    }
    fn opt_f64(&mut self, x: Option<f64>) {
        self.bool(x.is_some());
        if let Some(x) = x {
            self.f64(x);
        }
    }
    fn str(&mut self, s: &str) {
        self.usize(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    fn status(&mut self, s: SolveStatus) {
        self.u64(i64::from(s.ipopt_code()) as u64);
    }
    fn terms(&mut self, c: &CostTerms) {
        let CostTerms { control, smoothness, terminal, obstacle, time } = *c;
        [control, smoothness, terminal, obstacle, time].into_iter().for_each(|x| self.f64(x));
    }

    fn start_run<const D: usize>(&mut self, run: &StartRun<D>) {
        let StartRun { start, timed_out } = run;
        let Start {
            guess,
            solution,
            cost,
            obstacle_clearance,
            path_clearance,
            knot_clearance,
            rounds,
            clear,
            goal_reached,
            refinement,
        } = start;
        self.bool(*timed_out);
        self.str(guess);
        let Solution { trajectory, outcome, cost_terms } = solution;
        let Trajectory { steps, dt, z, intervals } = trajectory;
        self.usize(*steps);
        self.f64(*dt);
        self.usize(z.len());
        z.iter().for_each(|&x| self.f64(x));
        self.usize(intervals.len());
        intervals.iter().for_each(|&x| self.f64(x));
        let SolveOutcome { status, iterations, objective, solve_seconds, stopped } = *outcome;
        self.status(status);
        self.u64(u64::from(iterations));
        self.f64(objective);
        self.f64(solve_seconds);
        self.bool(stopped);
        self.terms(cost_terms);
        self.terms(cost);
        self.usize(obstacle_clearance.len());
        for c in obstacle_clearance {
            let ObstacleClearance { obstacle, distance, segment, time, position, exact } = *c;
            self.usize(obstacle);
            self.f64(distance);
            self.usize(segment);
            self.f64(time);
            position.iter().for_each(|&x| self.f64(x));
            self.bool(exact);
        }
        self.opt_f64(*path_clearance);
        self.opt_f64(*knot_clearance);
        self.usize(rounds.len());
        for r in rounds {
            let Round {
                round,
                samples_per_step,
                inflation,
                inflated,
                status,
                iterations,
                objective,
                path_clearance,
                solve_seconds,
            } = r;
            self.usize(*round);
            self.usize(*samples_per_step);
            self.f64(*inflation);
            self.usize(inflated.len());
            for &Inflation { obstacle, by } in inflated {
                self.usize(obstacle);
                self.f64(by);
            }
            self.str(status);
            self.u64(u64::from(*iterations));
            self.f64(*objective);
            self.opt_f64(*path_clearance);
            self.f64(*solve_seconds);
        }
        self.bool(*clear);
        self.bool(*goal_reached);
        match *refinement {
            RefinementStop::NotRequested => self.u64(0),
            RefinementStop::MarginReached => self.u64(1),
            RefinementStop::Unreachable { endpoint, obstacle, distance } => {
                self.u64(2);
                self.bool(endpoint == Endpoint::Goal);
                self.usize(obstacle);
                self.f64(distance);
            }
            RefinementStop::NotConverged => self.u64(3),
            RefinementStop::Interrupted => self.u64(4),
            RefinementStop::TimeLimit => self.u64(5),
            RefinementStop::RoundLimit => self.u64(6),
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], WireError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or(WireError::Truncated)?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }
    fn u64(&mut self) -> Result<u64, WireError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8 bytes")))
    }
    fn usize(&mut self) -> Result<usize, WireError> {
        let x = self.u64()?;
        usize::try_from(x).map_err(|_| WireError::Unknown { what: "count", value: x })
    }
    /// A length of items of at least `item` bytes each, no longer than what is left.
    fn len(&mut self, item: usize) -> Result<usize, WireError> {
        let n = self.usize()?;
        if n.checked_mul(item).is_none_or(|b| b > self.bytes.len() - self.at) {
            return Err(WireError::Truncated);
        }
        Ok(n)
    }
    fn u32(&mut self) -> Result<u32, WireError> {
        let x = self.u64()?;
        u32::try_from(x).map_err(|_| WireError::Unknown { what: "iteration count", value: x })
    }
    fn f64(&mut self) -> Result<f64, WireError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn bool(&mut self) -> Result<bool, WireError> {
        match self.take(1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(WireError::Unknown { what: "flag", value: u64::from(b) }),
        }
    }
    fn opt_f64(&mut self) -> Result<Option<f64>, WireError> {
        Ok(if self.bool()? { Some(self.f64()?) } else { None })
    }
    fn string(&mut self) -> Result<String, WireError> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| WireError::NotUtf8)
    }
    fn status(&mut self) -> Result<SolveStatus, WireError> {
        let x = self.u64()?;
        let code = i32::try_from(x as i64).map_err(|_| WireError::Unknown { what: "status", value: x })?;
        Ok(SolveStatus::from_ipopt(code))
    }
    /// A status name as `SolveStatus::name` spells it (a round's `status`).
    fn status_name(&mut self) -> Result<&'static str, WireError> {
        let name = self.string()?;
        let unknown = SolveStatus::Unknown(i32::MIN).name();
        IPOPT_RETURN_CODES
            .iter()
            .map(|&(s, _)| s.name())
            .chain([unknown])
            .find(|&n| n == name)
            .ok_or(WireError::Unknown { what: "status name", value: name.len() as u64 })
    }
    fn terms(&mut self) -> Result<CostTerms, WireError> {
        Ok(CostTerms {
            control: self.f64()?,
            smoothness: self.f64()?,
            terminal: self.f64()?,
            obstacle: self.f64()?,
            time: self.f64()?,
        })
    }

    fn start_run<const D: usize>(&mut self) -> Result<StartRun<D>, WireError> {
        let timed_out = self.bool()?;
        let guess = self.string()?;
        let steps = self.usize()?;
        let dt = self.f64()?;
        let n = self.len(8)?;
        let z = (0..n).map(|_| self.f64()).collect::<Result<Vec<_>, _>>()?;
        let n = self.len(8)?;
        let intervals = (0..n).map(|_| self.f64()).collect::<Result<Vec<_>, _>>()?;
        let trajectory = Trajectory { steps, dt, z, intervals };
        let outcome = SolveOutcome {
            status: self.status()?,
            iterations: self.u32()?,
            objective: self.f64()?,
            solve_seconds: self.f64()?,
            stopped: self.bool()?,
        };
        let solution = Solution { trajectory, outcome, cost_terms: self.terms()? };
        let cost = self.terms()?;
        let n = self.len(40)?;
        let obstacle_clearance = (0..n)
            .map(|_| {
                Ok(ObstacleClearance {
                    obstacle: self.usize()?,
                    distance: self.f64()?,
                    segment: self.usize()?,
                    time: self.f64()?,
                    position: {
                        let mut p = [0.0; D];
                        for x in &mut p {
                            *x = self.f64()?;
                        }
                        p
                    },
                    exact: self.bool()?,
                })
            })
            .collect::<Result<Vec<_>, WireError>>()?;
        let path_clearance = self.opt_f64()?;
        let knot_clearance = self.opt_f64()?;
        let n = self.len(8)?;
        let rounds = (0..n)
            .map(|_| {
                let round = self.usize()?;
                let samples_per_step = self.usize()?;
                let inflation = self.f64()?;
                let m = self.len(16)?;
                let inflated = (0..m)
                    .map(|_| Ok(Inflation { obstacle: self.usize()?, by: self.f64()? }))
                    .collect::<Result<Vec<_>, WireError>>()?;
                Ok(Round {
                    round,
                    samples_per_step,
                    inflation,
                    inflated,
                    status: self.status_name()?,
                    iterations: self.u32()?,
                    objective: self.f64()?,
                    path_clearance: self.opt_f64()?,
                    solve_seconds: self.f64()?,
                })
            })
            .collect::<Result<Vec<_>, WireError>>()?;
        let clear = self.bool()?;
        let goal_reached = self.bool()?;
        let refinement = match self.u64()? {
            0 => RefinementStop::NotRequested,
            1 => RefinementStop::MarginReached,
            2 => {
                let endpoint = if self.bool()? { Endpoint::Goal } else { Endpoint::Start };
                RefinementStop::Unreachable { endpoint, obstacle: self.usize()?, distance: self.f64()? }
            }
            3 => RefinementStop::NotConverged,
            4 => RefinementStop::Interrupted,
            5 => RefinementStop::TimeLimit,
            6 => RefinementStop::RoundLimit,
            value => return Err(WireError::Unknown { what: "refinement stop", value }),
        };
        let start = Start {
            guess,
            solution,
            cost,
            obstacle_clearance,
            path_clearance,
            knot_clearance,
            rounds,
            clear,
            goal_reached,
            refinement,
        };
        Ok(StartRun { start, timed_out })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> StartRun {
        let z = vec![0.1, -0.0, f64::NAN, f64::INFINITY, f64::MIN_POSITIVE / 4.0, 1.0 + f64::EPSILON];
        let start = Start {
            guess: "route 2 (12.345 m) — ünïcode".to_string(),
            solution: Solution {
                trajectory: Trajectory { steps: 1, dt: 0.25, z, intervals: Vec::new() },
                outcome: SolveOutcome {
                    status: SolveStatus::Unknown(-7),
                    iterations: 41,
                    objective: f64::NEG_INFINITY,
                    solve_seconds: 0.012,
                    stopped: true,
                },
                cost_terms: CostTerms { control: 1.0, smoothness: 2.0, terminal: 3.0, obstacle: f64::NAN, time: 0.5 },
            },
            cost: CostTerms { control: 0.5, smoothness: 0.25, terminal: 0.125, obstacle: 1e-300, time: 0.0 },
            obstacle_clearance: vec![ObstacleClearance {
                obstacle: 3,
                distance: -0.7,
                segment: 9,
                time: 2.25,
                position: [1.5, -2.5],
                exact: false,
            }],
            path_clearance: Some(-0.7),
            knot_clearance: None,
            rounds: vec![Round {
                round: 0,
                samples_per_step: 4,
                inflation: 0.12,
                inflated: vec![Inflation { obstacle: 3, by: 0.12 }, Inflation { obstacle: 5, by: 0.1 }],
                status: "max_cpu_time",
                iterations: 41,
                objective: 7.5,
                path_clearance: None,
                solve_seconds: 0.012,
            }],
            clear: false,
            goal_reached: true,
            refinement: RefinementStop::Unreachable { endpoint: Endpoint::Goal, obstacle: 5, distance: 0.25 },
        };
        StartRun { start, timed_out: true }
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    #[test]
    fn every_field_comes_back_with_its_bits() {
        let run = sample();
        let back = decode::<2>(&encode(&run)).expect("decodes");
        let (a, b) = (&run.start, &back.start);
        assert!(same_bits(&a.solution.trajectory.z, &b.solution.trajectory.z));
        assert!(b.solution.cost_terms.obstacle.is_nan() && b.solution.outcome.objective == f64::NEG_INFINITY);
        // Debug prints every field (NaN as NaN), so equal text means equal results.
        assert_eq!(format!("{run:?}"), format!("{back:?}"));
        assert_eq!(b.rounds[0].status, "max_cpu_time");
        for stop in [
            RefinementStop::NotRequested,
            RefinementStop::MarginReached,
            RefinementStop::NotConverged,
            RefinementStop::Interrupted,
            RefinementStop::TimeLimit,
            RefinementStop::RoundLimit,
        ] {
            let mut run = sample();
            run.start.refinement = stop;
            assert_eq!(decode::<2>(&encode(&run)).unwrap().start.refinement, stop);
        }
    }

    #[test]
    fn damaged_text_is_an_error_not_a_result() {
        let text = encode(&sample());
        assert_eq!(decode::<2>(&text[..text.len() - 2]).unwrap_err(), WireError::Truncated);
        assert_eq!(decode::<2>(&format!("{text}00")).unwrap_err(), WireError::Trailing(1));
        assert_eq!(decode::<2>(&text[..text.len() - 1]).unwrap_err(), WireError::NotHex);
        assert_eq!(decode::<2>(&text.to_uppercase()).unwrap_err(), WireError::NotHex);
        // A length beyond what is left is refused before anything is allocated for it.
        let mut huge = text.clone();
        huge.replace_range(2..18, "ffffffffffffff7f");
        assert_eq!(decode::<2>(&huge).unwrap_err(), WireError::Truncated);
    }
}
