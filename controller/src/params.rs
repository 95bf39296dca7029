//! Parameter errors and the checks the laws' parameter structs use.
//!
//! Every law has a plain parameter struct whose `Default` is the paper's value set (Table 1 or
//! Table 2, as fixed by the interpretation doc). A parameter file has one table per
//! controller and states only what it changes; anything not stated keeps the paper's value,
//! unknown keys are an error, and the effective set is written into every report. The file is
//! read by [`ParamSet`](crate::registry::ParamSet) against the registered laws:
//!
//! ```toml
//! [anfsmc.design]
//! beta = 1.9
//! kp = [5.0, 5.0]
//!
//! [anfsmc_as.compensator]
//! kc = 0.2
//!
//! [anftsmc]
//! alpha = 2.0
//! ```

/// A parameter breaks a rule of the paper. `path` is the TOML path, e.g. `anfsmc.design.delta`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid parameter `{path}` = {value}: {rule}")]
pub struct ParamError {
    /// Dotted path of the parameter in the TOML file.
    pub path: String,
    /// The rejected value, as text.
    pub value: String,
    /// The rule it breaks, with its source.
    pub rule: String,
}

impl ParamError {
    /// A new error for `path`.
    pub fn new(
        path: impl Into<String>,
        value: impl std::fmt::Display,
        rule: impl Into<String>,
    ) -> Self {
        Self { path: path.into(), value: value.to_string(), rule: rule.into() }
    }
}

/// A parameter file could not be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamFileError {
    /// The file could not be read.
    #[error("cannot read parameter file {path}: {message}")]
    Read {
        /// The path given.
        path: String,
        /// The OS error.
        message: String,
    },
    /// The TOML is malformed or has unknown keys.
    #[error("parameter file is not valid: {0}")]
    Parse(String),
    /// A value breaks a rule.
    #[error(transparent)]
    Invalid(#[from] ParamError),
}

/// Small helpers that turn a rule into a [`ParamError`] naming `prefix.name`.
pub(crate) struct Check<'a> {
    prefix: &'a str,
}

impl<'a> Check<'a> {
    pub(crate) fn new(prefix: &'a str) -> Self {
        Self { prefix }
    }

    fn path(&self, name: &str) -> String {
        if self.prefix.is_empty() { name.to_owned() } else { format!("{}.{name}", self.prefix) }
    }

    pub(crate) fn fail(&self, name: &str, value: impl std::fmt::Display, rule: &str) -> ParamError {
        ParamError::new(self.path(name), value, rule)
    }

    /// `v` finite and `> 0`.
    pub(crate) fn positive(&self, name: &str, v: f64, source: &str) -> Result<(), ParamError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.fail(name, v, &format!("must be finite and > 0 ({source})")))
        }
    }

    /// Every entry finite and `> 0` (a positive-definite diagonal gain matrix).
    pub(crate) fn positive_diag(
        &self,
        name: &str,
        v: &[f64],
        source: &str,
    ) -> Result<(), ParamError> {
        match v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            None => Ok(()),
            Some(x) => Err(self.fail(
                name,
                x,
                &format!("every diagonal entry must be finite and > 0: a positive-definite gain ({source})"),
            )),
        }
    }

    /// Every entry finite and `≥ 0`.
    pub(crate) fn non_negative(
        &self,
        name: &str,
        v: &[f64],
        source: &str,
    ) -> Result<(), ParamError> {
        match v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
            None => Ok(()),
            Some(x) => Err(self.fail(name, x, &format!("must be finite and ≥ 0 ({source})"))),
        }
    }

    /// Every entry finite.
    pub(crate) fn finite(&self, name: &str, v: &[f64]) -> Result<(), ParamError> {
        match v.iter().find(|x| !x.is_finite()) {
            None => Ok(()),
            Some(x) => Err(self.fail(name, x, "must be finite")),
        }
    }

    /// `lo < v < hi`.
    pub(crate) fn open_interval(
        &self,
        name: &str,
        v: f64,
        lo: f64,
        hi: f64,
        source: &str,
    ) -> Result<(), ParamError> {
        if v.is_finite() && v > lo && v < hi {
            Ok(())
        } else {
            Err(self.fail(name, v, &format!("must lie in ({lo}, {hi}) ({source})")))
        }
    }

    /// `v > lo`.
    pub(crate) fn greater(
        &self,
        name: &str,
        v: f64,
        lo: f64,
        source: &str,
    ) -> Result<(), ParamError> {
        if v.is_finite() && v > lo {
            Ok(())
        } else {
            Err(self.fail(name, v, &format!("must be finite and > {lo} ({source})")))
        }
    }
}

/// A law's parameter table: plain serde data whose `Default` is the law's own values.
///
/// Use `#[serde(default, deny_unknown_fields)]` so that a file states only what it changes and a
/// misspelt key is an error that names it.
pub trait LawParams:
    Clone + Default + serde::Serialize + serde::de::DeserializeOwned + Send + Sync + 'static
{
    /// Checks every rule; `table` is the TOML path of this table (`pd_gravity`), to be put in
    /// front of the field's name in the error (`pd_gravity.kp`).
    fn validate(&self, table: &str) -> Result<(), ParamError> {
        let _ = table;
        Ok(())
    }
}
