//! The error type of naxle-core.

use crate::integrate::SolverError;

/// Everything that can go wrong in naxle-core. Each variant names what was wrong, the value and
/// the rule, so that a message can be shown to a user as it is.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NaxleError {
    /// A parameter of a robot, surface, schedule or solver breaks a rule.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Dotted path of the field, e.g. `upper.stiffness[2]`.
        name: String,
        /// The offending value, as text.
        value: String,
        /// The rule it breaks.
        reason: String,
    },
    /// An array has the wrong length.
    #[error("wrong size of `{what}`: expected {expected}, got {found}")]
    DimensionMismatch {
        /// Which argument.
        what: String,
        /// The size required.
        expected: usize,
        /// The size given.
        found: usize,
    },
    /// An input array holds NaN or an infinity.
    #[error("non-finite value in `{what}` at index {index}: {value}")]
    NonFiniteInput {
        /// Which argument.
        what: String,
        /// First bad index.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// A name that is not one of the known presets or options.
    #[error("unknown {kind} `{name}`; expected one of: {allowed}")]
    UnknownName {
        /// What kind of name (surface preset, robot preset, scenario, method, …).
        kind: String,
        /// The name given.
        name: String,
        /// The legal names, comma-separated.
        allowed: String,
    },
    /// A configuration text (TOML or JSON) could not be parsed or has unknown/missing keys.
    #[error("cannot parse {source_name}: {message}")]
    Parse {
        /// What was being read (a file name, or "TOML"/"JSON").
        source_name: String,
        /// The parser's message (with line and column where known).
        message: String,
    },
    /// A numerical procedure (equilibrium, factorization) failed.
    #[error("{what} failed: {reason}")]
    Numerical {
        /// The procedure.
        what: String,
        /// Why.
        reason: String,
    },
    /// A user controller failed.
    #[error("controller failed at t = {t}: {message}")]
    Controller {
        /// Simulated time of the control tick.
        t: f64,
        /// The controller's message.
        message: String,
    },
    /// The time integration failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
}

impl NaxleError {
    /// The error with the field it names (of an invalid parameter, a wrong size or a non-finite
    /// input) renamed by `rename`; other errors as they are.
    pub fn renamed(self, rename: impl Fn(&str) -> String) -> NaxleError {
        match self {
            NaxleError::InvalidParameter {
                name,
                value,
                reason,
            } => NaxleError::InvalidParameter {
                name: rename(&name),
                value,
                reason,
            },
            NaxleError::DimensionMismatch {
                what,
                expected,
                found,
            } => NaxleError::DimensionMismatch {
                what: rename(&what),
                expected,
                found,
            },
            NaxleError::NonFiniteInput { what, index, value } => NaxleError::NonFiniteInput {
                what: rename(&what),
                index,
                value,
            },
            other => other,
        }
    }

    /// The error with `prefix.` put before the field it names (`kp` → `drive.kp`); an empty
    /// prefix changes nothing.
    pub fn prefixed(self, prefix: &str) -> NaxleError {
        if prefix.is_empty() {
            return self;
        }
        self.renamed(|name| format!("{prefix}.{name}"))
    }
}

/// Result alias of naxle-core.
pub type Result<T, E = NaxleError> = std::result::Result<T, E>;

pub(crate) fn invalid(
    name: impl Into<String>,
    value: impl ToString,
    reason: impl Into<String>,
) -> NaxleError {
    NaxleError::InvalidParameter {
        name: name.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// Checks that `x` has length `expected`.
pub(crate) fn check_len(what: &str, x: &[f64], expected: usize) -> Result<()> {
    if x.len() != expected {
        return Err(NaxleError::DimensionMismatch {
            what: what.into(),
            expected,
            found: x.len(),
        });
    }
    Ok(())
}

/// Checks length and finiteness of an input vector.
pub(crate) fn check_vec(what: &str, x: &[f64], expected: usize) -> Result<()> {
    check_len(what, x, expected)?;
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(NaxleError::NonFiniteInput {
            what: what.into(),
            index,
            value,
        });
    }
    Ok(())
}
