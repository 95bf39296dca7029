//! Parameter sets of all controllers, loaded from TOML, and their validation.
//!
//! Every law has a plain parameter struct whose `Default` is the paper's value set (Table 1 or
//! Table 2, as fixed by the interpretation doc). A parameter file has one table per
//! controller and states only what it changes; anything not stated keeps the paper's value,
//! unknown keys are an error, and the effective set is written into every report:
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

use std::path::Path;

use serde::{Deserialize, Serialize};
use slidewire_plant::ArmParams;

use crate::laws::{
    AnfsmcAsParams, AnfsmcParams, AnftsmcParams, Controller, ControllerKind, FntsmcParams,
    NfsmcParams, SfsmcParams, anfsmc::Anfsmc, anfsmc_as::AnfsmcAs, anftsmc::Anftsmc,
    fntsmc::Fntsmc, nfsmc::Nfsmc, sfsmc::Sfsmc,
};

/// The parameters of every controller (one TOML table each).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerParams {
    /// Section 3.1.
    pub nfsmc: NfsmcParams,
    /// Section 3.2.
    pub anfsmc: AnfsmcParams,
    /// Section 3.3.
    pub anfsmc_as: AnfsmcAsParams,
    /// Eq. (86), Table 2.
    pub sfsmc: SfsmcParams,
    /// Eq. (87), Table 2.
    pub anftsmc: AnftsmcParams,
    /// Eq. (88), Table 2.
    pub fntsmc: FntsmcParams,
}

impl ControllerParams {
    /// Parses a TOML parameter file's text (see the module docs for the layout).
    pub fn from_toml_str(text: &str) -> Result<Self, ParamFileError> {
        let params: Self =
            toml::from_str(text).map_err(|e| ParamFileError::Parse(e.to_string()))?;
        params.validate()?;
        Ok(params)
    }

    /// Reads and parses a TOML parameter file.
    pub fn from_toml_file(path: &Path) -> Result<Self, ParamFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamFileError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text)
    }

    /// The whole set as TOML text (what a report or a run description records).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self)
            .unwrap_or_else(|e| format!("# parameters could not be serialized: {e}"))
    }

    /// The parameters of one controller as TOML text.
    pub fn to_toml_string_for(&self, kind: ControllerKind) -> String {
        let table = match kind {
            ControllerKind::Nfsmc => toml::to_string(&self.nfsmc),
            ControllerKind::Anfsmc => toml::to_string(&self.anfsmc),
            ControllerKind::AnfsmcAs => toml::to_string(&self.anfsmc_as),
            ControllerKind::Sfsmc => toml::to_string(&self.sfsmc),
            ControllerKind::Anftsmc => toml::to_string(&self.anftsmc),
            ControllerKind::Fntsmc => toml::to_string(&self.fntsmc),
        };
        table.unwrap_or_else(|e| format!("# parameters could not be serialized: {e}"))
    }

    /// Checks every table; the first violated rule is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.nfsmc.validate("nfsmc")?;
        self.anfsmc.validate("anfsmc")?;
        self.anfsmc_as.validate("anfsmc_as")?;
        self.sfsmc.validate("sfsmc")?;
        self.anftsmc.validate("anftsmc")?;
        self.fntsmc.validate("fntsmc")
    }

    /// Builds the controller `kind` for an arm whose nominal model is `nominal`.
    ///
    /// `actuator_limit_nm` is the configured actuator limit (eq. 3), which ANFSMC-AS needs to
    /// form its saturation error `Δu = u − sat(u)`; the other laws ignore it.
    pub fn build(
        &self,
        kind: ControllerKind,
        nominal: ArmParams,
        actuator_limit_nm: Option<f64>,
    ) -> Result<Box<dyn Controller>, ParamError> {
        if let Err(e) = nominal.validate() {
            return Err(ParamError::new("nominal", e.value, e.rule));
        }
        Ok(match kind {
            ControllerKind::Nfsmc => Box::new(Nfsmc::new(self.nfsmc.clone(), nominal)?),
            ControllerKind::Anfsmc => Box::new(Anfsmc::new(self.anfsmc.clone(), nominal)?),
            ControllerKind::AnfsmcAs => {
                Box::new(AnfsmcAs::new(self.anfsmc_as.clone(), nominal, actuator_limit_nm)?)
            }
            ControllerKind::Sfsmc => Box::new(Sfsmc::new(self.sfsmc.clone(), nominal)?),
            ControllerKind::Anftsmc => Box::new(Anftsmc::new(self.anftsmc.clone(), nominal)?),
            ControllerKind::Fntsmc => Box::new(Fntsmc::new(self.fntsmc.clone(), nominal)?),
        })
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let p = ControllerParams::default();
        p.validate().unwrap();
        let text = p.to_toml_string();
        let back = ControllerParams::from_toml_str(&text).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn a_partial_file_overrides_only_what_it_states() {
        let p = ControllerParams::from_toml_str("[anfsmc.design]\nbeta = 1.5\n").unwrap();
        assert_eq!(p.anfsmc.design.beta, 1.5);
        let mut expected = ControllerParams::default();
        expected.anfsmc.design.beta = 1.5;
        assert_eq!(p, expected);
    }

    #[test]
    fn unknown_keys_and_bad_files_are_errors() {
        let err = ControllerParams::from_toml_str("[anfsmc.design]\nbetta = 1.5\n").unwrap_err();
        assert!(err.to_string().contains("betta"), "{err}");
        let err =
            ControllerParams::from_toml_file(Path::new("/nonexistent/params.toml")).unwrap_err();
        assert!(matches!(err, ParamFileError::Read { .. }), "{err}");
    }

    /// One case per rule: the TOML that breaks it and the path the error must name.
    #[test]
    fn every_rule_is_reported_with_its_parameter() {
        let cases = [
            ("[nfsmc.design]\ndelta = 0.5", "nfsmc.design.delta"),
            ("[nfsmc.design]\ndelta = 0.0", "nfsmc.design.delta"),
            ("[anfsmc.design]\nbeta = 1.0", "anfsmc.design.beta"),
            ("[anfsmc.design]\nv1 = 0.9", "anfsmc.design.v1"),
            ("[anfsmc.design]\nv2 = 1.0", "anfsmc.design.v2"),
            ("[anfsmc.design]\nv2 = 0.0", "anfsmc.design.v2"),
            ("[nfsmc.design]\nm1 = 0.2\nm2 = 0.09", "nfsmc.design.m1"),
            ("[nfsmc.design]\nm1 = -0.1", "nfsmc.design.m1"),
            ("[nfsmc.design]\nkp = [5.0, 0.0]", "nfsmc.design.kp"),
            ("[nfsmc.design]\nkd = [-1.0, 5.0]", "nfsmc.design.kd"),
            ("[nfsmc.design]\nc1 = [5.0, -5.0]", "nfsmc.design.c1"),
            ("[nfsmc.design]\nc2 = [0.0, 5.0]", "nfsmc.design.c2"),
            ("[nfsmc.design]\nepsilon0 = 0.0", "nfsmc.design.epsilon0"),
            ("[nfsmc]\nb = [9.5, 0.0, 2.8]", "nfsmc.b"),
            ("[anfsmc]\nmu = [0.67, -1.0, 0.67]", "anfsmc.mu"),
            ("[anfsmc]\nb_hat_init = [-1.0, 0.0, 0.0]", "anfsmc.b_hat_init"),
            ("[anfsmc_as.compensator]\nkc = 0.6", "anfsmc_as.compensator.kc"),
            ("[anfsmc_as.compensator]\nka = 1.0", "anfsmc_as.compensator.ka"),
            ("[anfsmc_as.compensator]\nkc = 0.0", "anfsmc_as.compensator.kc"),
            ("[anfsmc_as.compensator]\nkb = 0.0", "anfsmc_as.compensator.kb"),
            ("[anfsmc_as.compensator]\nomega = [0.5, 0.0]", "anfsmc_as.compensator.omega"),
            (
                "[anfsmc_as.compensator]\nzeta_threshold = 0.0",
                "anfsmc_as.compensator.zeta_threshold",
            ),
            ("[anfsmc_as.anfsmc.design]\nbeta = 0.5", "anfsmc_as.anfsmc.design.beta"),
            ("[sfsmc]\ndelta = 0.4", "sfsmc.delta"),
            ("[sfsmc]\nbeta = 0.9", "sfsmc.beta"),
            ("[sfsmc]\na0 = 0.0", "sfsmc.a0"),
            ("[sfsmc]\nk1 = [0.0, 5.0]", "sfsmc.k1"),
            ("[sfsmc]\nm1 = 0.3", "sfsmc.m1"),
            ("[sfsmc]\nv2 = 1.5", "sfsmc.v2"),
            ("[anftsmc]\nbeta = 2.5", "anftsmc.beta"),
            ("[anftsmc]\nalpha = 1.5", "anftsmc.alpha"),
            ("[anftsmc]\nalpha = 0.2\nsingularity_floor = 0.0", "anftsmc.singularity_floor"),
            ("[anftsmc]\nk = 0.0", "anftsmc.k"),
            ("[anftsmc]\nlambda = [0.01, 0.01, 0.0]", "anftsmc.lambda"),
            ("[anftsmc]\neta = -0.5", "anftsmc.eta"),
            ("[fntsmc]\ngamma2 = [2.0, 1.6]", "fntsmc.gamma2"),
            ("[fntsmc]\ngamma1 = [1.5, 2.0]", "fntsmc.gamma1"),
            ("[fntsmc]\nbig_m1 = 0.0", "fntsmc.big_m1"),
            ("[fntsmc]\nb = [12.0, 2.2, -2.8]", "fntsmc.b"),
        ];
        for (text, path) in cases {
            match ControllerParams::from_toml_str(text) {
                Err(ParamFileError::Invalid(e)) => assert_eq!(e.path, path, "for {text:?}: {e}"),
                other => panic!("{text:?} should be rejected naming {path}, got {other:?}"),
            }
        }
    }

    #[test]
    fn alpha_0_2_is_accepted_with_a_guard() {
        let p = ControllerParams::from_toml_str("[anftsmc]\nalpha = 0.2\n").unwrap();
        assert_eq!(p.anftsmc.alpha, 0.2);
        assert!(p.anftsmc.singularity_floor > 0.0);
    }
}
