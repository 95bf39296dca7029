//! The laws a program knows, by name: the paper's six ([`Registry::paper`]) and whatever a
//! user's crate adds ([`Registry::register`]). Every command of the `slidewire` CLI, the agents,
//! the sweep, the recorder and the reports take their laws from a registry and never name one
//! of the six; a user's binary hands its own registry to the CLI and gets every command with
//! `-c <its law>`.
//!
//! A law is a [`Controller`] (the per-sample math) plus a [`LawSpec`] that names it and builds
//! it from its parameter table. Most laws need no hand-written `LawSpec`: [`LawEntry`] turns a
//! parameter struct (serde, [`LawParams`]) and a constructor into one:
//!
//! ```
//! use serde::{Deserialize, Serialize};
//! use slidewire_controller::registry::{LawEntry, LawParams, LawSetup, Registry};
//! use slidewire_controller::{ControlOutput, Controller, JointState, ParamError, ReferenceSample};
//!
//! #[derive(Clone, Debug, Default, Serialize, Deserialize)]
//! #[serde(default, deny_unknown_fields)]
//! struct Zero {}
//! impl LawParams for Zero {}
//!
//! struct ZeroLaw;
//! impl Controller for ZeroLaw {
//!     fn name(&self) -> &str { "zero" }
//!     fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
//!         let (e, edot) = (x.q - r.q, x.qdot - r.qdot);
//!         ControlOutput::new(nalgebra::Vector2::zeros(), e, edot, e, 0.0)
//!     }
//!     fn reset(&mut self) {}
//! }
//!
//! let mut registry = Registry::paper();
//! registry.register(LawEntry::new("zero", "no torque at all", |_: Zero, _: &LawSetup| {
//!     Ok::<_, ParamError>(ZeroLaw)
//! }));
//! assert!(registry.get("zero").is_ok());
//! ```
//!
//! Parameters: a `--params` TOML file has one table per law, named after the law with `-` as
//! `_` (`[anfsmc_as]`, `[pd_gravity]`); a table states only what it changes. [`ParamSet`] checks
//! every table against its law and refuses a table no registered law owns.

use std::fmt;
use std::marker::PhantomData;
use std::path::Path;
use std::sync::Arc;

use serde::Serialize;
use slidewire_plant::ArmParams;

use crate::bounds::{FixedTimeBounds, fixed_time_bounds};
pub use crate::laws::UnknownController;
use crate::laws::{
    AnfsmcAsParams, AnfsmcParams, AnftsmcParams, Controller, ControllerKind, FntsmcParams,
    NfsmcParams, SfsmcParams, anfsmc::Anfsmc, anfsmc_as::AnfsmcAs, anftsmc::Anftsmc,
    fntsmc::Fntsmc, nfsmc::Nfsmc, sfsmc::Sfsmc,
};
pub use crate::params::LawParams;
use crate::params::{ParamError, ParamFileError};
use crate::phase::SurfaceCurve;
use crate::shaping::NonsingularF;

/// What a law is built for: the plant it will control, as the plant describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawSetup {
    /// The nominal model the law may use (`M0`, `C0`, `G0`), if the scenario gives one; a law
    /// that needs it calls [`LawSetup::nominal`], which refuses a scenario without one.
    pub nominal: Option<ArmParams>,
    /// The actuator limit of eq. (3) the plant applies, N·m (`None`: an ideal actuator).
    pub actuator_limit_nm: Option<f64>,
    /// The control period `T`, s.
    pub control_period_s: f64,
}

impl LawSetup {
    /// The paper's plant: its nominal model, 1 kHz, and the given actuator limit.
    pub fn paper(actuator_limit_nm: Option<f64>) -> Self {
        Self {
            nominal: Some(ArmParams::PAPER_NOMINAL),
            actuator_limit_nm,
            control_period_s: slidewire_plant::plant::PAPER_CONTROL_PERIOD_S,
        }
    }

    /// The nominal model, or the error that says the scenario lacks one (for a law that uses
    /// `M0`, `C0`, `G0`).
    pub fn nominal(&self) -> Result<ArmParams, ParamError> {
        self.nominal.ok_or_else(|| {
            ParamError::new(
                "nominal",
                "absent",
                "this law uses the nominal model (M0, C0, G0): give the scenario a [nominal] table",
            )
        })
    }
}

/// A registered law: its name, its parameters, and how to build it.
pub trait LawSpec: Send + Sync {
    /// The command-line name (`anfsmc-as`, `pd-gravity`): lowercase, `-` between words.
    fn name(&self) -> &str;

    /// The name for humans (`ANFSMC-AS`). Default: [`name`](Self::name).
    fn title(&self) -> &str {
        self.name()
    }

    /// One line: what the law is and where it comes from.
    fn summary(&self) -> &str;

    /// The effective parameters: the law's defaults with `overrides` (its table of a
    /// `--params` file, if any) merged over them, checked.
    fn params(&self, overrides: Option<&toml::Table>) -> Result<toml::Table, ParamFileError>;

    /// The controller for `setup` with the effective parameters `params` (as
    /// [`params`](Self::params) returned them).
    fn build(
        &self,
        params: &toml::Table,
        setup: &LawSetup,
    ) -> Result<Box<dyn Controller>, ParamFileError>;

    /// The sliding surface `s = 0` as a curve for the phase-plane views, when the law has one.
    fn surface(&self, params: &toml::Table) -> Option<SurfaceCurve> {
        let _ = params;
        None
    }

    /// The fixed-time bounds of the design, when the law has them (eqs. 34, 35, 82).
    fn fixed_time_bounds(&self, params: &toml::Table) -> Option<FixedTimeBounds> {
        let _ = params;
        None
    }

    /// The actuator limit the paper's studies run this law with by default, N·m (ANFSMC-AS:
    /// its compensator exists for a saturated actuator). `None`: an ideal actuator.
    fn default_actuator_limit_nm(&self) -> Option<f64> {
        None
    }
}

/// The TOML table name of a law: its name with `-` as `_`.
pub fn table_name(law_name: &str) -> String {
    law_name.replace('-', "_")
}

/// A [`LawSpec`] made of a parameter struct `P` and a constructor `build(P, setup)`.
pub struct LawEntry<P, B> {
    name: String,
    title: String,
    summary: String,
    build: B,
    surface: Option<fn(&P) -> SurfaceCurve>,
    bounds: Option<fn(&P) -> FixedTimeBounds>,
    default_limit_nm: Option<f64>,
    params: PhantomData<fn() -> P>,
}

impl<P, B, C> LawEntry<P, B>
where
    P: LawParams,
    C: Controller + 'static,
    B: Fn(P, &LawSetup) -> Result<C, ParamError> + Send + Sync,
{
    /// The law `name` (the `-c` name), described by `summary`, built by `build`.
    pub fn new(name: impl Into<String>, summary: impl Into<String>, build: B) -> Self {
        let name = name.into();
        Self {
            title: name.clone(),
            name,
            summary: summary.into(),
            build,
            surface: None,
            bounds: None,
            default_limit_nm: None,
            params: PhantomData,
        }
    }

    /// The name for humans.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }

    /// The law's sliding surface, for the phase-plane views.
    pub fn surface(mut self, surface: fn(&P) -> SurfaceCurve) -> Self {
        self.surface = Some(surface);
        self
    }

    /// The law's fixed-time bounds.
    pub fn fixed_time_bounds(mut self, bounds: fn(&P) -> FixedTimeBounds) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// Run the paper's studies with this actuator limit by default.
    pub fn default_actuator_limit_nm(mut self, limit_nm: f64) -> Self {
        self.default_limit_nm = Some(limit_nm);
        self
    }

    fn typed(&self, params: &toml::Table) -> Result<P, ParamFileError> {
        let table = table_name(&self.name);
        let p: P = toml::Value::Table(params.clone())
            .try_into()
            .map_err(|e| ParamFileError::Parse(format!("[{table}]: {e}")))?;
        p.validate(&table)?;
        Ok(p)
    }
}

impl<P, B, C> LawSpec for LawEntry<P, B>
where
    P: LawParams,
    C: Controller + 'static,
    B: Fn(P, &LawSetup) -> Result<C, ParamError> + Send + Sync,
{
    fn name(&self) -> &str {
        &self.name
    }

    fn title(&self) -> &str {
        &self.title
    }

    fn summary(&self) -> &str {
        &self.summary
    }

    fn params(&self, overrides: Option<&toml::Table>) -> Result<toml::Table, ParamFileError> {
        let mut merged = to_table(&P::default())?;
        if let Some(o) = overrides {
            merge(&mut merged, o);
        }
        // Through the typed form and back: unknown keys and broken rules are refused here, and
        // the table holds every field.
        to_table(&self.typed(&merged)?)
    }

    fn build(
        &self,
        params: &toml::Table,
        setup: &LawSetup,
    ) -> Result<Box<dyn Controller>, ParamFileError> {
        if let Some(Err(e)) = setup.nominal.map(|n| n.validate()) {
            return Err(ParamError::new(format!("nominal.{}", e.name), e.value, e.rule).into());
        }
        let law = (self.build)(self.typed(params)?, setup)?;
        Ok(Box::new(law))
    }

    fn surface(&self, params: &toml::Table) -> Option<SurfaceCurve> {
        let f = self.surface?;
        self.typed(params).ok().map(|p| f(&p))
    }

    fn fixed_time_bounds(&self, params: &toml::Table) -> Option<FixedTimeBounds> {
        let f = self.bounds?;
        self.typed(params).ok().map(|p| f(&p))
    }

    fn default_actuator_limit_nm(&self) -> Option<f64> {
        self.default_limit_nm
    }
}

fn to_table<P: Serialize>(p: &P) -> Result<toml::Table, ParamFileError> {
    toml::Table::try_from(p).map_err(|e| ParamFileError::Parse(e.to_string()))
}

/// `over` merged into `base`: tables recursively, everything else replaced.
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (key, value) in over {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

/// A registered law: a cheap handle (clone it freely), compared and printed by name.
#[derive(Clone)]
pub struct Law(Arc<dyn LawSpec>);

impl Law {
    /// A handle on `spec`.
    pub fn new(spec: impl LawSpec + 'static) -> Self {
        Self(Arc::new(spec))
    }

    /// Its TOML table name (`anfsmc_as`).
    pub fn table(&self) -> String {
        table_name(self.0.name())
    }
}

impl std::ops::Deref for Law {
    type Target = dyn LawSpec;

    fn deref(&self) -> &Self::Target {
        &*self.0
    }
}

impl PartialEq for Law {
    fn eq(&self, other: &Self) -> bool {
        self.0.name() == other.0.name()
    }
}

impl fmt::Debug for Law {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Law({})", self.0.name())
    }
}

impl fmt::Display for Law {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name())
    }
}

impl Serialize for Law {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0.name())
    }
}

/// The laws a program knows, in the order they were registered.
#[derive(Clone, Debug, Default)]
pub struct Registry {
    laws: Vec<Law>,
}

impl Registry {
    /// No law at all.
    pub fn empty() -> Self {
        Self::default()
    }

    /// The paper's six laws, in its order: NFSMC, ANFSMC, ANFSMC-AS, SFSMC, ANFTSMC, FNTSMC.
    pub fn paper() -> Self {
        let mut r = Self::empty();
        for kind in ControllerKind::ALL {
            r.laws.push(paper_law(kind));
        }
        r
    }

    /// Adds `spec`; a law of the same name is replaced (and returned).
    pub fn register(&mut self, spec: impl LawSpec + 'static) -> Option<Law> {
        self.add(Law::new(spec))
    }

    /// Adds a law handle; a law of the same name is replaced (and returned).
    pub fn add(&mut self, law: Law) -> Option<Law> {
        match self.laws.iter_mut().find(|l| l.name() == law.name()) {
            Some(slot) => Some(std::mem::replace(slot, law)),
            None => {
                self.laws.push(law);
                None
            }
        }
    }

    /// The law called `name` (`anfsmc-as`; `anfsmc_as` too).
    pub fn get(&self, name: &str) -> Result<Law, UnknownController> {
        self.laws
            .iter()
            .find(|l| l.name() == name || l.table() == name)
            .cloned()
            .ok_or_else(|| UnknownController { name: name.to_owned(), known: self.names() })
    }

    /// The law whose parameter table is `table`.
    pub fn by_table(&self, table: &str) -> Option<Law> {
        self.laws.iter().find(|l| l.table() == table).cloned()
    }

    /// Every law, in order.
    pub fn laws(&self) -> &[Law] {
        &self.laws
    }

    /// Every law's name, comma-separated (for messages and `--help`).
    pub fn names(&self) -> String {
        self.laws.iter().map(|l| l.name().to_owned()).collect::<Vec<_>>().join(", ")
    }

    /// Parses a comma-separated list of law names.
    pub fn parse_list(&self, list: &str) -> Result<Vec<Law>, UnknownController> {
        list.split(',').map(str::trim).filter(|s| !s.is_empty()).map(|s| self.get(s)).collect()
    }
}

/// The parameter tables of a `--params` file, each checked against its registered law. Tables
/// state only what they change; [`ParamSet::effective`] merges them over the law's defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamSet {
    tables: toml::Table,
}

impl ParamSet {
    /// No overrides: every law with its own values.
    pub fn defaults() -> Self {
        Self::default()
    }

    /// Parses a parameter file's text; every table must belong to a law of `registry` and pass
    /// its checks.
    pub fn from_toml_str(text: &str, registry: &Registry) -> Result<Self, ParamFileError> {
        let tables: toml::Table =
            toml::from_str(text).map_err(|e| ParamFileError::Parse(e.to_string()))?;
        for (key, value) in &tables {
            let Some(law) = registry.by_table(key) else {
                let known: Vec<String> = registry.laws().iter().map(Law::table).collect();
                return Err(ParamFileError::Parse(format!(
                    "unknown table [{key}]: a table is named after a registered law ({})",
                    known.join(", ")
                )));
            };
            let toml::Value::Table(t) = value else {
                return Err(ParamFileError::Parse(format!(
                    "`{key}` must be a table ([{key}]), not a value"
                )));
            };
            law.params(Some(t))?;
        }
        Ok(Self { tables })
    }

    /// Reads and parses a parameter file.
    pub fn from_toml_file(path: &Path, registry: &Registry) -> Result<Self, ParamFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| ParamFileError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, registry)
    }

    /// The same set with `table` (the overrides of `law`) replaced.
    pub fn with_table(mut self, law: &Law, table: toml::Table) -> Self {
        self.tables.insert(law.table(), toml::Value::Table(table));
        self
    }

    /// What the file says of `law` (`None`: nothing).
    pub fn overrides(&self, law: &Law) -> Option<&toml::Table> {
        self.tables.get(&law.table()).and_then(toml::Value::as_table)
    }

    /// The effective parameters of `law`.
    pub fn effective(&self, law: &Law) -> Result<toml::Table, ParamFileError> {
        law.params(self.overrides(law))
    }

    /// The effective parameters of `law` as TOML text (what a run description records).
    pub fn effective_toml(&self, law: &Law) -> Result<String, ParamFileError> {
        let t = self.effective(law)?;
        toml::to_string(&t).map_err(|e| ParamFileError::Parse(e.to_string()))
    }

    /// Builds `law` for `setup` with its effective parameters.
    pub fn build(
        &self,
        law: &Law,
        setup: &LawSetup,
    ) -> Result<Box<dyn Controller>, ParamFileError> {
        law.build(&self.effective(law)?, setup)
    }

    /// Every law of `registry` with its effective parameters, one table each (what `slidewire
    /// params` prints and what the reports record). A law whose parameters are invalid is left
    /// out (its table was refused when the set was parsed).
    pub fn effective_all(&self, registry: &Registry) -> toml::Table {
        registry
            .laws()
            .iter()
            .filter_map(|l| self.effective(l).ok().map(|t| (l.table(), toml::Value::Table(t))))
            .collect()
    }

    /// [`effective_all`](Self::effective_all) as TOML text.
    pub fn to_toml_string(&self, registry: &Registry) -> String {
        toml::to_string(&self.effective_all(registry))
            .unwrap_or_else(|e| format!("# parameters could not be serialized: {e}"))
    }
}

// ---------------------------------------------------------------------------------------------
// The paper's six laws as registry entries (their `LawParams` impls are beside each law).

fn nfsm_curve(d: &crate::laws::NfsmDesign) -> SurfaceCurve {
    SurfaceCurve::Nfsm { f: NonsingularF::new(d.delta), beta: d.beta, c1: d.c1, c2: d.c2 }
}

/// The registry entry of one of the paper's laws.
pub fn paper_law(kind: ControllerKind) -> Law {
    let (name, title) = (kind.as_str(), kind.paper_name());
    match kind {
        ControllerKind::Nfsmc => Law::new(
            LawEntry::new(name, "Sai et al. Section 3.1: NFSMC, eqs. (17)-(31)", |p, s| {
                Nfsmc::new(p, s.nominal()?)
            })
            .title(title)
            .surface(|p: &NfsmcParams| nfsm_curve(&p.design))
            .fixed_time_bounds(|p| fixed_time_bounds(&p.design, None)),
        ),
        ControllerKind::Anfsmc => Law::new(
            LawEntry::new(
                name,
                "Sai et al. Section 3.2: adaptive NFSMC, eqs. (60)-(62)",
                |p, s| Anfsmc::new(p, s.nominal()?),
            )
            .title(title)
            .surface(|p: &AnfsmcParams| nfsm_curve(&p.design))
            .fixed_time_bounds(|p| fixed_time_bounds(&p.design, None)),
        ),
        ControllerKind::AnfsmcAs => Law::new(
            LawEntry::new(
                name,
                "Sai et al. Section 3.3: ANFSMC with the saturation compensator, eqs. (71)-(74)",
                |p, s| AnfsmcAs::new(p, s.nominal()?, s.actuator_limit_nm),
            )
            .title(title)
            .surface(|p: &AnfsmcAsParams| nfsm_curve(&p.anfsmc.design))
            .fixed_time_bounds(|p| fixed_time_bounds(&p.anfsmc.design, Some(&p.compensator)))
            .default_actuator_limit_nm(slidewire_plant::plant::PAPER_TORQUE_LIMIT_NM),
        ),
        ControllerKind::Sfsmc => Law::new(
            LawEntry::new(name, "baseline SFSMC of Sai et al., eq. (86), Table 2", |p, s| {
                Sfsmc::new(p, s.nominal()?)
            })
            .title(title)
            .surface(|p: &SfsmcParams| SurfaceCurve::Nfsm {
                f: NonsingularF::new(p.delta),
                beta: p.beta,
                c1: p.c1,
                c2: p.c2,
            }),
        ),
        ControllerKind::Anftsmc => Law::new(
            LawEntry::new(name, "baseline ANFTSMC of Sai et al., eq. (87), Table 2", |p, s| {
                Anftsmc::new(p, s.nominal()?)
            })
            .title(title)
            .surface(|p: &AnftsmcParams| SurfaceCurve::Anftsm {
                alpha: p.alpha,
                beta: p.beta,
                k1: p.k1,
                k2: p.k2,
            }),
        ),
        ControllerKind::Fntsmc => Law::new(
            LawEntry::new(name, "baseline FNTSMC of Sai et al., eq. (88), Table 2", |p, s| {
                Fntsmc::new(p, s.nominal()?)
            })
            .title(title)
            .surface(|p: &FntsmcParams| SurfaceCurve::Fntsm { gamma1: p.gamma1, gamma2: p.gamma2 }),
        ),
    }
}

impl ControllerKind {
    /// This paper law's registry entry.
    pub fn law(self) -> Law {
        paper_law(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_registry_holds_the_six_laws_in_order() {
        let r = Registry::paper();
        let names: Vec<&str> = r.laws().iter().map(|l| l.name()).collect();
        assert_eq!(names, ["nfsmc", "anfsmc", "anfsmc-as", "sfsmc", "anftsmc", "fntsmc"]);
        assert_eq!(r.get("anfsmc_as").unwrap().title(), "ANFSMC-AS");
        let err = r.get("pid").unwrap_err();
        assert!(err.to_string().contains("anfsmc-as"), "{err}");
    }

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let r = Registry::paper();
        let p = ParamSet::defaults();
        let text = p.to_toml_string(&r);
        let back = ParamSet::from_toml_str(&text, &r).unwrap();
        for law in r.laws() {
            assert_eq!(back.effective(law).unwrap(), p.effective(law).unwrap(), "{law}");
        }
    }

    #[test]
    fn a_partial_file_overrides_only_what_it_states() {
        let r = Registry::paper();
        let law = r.get("anfsmc").unwrap();
        let p = ParamSet::from_toml_str("[anfsmc.design]\nbeta = 1.5\n", &r).unwrap();
        let eff = p.effective(&law).unwrap();
        let typed: AnfsmcParams = toml::Value::Table(eff).try_into().unwrap();
        let mut expected = AnfsmcParams::default();
        expected.design.beta = 1.5;
        assert_eq!(typed, expected);
    }

    #[test]
    fn unknown_keys_tables_and_bad_files_are_errors() {
        let r = Registry::paper();
        let err = ParamSet::from_toml_str("[anfsmc.design]\nbetta = 1.5\n", &r).unwrap_err();
        assert!(err.to_string().contains("betta"), "{err}");
        let err = ParamSet::from_toml_str("[pd_gravity]\nkp = 1.0\n", &r).unwrap_err();
        assert!(err.to_string().contains("unknown table [pd_gravity]"), "{err}");
        let err = ParamSet::from_toml_str("anfsmc = 3\n", &r).unwrap_err();
        assert!(err.to_string().contains("must be a table"), "{err}");
        let err = ParamSet::from_toml_file(Path::new("/nonexistent/params.toml"), &r).unwrap_err();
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
        let r = Registry::paper();
        for (text, path) in cases {
            match ParamSet::from_toml_str(text, &r) {
                Err(ParamFileError::Invalid(e)) => assert_eq!(e.path, path, "for {text:?}: {e}"),
                other => panic!("{text:?} should be rejected naming {path}, got {other:?}"),
            }
        }
    }

    #[test]
    fn alpha_0_2_is_accepted_with_a_guard() {
        let r = Registry::paper();
        let p = ParamSet::from_toml_str("[anftsmc]\nalpha = 0.2\n", &r).unwrap();
        let eff = p.effective(&r.get("anftsmc").unwrap()).unwrap();
        let typed: AnftsmcParams = toml::Value::Table(eff).try_into().unwrap();
        assert_eq!(typed.alpha, 0.2);
        assert!(typed.singularity_floor > 0.0);
    }

    #[test]
    fn a_user_law_registers_beside_the_papers_and_replaces_by_name() {
        #[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
        #[serde(default, deny_unknown_fields)]
        struct Gain {
            k: f64,
        }
        impl LawParams for Gain {
            fn validate(&self, table: &str) -> Result<(), ParamError> {
                if self.k >= 0.0 {
                    Ok(())
                } else {
                    Err(ParamError::new(format!("{table}.k"), self.k, "must be ≥ 0"))
                }
            }
        }
        let mut r = Registry::paper();
        let entry = |name: &str| {
            LawEntry::new(name, "test", |p: Gain, s: &LawSetup| {
                let _ = (p.k, s.control_period_s);
                Fntsmc::new(FntsmcParams::default(), s.nominal()?)
            })
        };
        assert!(r.register(entry("my-law")).is_none());
        assert!(r.register(entry("my-law")).is_some(), "same name: replaced");
        assert_eq!(r.laws().len(), 7);
        let p = ParamSet::from_toml_str("[my_law]\nk = 2.0\n", &r).unwrap();
        let law = r.get("my-law").unwrap();
        assert_eq!(p.effective(&law).unwrap().get("k"), Some(&toml::Value::Float(2.0)));
        match ParamSet::from_toml_str("[my_law]\nk = -1.0\n", &r) {
            Err(ParamFileError::Invalid(e)) => assert_eq!(e.path, "my_law.k"),
            other => panic!("{other:?}"),
        }
        let err = ParamSet::from_toml_str("[my_law]\nkk = 1.0\n", &r).unwrap_err();
        assert!(err.to_string().contains("[my_law]") && err.to_string().contains("kk"), "{err}");
        assert!(p.build(&law, &LawSetup::paper(None)).is_ok());
    }
}
