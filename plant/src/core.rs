//! The plant core's trait: what the loop (offline, or the plant agent) needs of a plant, so that
//! the paper's simulated arm, a user's own simulator and a real arm's driver are served the same
//! way: same protocol, watchdog, safe torque, run identity and recording.
//!
//! A plant is found by name in a [`Plants`] registry (`--plant NAME`), like a law in the
//! controller's registry: [`Plants::paper`] holds the paper's simulated arm as `arm`, and a
//! user's program adds its own with [`Plants::register`].

use std::fmt;
use std::sync::Arc;

use crate::{PlantConfig, PlantError, PlantState, SimulatedArm, Vec2};

/// A plant the loop drives, one control period at a time.
///
/// The contract, per sample `k`:
/// 1. [`state`](Plant::state) gives `q(t_k)`, `q̇(t_k)` (and `k`, `t_k = k·T`): the
///    simulated state, or a real arm's newest measurement;
/// 2. the loop computes the command, applies the actuator limit of the scenario (eq. 3) and
///    calls [`step`](Plant::step) with the torque the actuator applies, `sat(u(k))`;
/// 3. `step` holds that torque for one period and advances to `k + 1` (a simulator integrates
///    over `[t_k, t_{k+1})`; a driver hands the torque to the arm and returns, the plant agent's
///    real-time loop pacing the periods).
///
/// `step` never panics: a non-finite state, a driver fault, an emergency stop are a
/// [`PlantError`] (the run ends there with its reason). [`reset`](Plant::reset) returns to the
/// initial state and `k = 0`.
pub trait Plant: Send {
    /// The state at the current sample.
    fn state(&self) -> PlantState;
    /// Applies `tau_applied_nm` (already saturated) for one period and advances.
    fn step(&mut self, tau_applied_nm: Vec2) -> Result<(), PlantError>;
    /// Back to the initial state, `k = 0`.
    fn reset(&mut self);
}

impl Plant for SimulatedArm {
    fn state(&self) -> PlantState {
        SimulatedArm::state(self)
    }
    fn step(&mut self, tau_applied_nm: Vec2) -> Result<(), PlantError> {
        // Saturating a saturated torque changes no bit: the arm's own eq. (3) is a no-op here.
        SimulatedArm::step(self, tau_applied_nm).map(drop)
    }
    fn reset(&mut self) {
        SimulatedArm::reset(self);
    }
}

type Build = dyn Fn(&PlantConfig) -> Result<Box<dyn Plant>, PlantError> + Send + Sync;

/// A registered plant: its name, what it is, and how to build it for a scenario's plant
/// configuration (period, sub-steps, arm, disturbance, initial state, actuator).
#[derive(Clone)]
pub struct PlantEntry {
    name: Arc<str>,
    summary: Arc<str>,
    build: Arc<Build>,
}

impl PlantEntry {
    /// A plant named `name` (lowercase, `-` between words), built by `build`.
    pub fn new<P: Plant + 'static>(
        name: &str,
        summary: &str,
        build: impl Fn(&PlantConfig) -> Result<P, PlantError> + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            summary: summary.into(),
            build: Arc::new(move |c| Ok(Box::new(build(c)?) as Box<dyn Plant>)),
        }
    }

    /// The paper's simulated arm (eq. 83 with RK4 sub-steps, Section 4), named `arm`.
    pub fn simulated_arm() -> Self {
        Self::new(SIMULATED_ARM, "the simulated 2-link arm of Sai et al. (eq. 83, RK4)", |c| {
            SimulatedArm::new(c.clone())
        })
    }

    /// Its name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// One line on what it is.
    pub fn summary(&self) -> &str {
        &self.summary
    }

    /// A plant at the initial state of `config`.
    pub fn build(&self, config: &PlantConfig) -> Result<Box<dyn Plant>, PlantError> {
        config.validate()?;
        (self.build)(config)
    }
}

impl Default for PlantEntry {
    fn default() -> Self {
        Self::simulated_arm()
    }
}

impl fmt::Debug for PlantEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PlantEntry({})", self.name)
    }
}

impl PartialEq for PlantEntry {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

/// The name of the paper's simulated arm.
pub const SIMULATED_ARM: &str = "arm";

/// The plants a program knows, by name.
#[derive(Clone, Debug)]
pub struct Plants {
    entries: Vec<PlantEntry>,
}

impl Default for Plants {
    fn default() -> Self {
        Self::paper()
    }
}

/// No plant of that name is registered.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("no plant `{name}`: registered are {}", known.join(", "))]
pub struct UnknownPlant {
    /// The name asked for.
    pub name: String,
    /// The registered names.
    pub known: Vec<String>,
}

impl Plants {
    /// The paper's simulated arm only.
    pub fn paper() -> Self {
        Self { entries: vec![PlantEntry::simulated_arm()] }
    }

    /// Adds `entry`, replacing a plant of the same name.
    pub fn register(mut self, entry: PlantEntry) -> Self {
        self.entries.retain(|e| e.name() != entry.name());
        self.entries.push(entry);
        self
    }

    /// The plant named `name`.
    pub fn get(&self, name: &str) -> Result<PlantEntry, UnknownPlant> {
        self.entries.iter().find(|e| e.name() == name).cloned().ok_or_else(|| UnknownPlant {
            name: name.to_owned(),
            known: self.entries.iter().map(|e| e.name().to_owned()).collect(),
        })
    }

    /// Every registered plant, in registration order.
    pub fn entries(&self) -> &[PlantEntry] {
        &self.entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::saturate;

    #[test]
    fn the_simulated_arm_through_the_trait_is_the_arm() {
        let config = PlantConfig { torque_limit_nm: Some(5.0), ..PlantConfig::default() };
        let mut direct = SimulatedArm::new(config.clone()).unwrap();
        let mut boxed = Plants::paper().get("arm").unwrap().build(&config).unwrap();
        for k in 0..200 {
            let u = Vec2::new(10.0 * crate::math::sin(f64::from(k)), -3.0);
            direct.step(u).unwrap();
            boxed.step(saturate(&u, config.torque_limit_nm)).unwrap();
            assert_eq!(boxed.state(), direct.state());
        }
        boxed.reset();
        assert_eq!(boxed.state().k, 0);
    }

    #[test]
    fn plants_are_found_by_name_and_replaced_by_name() {
        let plants = Plants::paper();
        let err = plants.get("payload").unwrap_err();
        assert_eq!(err.known, ["arm"]);
        let again =
            plants.register(PlantEntry::new("arm", "another", |c| SimulatedArm::new(c.clone())));
        assert_eq!(again.entries().len(), 1);
        assert_eq!(again.get("arm").unwrap().summary(), "another");
        let bad = PlantConfig { substeps: 0, ..PlantConfig::default() };
        assert!(again.get("arm").unwrap().build(&bad).is_err());
    }
}
