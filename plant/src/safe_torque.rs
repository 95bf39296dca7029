//! The torque an actuator applies when it has no valid command (watchdog, lockstep timeout,
//! or before the first command of a delayed loop).

use serde::{Deserialize, Serialize};

use crate::{ArmParams, Vec2};

/// Safe-torque policy of the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafeTorque {
    /// Apply zero torque (the arm falls under gravity, but nothing drives it).
    #[default]
    Zero,
    /// Hold against gravity with the nominal model: `τ = G0(q)`.
    GravityHold,
}

impl SafeTorque {
    /// The safe torque at configuration `q`, N·m, using the `nominal` model (before saturation).
    pub fn torque(&self, nominal: &ArmParams, q: &Vec2) -> Vec2 {
        match self {
            Self::Zero => Vec2::zeros(),
            Self::GravityHold => nominal.gravity(q),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gravity_hold_cancels_nominal_gravity() {
        let q = Vec2::new(0.3, -1.1);
        let nominal = ArmParams::PAPER_NOMINAL;
        assert_eq!(SafeTorque::GravityHold.torque(&nominal, &q), nominal.gravity(&q));
        assert_eq!(SafeTorque::Zero.torque(&nominal, &q), Vec2::zeros());
    }
}
