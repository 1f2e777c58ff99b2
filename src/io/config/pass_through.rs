//! The `[solver.ipopt]` pass-through table: the options plan sets itself (reserved), the values
//! this Ipopt build cannot survive (refused), and TOML value → Ipopt value conversion. (The
//! options plan itself hands Ipopt are `solver::options::ipopt_options`.)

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
/// `invalid_option`, which the strategy reports as `PlanError::Solver(IpoptError::OptionUnusable)` (exit 2 as well).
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

/// The `[solver.ipopt]` table as Ipopt options, in table order; refuses reserved names, values
/// this build cannot survive and values Ipopt cannot take (naming `solver.ipopt.NAME`).
pub(super) fn pass_through_options(
    loc: &Locator<'_>,
    table: &toml::Table,
) -> Result<Vec<(String, OptionValue)>, ConfigError> {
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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// The options of a `[solver.ipopt]` table given as TOML text (the file is that text too).
    fn options(body: &str) -> Result<Vec<(String, OptionValue)>, (String, String)> {
        let text = format!("[solver.ipopt]\n{body}\n");
        let doc: toml::Table = text.parse().unwrap();
        let table = doc["solver"]["ipopt"].as_table().unwrap();
        let loc = Locator { path: Path::new("c.toml"), base: Path::new(""), text: &text, overrides: &[] };
        pass_through_options(&loc, table).map_err(|e| match e {
            ConfigError::Invalid { key, message, .. } => (key, message),
            other => panic!("not Invalid: {other}"),
        })
    }

    fn refused(body: &str) -> (String, String) {
        options(body).expect_err(body)
    }

    #[test]
    fn values_convert_to_ipopt_strings_integers_and_numbers() {
        let got =
            options("mu_strategy = \"adaptive\"\nmumps_scaling = 2\nbound_push = 0.5\nhonor_original_bounds = false");
        let mut got = got.unwrap();
        got.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(
            got,
            [
                ("bound_push".to_string(), OptionValue::Num(0.5)),
                ("honor_original_bounds".to_string(), OptionValue::Str("no".into())),
                ("mu_strategy".to_string(), OptionValue::Str("adaptive".into())),
                ("mumps_scaling".to_string(), OptionValue::Int(2)),
            ]
        );
        assert_eq!(options("a = true").unwrap(), [("a".to_string(), OptionValue::Str("yes".into()))]);
    }

    #[test]
    fn options_plan_sets_itself_are_reserved() {
        for (name, why) in RESERVED_IPOPT_OPTIONS {
            let (key, message) = refused(&format!("{name} = 1"));
            assert_eq!(key, format!("solver.ipopt.{name}"));
            assert_eq!(message, format!("cannot be set here: {why}"));
        }
        assert_eq!(refused("tol = 1e-3").1, "cannot be set here: use solver.tol");
    }

    #[test]
    fn values_that_would_end_the_process_are_refused() {
        let (key, message) = refused("linear_solver = \"ma97\"");
        assert_eq!(key, "solver.ipopt.linear_solver");
        assert!(message.starts_with("\"ma97\" cannot be used: this Ipopt build has no MA97"), "{message}");
        assert!(refused("nlp_scaling_method = \"equilibration-based\"").1.contains("no MC19"));
        assert!(options("linear_solver = \"mumps\"").is_ok());
        assert!(options("nlp_scaling_method = \"gradient-based\"").is_ok());
        // The same value under another option is not refused.
        assert!(options("some_option = \"ma97\"").is_ok());
    }

    #[test]
    fn warm_start_init_point_cannot_be_yes_by_string_or_boolean() {
        for body in ["warm_start_init_point = \"yes\"", "warm_start_init_point = true"] {
            let (key, message) = refused(body);
            assert_eq!(key, "solver.ipopt.warm_start_init_point");
            assert!(message.starts_with("cannot be \"yes\""), "{message}");
            assert!(message.contains("initial_guess.from_csv"), "{message}");
        }
        assert!(options("warm_start_init_point = false").is_ok());
    }

    #[test]
    fn integers_must_fit_32_bits() {
        assert_eq!(options("a = 2147483647").unwrap()[0].1, OptionValue::Int(i32::MAX));
        assert_eq!(options("a = -2147483648").unwrap()[0].1, OptionValue::Int(i32::MIN));
        assert_eq!(
            refused("a = 2147483648"),
            ("solver.ipopt.a".to_string(), "2147483648 does not fit Ipopt's 32-bit integers".to_string())
        );
        assert_eq!(refused("a = -2147483649").1, "-2147483649 does not fit Ipopt's 32-bit integers");
    }

    #[test]
    fn non_finite_numbers_and_other_types_are_refused() {
        let expect = |t: &str| format!("is {t}; Ipopt options take a string, an integer or a finite number");
        assert_eq!(refused("a = nan").1, expect("float"));
        assert_eq!(refused("a = inf").1, expect("float"));
        assert_eq!(refused("a = -inf").1, expect("float"));
        assert_eq!(refused("a = [1]").1, expect("array"));
        assert_eq!(refused("a = { b = 1 }").1, expect("table"));
        assert_eq!(refused("a = 1979-05-27").1, expect("datetime"));
        assert_eq!(refused("a = \"x\\u0000y\"").1, expect("string"));
    }

    #[test]
    fn names_are_letters_digits_and_underscores() {
        let not_a_name = "is not an Ipopt option name (letters, digits and _)";
        assert_eq!(refused("\"mu-strategy\" = \"adaptive\""), ("solver.ipopt.mu-strategy".into(), not_a_name.into()));
        assert_eq!(refused("\"\" = 1").1, not_a_name);
        assert_eq!(refused("\"a b\" = 1").1, not_a_name);
        assert!(options("mu_oracle2 = \"probing\"").is_ok());
    }
}
