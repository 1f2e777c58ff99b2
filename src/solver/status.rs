//! Solver outcomes as data: every Ipopt return code has a named status.

/// What a solve ended with. Only `Optimal` counts as converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    Optimal,
    SolvedToAcceptableLevel,
    InfeasibleProblemDetected,
    SearchDirectionTooSmall,
    DivergingIterates,
    UserRequestedStop,
    FeasiblePointFound,
    MaxIterations,
    RestorationFailed,
    ErrorInStepComputation,
    MaxCpuTime,
    NotEnoughDegreesOfFreedom,
    InvalidProblemDefinition,
    InvalidOption,
    InvalidNumberDetected,
    UnrecoverableException,
    NonIpoptException,
    InsufficientMemory,
    InternalError,
    /// A return code this build does not know (a newer Ipopt).
    Unknown(i32),
}

/// Every known status with its Ipopt `ApplicationReturnStatus` value (IpReturnCodes_inc.h).
pub(crate) const IPOPT_RETURN_CODES: [(SolveStatus, i32); 19] = [
    (SolveStatus::Optimal, 0),
    (SolveStatus::SolvedToAcceptableLevel, 1),
    (SolveStatus::InfeasibleProblemDetected, 2),
    (SolveStatus::SearchDirectionTooSmall, 3),
    (SolveStatus::DivergingIterates, 4),
    (SolveStatus::UserRequestedStop, 5),
    (SolveStatus::FeasiblePointFound, 6),
    (SolveStatus::MaxIterations, -1),
    (SolveStatus::RestorationFailed, -2),
    (SolveStatus::ErrorInStepComputation, -3),
    (SolveStatus::MaxCpuTime, -4),
    (SolveStatus::NotEnoughDegreesOfFreedom, -10),
    (SolveStatus::InvalidProblemDefinition, -11),
    (SolveStatus::InvalidOption, -12),
    (SolveStatus::InvalidNumberDetected, -13),
    (SolveStatus::UnrecoverableException, -100),
    (SolveStatus::NonIpoptException, -101),
    (SolveStatus::InsufficientMemory, -102),
    (SolveStatus::InternalError, -199),
];

impl SolveStatus {
    pub(crate) fn from_ipopt(code: i32) -> SolveStatus {
        IPOPT_RETURN_CODES.iter().find(|&&(_, c)| c == code).map_or(SolveStatus::Unknown(code), |&(s, _)| s)
    }

    pub(crate) fn ipopt_code(self) -> i32 {
        match self {
            SolveStatus::Unknown(code) => code,
            known => IPOPT_RETURN_CODES.iter().find(|&&(s, _)| s == known).map_or(i32::MIN, |&(_, c)| c),
        }
    }

    /// The snake_case name used in the JSON summary and on stderr.
    pub fn name(self) -> &'static str {
        match self {
            SolveStatus::Optimal => "optimal",
            SolveStatus::SolvedToAcceptableLevel => "solved_to_acceptable_level",
            SolveStatus::InfeasibleProblemDetected => "infeasible_problem_detected",
            SolveStatus::SearchDirectionTooSmall => "search_direction_too_small",
            SolveStatus::DivergingIterates => "diverging_iterates",
            SolveStatus::UserRequestedStop => "user_requested_stop",
            SolveStatus::FeasiblePointFound => "feasible_point_found",
            SolveStatus::MaxIterations => "max_iterations",
            SolveStatus::RestorationFailed => "restoration_failed",
            SolveStatus::ErrorInStepComputation => "error_in_step_computation",
            SolveStatus::MaxCpuTime => "max_cpu_time",
            SolveStatus::NotEnoughDegreesOfFreedom => "not_enough_degrees_of_freedom",
            SolveStatus::InvalidProblemDefinition => "invalid_problem_definition",
            SolveStatus::InvalidOption => "invalid_option",
            SolveStatus::InvalidNumberDetected => "invalid_number_detected",
            SolveStatus::UnrecoverableException => "unrecoverable_exception",
            SolveStatus::NonIpoptException => "non_ipopt_exception",
            SolveStatus::InsufficientMemory => "insufficient_memory",
            SolveStatus::InternalError => "internal_error",
            SolveStatus::Unknown(_) => "unknown",
        }
    }

    /// Whether the trajectory is a local optimum to the requested tolerance.
    pub fn converged(self) -> bool {
        self == SolveStatus::Optimal
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_round_trips_and_names_are_unique() {
        let mut names = std::collections::HashSet::new();
        for &(status, code) in &IPOPT_RETURN_CODES {
            assert_eq!(SolveStatus::from_ipopt(code), status);
            assert_eq!(status.ipopt_code(), code);
            assert!(names.insert(status.name()), "duplicate name {}", status.name());
        }
        assert_eq!(SolveStatus::from_ipopt(42), SolveStatus::Unknown(42));
        assert_eq!(SolveStatus::Unknown(42).ipopt_code(), 42);
        assert!(SolveStatus::Optimal.converged());
        assert!(!SolveStatus::MaxIterations.converged());
        assert!(!SolveStatus::SolvedToAcceptableLevel.converged());
    }
}
