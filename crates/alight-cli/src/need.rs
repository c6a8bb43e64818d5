//! `--need KEY>=X`: bars on an evaluation's summary, for CI and for users who gate a change on a
//! set's figures. A bar names one numeric field of the summary JSON, a comparison (`>=`, `<=`,
//! `==`) and a number; an unmet bar is reported on standard error and the command exits 1 (2 is
//! kept for bad usage and unreadable input).

use anyhow::{bail, Result};
use std::fmt;

/// How a summary field is compared with its bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cmp {
    /// The field is at least the bar.
    AtLeast,
    /// The field is at most the bar.
    AtMost,
    /// The field equals the bar (counts).
    Equal,
}

/// One bar: `field cmp value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Need {
    /// The summary field's name.
    pub field: String,
    /// The comparison.
    pub cmp: Cmp,
    /// The bar.
    pub value: f64,
}

impl fmt::Display for Need {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let op = match self.cmp {
            Cmp::AtLeast => ">=",
            Cmp::AtMost => "<=",
            Cmp::Equal => "==",
        };
        write!(f, "{}{op}{}", self.field, self.value)
    }
}

/// Parses `KEY>=X`, `KEY<=X` or `KEY==X` (clap's value parser for `--need`).
///
/// # Errors
/// A message naming the text when it has no comparison or its bar is not a finite number.
pub fn parse(s: &str) -> Result<Need, String> {
    for (op, cmp) in [
        (">=", Cmp::AtLeast),
        ("<=", Cmp::AtMost),
        ("==", Cmp::Equal),
    ] {
        if let Some((k, v)) = s.split_once(op) {
            let value: f64 = v
                .trim()
                .parse()
                .map_err(|_| format!("{s}: the bar {v:?} is not a number"))?;
            if !value.is_finite() || k.trim().is_empty() {
                return Err(format!("{s}: expected FIELD>=X, FIELD<=X or FIELD==X"));
            }
            return Ok(Need {
                field: k.trim().to_string(),
                cmp,
                value,
            });
        }
    }
    Err(format!("{s}: expected FIELD>=X, FIELD<=X or FIELD==X"))
}

/// An evaluation whose summary misses one or more of its bars.
#[derive(Debug)]
pub struct Unmet(pub String);

impl fmt::Display for Unmet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Unmet {}

/// Checks every bar against `summary`; `set` names the evaluated set in the message.
///
/// # Errors
/// [`Unmet`] listing each bar missed with the measured value; a plain error when a bar names a
/// field the summary does not have or that is not a number (a typo must not pass).
pub fn check(set: &str, summary: &serde_json::Value, needs: &[Need]) -> Result<()> {
    let mut missed = Vec::new();
    for n in needs {
        let Some(v) = summary.get(&n.field) else {
            bail!("--need {n}: the summary of {set} has no field {}", n.field);
        };
        let Some(x) = v.as_f64() else {
            bail!("--need {n}: {} of {set} is {v}, not a number", n.field);
        };
        let ok = match n.cmp {
            Cmp::AtLeast => x >= n.value,
            Cmp::AtMost => x <= n.value,
            Cmp::Equal => x == n.value,
        };
        if !ok {
            missed.push(format!("{n} (measured {x})"));
        }
    }
    if missed.is_empty() {
        Ok(())
    } else {
        Err(Unmet(format!("{set}: bar not met: {}", missed.join(", "))).into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn parses_the_three_comparisons_and_refuses_the_rest() {
        assert_eq!(
            parse("pass_rate>=0.99").unwrap(),
            Need {
                field: "pass_rate".into(),
                cmp: Cmp::AtLeast,
                value: 0.99
            }
        );
        assert_eq!(parse("a<=2").unwrap().cmp, Cmp::AtMost);
        assert_eq!(parse("false_alarms==0").unwrap().cmp, Cmp::Equal);
        for bad in [
            "pass_rate",
            "pass_rate>=",
            "pass_rate>=x",
            ">=1",
            "a>=NaN",
            "a>=inf",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_missed_bar_names_the_measured_value_and_a_met_one_passes() {
        let s = json!({"pass_rate": 0.98, "false_alarms": 0, "median": null});
        let ok = [
            parse("pass_rate>=0.9").unwrap(),
            parse("false_alarms==0").unwrap(),
        ];
        assert!(check("set", &s, &ok).is_ok());
        let e = check("set", &s, &[parse("pass_rate>=0.99").unwrap()]).unwrap_err();
        assert!(e.downcast_ref::<Unmet>().is_some());
        assert!(e.to_string().contains("measured 0.98"), "{e}");
        // a typo or a null field is an error, not a pass
        assert!(check("set", &s, &[parse("pas_rate>=0").unwrap()]).is_err());
        assert!(check("set", &s, &[parse("median<=1").unwrap()]).is_err());
    }
}
