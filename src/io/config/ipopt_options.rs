//! The `[solver.ipopt]` pass-through table: the options plan sets itself (reserved), the values
//! this Ipopt build cannot survive (refused), and TOML value → Ipopt value conversion.

use crate::solver::ipopt::OptionValue;

use super::error::ConfigError;
use super::locate::Locator;

/// Options plan sets itself and that `[solver.ipopt]` therefore may not name.
const RESERVED_IPOPT_OPTIONS: [(&str, &str); 5] = [
    ("tol", "use solver.tol"),
    ("max_iter", "use solver.max_iter"),
    ("print_level", "use solver.print_level"),
    ("sb", "plan always sets sb = yes"),
    ("option_file_name", "plan always disables option files so ./ipopt.opt cannot change a result"),
];

/// `[solver.ipopt]` values that Debian's Ipopt 3.11.9 accepts by name but cannot use, refused
/// here because the failure cannot be caught later: without HSL's libhsl.so this build ends the
/// whole process (it calls exit after "Abort...") for these, leaving no summary. Other unusable
/// linear solvers (ma27, ma57, ma77, ma86, pardiso, wsmp, custom) end the solve with
/// `invalid_option`, which the planner reports as `IpoptError::OptionUnusable` (exit 2 as well).
const PROCESS_ENDING_IPOPT_VALUES: [(&str, &str, &str); 2] = [
    (
        "linear_solver",
        "ma97",
        "this Ipopt build has no MA97 (HSL) and ends the whole process when it cannot load libhsl.so for it; use \"mumps\" (the default)",
    ),
    (
        "nlp_scaling_method",
        "equilibration-based",
        "this Ipopt build has no MC19 (HSL) and ends the whole process when it cannot load libhsl.so for it; use \"gradient-based\" (the default)",
    ),
];

pub(super) fn ipopt_options(loc: &Locator<'_>, table: &toml::Table) -> Result<Vec<(String, OptionValue)>, ConfigError> {
    let mut options = Vec::with_capacity(table.len());
    for (name, value) in table {
        let key = format!("solver.ipopt.{name}");
        if let Some((_, why)) = RESERVED_IPOPT_OPTIONS.iter().find(|(n, _)| n == name) {
            return Err(loc.invalid(&key, format!("cannot be set here: {why}")));
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(loc.invalid(&key, "is not an Ipopt option name (letters, digits and _)"));
        }
        let value = match value {
            toml::Value::String(s) if !s.contains('\0') => OptionValue::Str(s.clone()),
            toml::Value::Boolean(b) => OptionValue::Str(if *b { "yes" } else { "no" }.to_string()),
            toml::Value::Integer(i) => match i32::try_from(*i) {
                Ok(i) => OptionValue::Int(i),
                Err(_) => return Err(loc.invalid(&key, format!("{i} does not fit Ipopt's 32-bit integers"))),
            },
            toml::Value::Float(f) if f.is_finite() => OptionValue::Num(*f),
            other => {
                return Err(loc.invalid(
                    &key,
                    format!("is {}; Ipopt options take a string, an integer or a finite number", other.type_str()),
                ));
            }
        };
        if let OptionValue::Str(v) = &value {
            if let Some((_, _, why)) = PROCESS_ENDING_IPOPT_VALUES.iter().find(|(n, bad, _)| n == name && v == bad) {
                return Err(loc.invalid(&key, format!("\"{v}\" cannot be used: {why}")));
            }
            if name == "warm_start_init_point" && v == "yes" {
                return Err(loc.invalid(
                    &key,
                    "cannot be \"yes\": plan hands Ipopt no multipliers to warm-start from (Ipopt would stop with \
                     unrecoverable_exception); to warm-start the primal point use --init FILE.csv or initial_guess.from_csv",
                ));
            }
        }
        options.push((name.clone(), value));
    }
    Ok(options)
}
