//! The stderr report once the outputs are published: the human summary, then every finding and
//! every failed verdict (convergence, `--compare`, each requirement), each once.

use plan::io::paths::Destination;
use plan::io::summary::Summary;

use crate::cli::args::Cli;
use crate::cli::requirements::{self, Finding};

/// What the report says about a run that solved.
pub(crate) struct Verdicts<'a, const D: usize> {
    pub(crate) summary: &'a Summary<D>,
    pub(crate) findings: &'a [Finding],
    pub(crate) converged: bool,
    pub(crate) write_trajectory: bool,
    pub(crate) trajectory_to: &'a Destination,
}

pub(crate) fn report<const D: usize>(cli: &Cli, v: &Verdicts<'_, D>) {
    let summary = v.summary;
    if !cli.quiet {
        eprintln!("{}", summary.human());
        for finding in v.findings {
            eprintln!("plan: warning: {}", finding.text);
        }
    }
    if !v.converged {
        let s = v.summary;
        eprintln!("plan: error: {}", not_converged(cli, s.status, s.iterations, v.write_trajectory, v.trajectory_to));
    }
    if let Some(c) = &summary.compare {
        report_compare(cli, c);
    }
    for r in summary.requirements.0.iter().filter(|r| !r.held()) {
        eprintln!("plan: error: {}", requirements::requirement_failure(r, summary));
    }
}

/// `--compare`'s verdict: an error line when it failed, else (unless -q) the line saying it passed.
pub(crate) fn report_compare(cli: &Cli, c: &plan::io::compare::Comparison) {
    if !c.passed() {
        eprintln!("plan: error: {}", c.describe_failures());
    } else if !cli.quiet {
        eprintln!("plan: {}", c.describe_pass());
    }
}

/// The error for a run (of either dimension) that did not converge: its status and what was
/// (not) written.
pub(crate) fn not_converged(
    cli: &Cli,
    status: &str,
    iterations: u32,
    write_trajectory: bool,
    trajectory_to: &Destination,
) -> String {
    let trajectory = match trajectory_to {
        Destination::File(p) | Destination::Descriptor { path: p, .. } => Some(p.display().to_string()),
        Destination::Stdout => None,
    };
    // The plot and the Crazyflie export are written only with the trajectory.
    let others: Vec<String> =
        [&cli.plot, &cli.export_crazyflie].into_iter().flatten().map(|p| p.display().to_string()).collect();
    let not_written = match trajectory {
        Some(p) => {
            let files: Vec<String> = std::iter::once(p).chain(others).collect();
            match files.split_last() {
                Some((last, [])) => format!("nothing was written to {last}"),
                Some((last, rest)) => format!("nothing was written to {} or {last}", rest.join(", ")),
                None => unreachable!("the trajectory file is in the list"),
            }
        }
        None => "no trajectory was written".to_string(),
    };
    let what = if write_trajectory {
        "the trajectory was written anyway (--write-failed)".to_string()
    } else {
        format!("{not_written} (--write-failed writes it anyway)")
    };
    format!("the solver did not converge: {status} after {iterations} iterations; {what}")
}
