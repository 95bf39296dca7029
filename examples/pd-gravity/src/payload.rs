//! A plant of a user's own: the paper's arm picking up a payload mid-run. From
//! [`PICKUP_S`] on, link 2 carries [`PAYLOAD_KG`] more at its tip (its mass grows by that, its
//! inertia by `PAYLOAD_KG · l2²`); the laws still know only the nominal model of the scenario.

use slidewire_plant::integrator::{JointState, rk4_step};
use slidewire_plant::{ArmParams, Plant, PlantConfig, PlantEntry, PlantError, PlantState, Vec2};

/// Mass picked up, kg.
pub const PAYLOAD_KG: f64 = 1.0;
/// When it is picked up, s.
pub const PICKUP_S: f64 = 3.0;

/// The arm of the scenario, which picks up the payload at [`PICKUP_S`].
pub struct PayloadArm {
    config: PlantConfig,
    k: u64,
    x: JointState,
}

impl PayloadArm {
    /// At the scenario's initial state.
    pub fn new(config: &PlantConfig) -> Self {
        let x = JointState { q: config.q0_rad.into(), qdot: config.qdot0_rad_s.into() };
        Self { config: config.clone(), k: 0, x }
    }

    /// The arm at `t_s`: the scenario's, plus the payload from the pickup on.
    pub fn arm_at(&self, t_s: f64) -> ArmParams {
        let mut arm = self.config.arm;
        if t_s >= PICKUP_S {
            arm.m2_kg += PAYLOAD_KG;
            arm.i2_kg_m2 += PAYLOAD_KG * arm.l2_m * arm.l2_m;
        }
        arm
    }
}

impl Plant for PayloadArm {
    fn state(&self) -> PlantState {
        let t_s = self.config.sample_time_s(self.k);
        PlantState { k: self.k, t_s, q: self.x.q, qdot: self.x.qdot }
    }

    fn step(&mut self, tau_nm: Vec2) -> Result<(), PlantError> {
        let t_k = self.config.sample_time_s(self.k);
        let (arm, disturbance) = (self.arm_at(t_k), self.config.disturbance);
        let accel = |t: f64, q: &Vec2, qdot: &Vec2| {
            arm.forward_dynamics(q, qdot, &(tau_nm + disturbance.torque(t)))
        };
        let h = self.config.control_period_s / f64::from(self.config.substeps);
        let mut x = self.x;
        for j in 0..self.config.substeps {
            x = rk4_step(&accel, t_k + f64::from(j) * h, &x, h);
        }
        if !x.q.iter().chain(x.qdot.iter()).all(|v| v.is_finite()) {
            let (q, qdot) = (self.x.q.into(), self.x.qdot.into());
            return Err(PlantError::NonFiniteState { k: self.k, t_s: t_k, q, qdot });
        }
        self.x = x;
        self.k += 1;
        Ok(())
    }

    fn reset(&mut self) {
        *self = Self::new(&self.config);
    }
}

/// The registry entry: `--plant payload`.
pub fn entry() -> PlantEntry {
    PlantEntry::new("payload", "the scenario's arm picking up 1 kg at t = 3 s", |c| {
        Ok(PayloadArm::new(c))
    })
}
