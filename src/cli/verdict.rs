//! The run's verdicts — convergence, `--compare`, each requirement — and the one exit code they
//! imply. Pure functions of what was measured: no printing, no I/O, so the precedence of exit
//! codes is unit-tested here and the summary reports exactly what decided the exit.

/// Exit code: the run succeeded.
pub const EXIT_OK: u8 = 0;
/// Exit code: the solver did not converge, or an internal failure was caught.
pub const EXIT_NOT_CONVERGED: u8 = 1;
/// Exit code: bad input or usage (config, command line, unreadable or unwritable files, reference).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: `--compare` found a difference above the tolerance.
pub const EXIT_COMPARE_MISMATCH: u8 = 3;
/// Exit code: converged, but a requirement was not met (`--require-clearance`, `--require-goal`,
/// `--strict`, `penalty.ensure_clearance`, a configured limit exceeded on the exact path, no route
/// for `"global"`).
pub const EXIT_REQUIREMENT_NOT_MET: u8 = 4;
/// Exit code: stopped by SIGINT (128 + 2), as shells report it.
pub const EXIT_INTERRUPTED: u8 = 130;
/// Exit code: stopped by SIGTERM (128 + 15).
pub const EXIT_TERMINATED: u8 = 143;

/// What decides the exit code of a run that solved (errors before or during the solve have
/// their own codes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Outcome {
    pub(crate) converged: bool,
    /// `Some(passed)` when `--compare` ran.
    pub(crate) compare_passed: Option<bool>,
    /// Whether every requirement held.
    pub(crate) requirements_held: bool,
}

/// The exit code: 1 when the solve did not converge, else 3 when `--compare` failed, else 4 when
/// a requirement failed, else 0. The first that applies wins.
pub(crate) fn exit_code(outcome: Outcome) -> u8 {
    if !outcome.converged {
        EXIT_NOT_CONVERGED
    } else if outcome.compare_passed == Some(false) {
        EXIT_COMPARE_MISMATCH
    } else if !outcome.requirements_held {
        EXIT_REQUIREMENT_NOT_MET
    } else {
        EXIT_OK
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_is_convergence_then_compare_then_requirements() {
        let o = |converged, compare_passed, requirements_held| {
            exit_code(Outcome { converged, compare_passed, requirements_held })
        };
        assert_eq!(o(true, None, true), EXIT_OK);
        assert_eq!(o(true, Some(true), true), EXIT_OK);
        assert_eq!(o(true, None, false), EXIT_REQUIREMENT_NOT_MET);
        assert_eq!(o(true, Some(false), false), EXIT_COMPARE_MISMATCH);
        assert_eq!(o(true, Some(false), true), EXIT_COMPARE_MISMATCH);
        assert_eq!(o(false, Some(false), false), EXIT_NOT_CONVERGED);
        assert_eq!(o(false, None, true), EXIT_NOT_CONVERGED);
    }
}
