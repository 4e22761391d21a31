//! Actuators (§5): ideal torque sources or DC motors with a gearbox, one per wheel.
//!
//! Armature circuit `L_a di/dt = u − R_a i − K_b N φ̇`, output torque `τ = η N K_t i`, supply
//! `|u| ≤ U_max`. With `L_a = 0` the current is algebraic, `i = (u − K_b N φ̇)/R_a`.

use crate::params::{check_positive, Validate, Violation};
use crate::real::{self, Real};

/// Parameters of one geared DC motor (both wheels use the same motor).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct DcMotor<T: Real = f64> {
    /// Armature resistance `R_a`, Ω. Default 0.71.
    pub resistance: T,
    /// Armature inductance `L_a`, H. Default 0.66e-3; 0 makes the current algebraic.
    pub inductance: T,
    /// Torque constant `K_t`, N·m/A (motor side). Default 0.0292.
    pub torque_constant: T,
    /// Back-EMF constant `K_b`, V·s/rad (motor side). Default 0.0292.
    pub back_emf_constant: T,
    /// Gear ratio `N` (motor turns per wheel turn). Default 38.3.
    pub gear_ratio: T,
    /// Gearbox efficiency `η`, in (0, 1]. Default 0.9.
    pub efficiency: T,
    /// Supply limit `U_max`, V: the applied voltage is clipped to ±U_max. Default 24.
    pub voltage_limit: T,
}

impl<T: Real> Default for DcMotor<T> {
    fn default() -> Self {
        Self {
            resistance: T::of(0.71),
            inductance: T::of(0.66e-3),
            torque_constant: T::of(0.0292),
            back_emf_constant: T::of(0.0292),
            gear_ratio: T::of(38.3),
            efficiency: T::of(0.9),
            voltage_limit: T::of(24.0),
        }
    }
}

impl<T: Real> DcMotor<T> {
    /// Applied voltage after the supply limit, V.
    #[inline]
    pub fn clip(&self, u: T) -> T {
        real::clamp(u, -self.voltage_limit, self.voltage_limit)
    }

    /// Wheel torque `η N K_t i` for armature current `i`, N·m.
    #[inline]
    pub fn torque(&self, current: T) -> T {
        self.efficiency * self.gear_ratio * self.torque_constant * current
    }

    /// Back-EMF `K_b N φ̇` at wheel speed `phi_dot` (rad/s), V.
    #[inline]
    pub fn back_emf(&self, phi_dot: T) -> T {
        self.back_emf_constant * self.gear_ratio * phi_dot
    }

    /// `di/dt = (u − R_a i − K_b N φ̇)/L_a`, A/s, for an inductive motor (`L_a > 0`); `u` is
    /// clipped to the supply first.
    #[inline]
    pub fn current_rate(&self, u: T, current: T, phi_dot: T) -> T {
        (self.clip(u) - self.resistance * current - self.back_emf(phi_dot)) / self.inductance
    }

    /// Algebraic current `(u − K_b N φ̇)/R_a` of a motor without inductance, A.
    #[inline]
    pub fn algebraic_current(&self, u: T, phi_dot: T) -> T {
        (self.clip(u) - self.back_emf(phi_dot)) / self.resistance
    }

    /// Whether the armature current is a state (`L_a > 0`) or algebraic (`L_a = 0`).
    #[inline]
    pub fn has_inductance(&self) -> bool {
        self.inductance > T::zero()
    }

    /// The nominal inverse model that lets a torque-commanding controller drive the motor (§5):
    /// `u = R_a τ_cmd /(η N K_t) + K_b N φ̇`, clipped to ±U_max. Exact in steady current.
    #[inline]
    pub fn voltage_for_torque(&self, tau: T, phi_dot: T) -> T {
        self.clip(self.resistance * tau / (self.efficiency * self.gear_ratio * self.torque_constant) + self.back_emf(phi_dot))
    }

    /// Steady no-load wheel speed `U/(K_b N)` at voltage `u`, rad/s.
    pub fn no_load_speed(&self, u: T) -> T {
        self.clip(u) / (self.back_emf_constant * self.gear_ratio)
    }

    /// Stall torque `η N K_t U/R_a` at voltage `u`, N·m.
    pub fn stall_torque(&self, u: T) -> T {
        self.torque(self.clip(u) / self.resistance)
    }

    /// Reports every out-of-range parameter.
    pub fn validate(&self, report: &mut dyn FnMut(Violation)) {
        check_positive("resistance", self.resistance, report);
        if !(self.inductance.is_finite() && self.inductance >= T::zero()) {
            report(Violation { key: "inductance", value: self.inductance.to_f64(), expected: "a finite number >= 0" });
        }
        check_positive("torque_constant", self.torque_constant, report);
        check_positive("back_emf_constant", self.back_emf_constant, report);
        check_positive("gear_ratio", self.gear_ratio, report);
        if !(self.efficiency > T::zero() && self.efficiency <= T::one()) {
            report(Violation { key: "efficiency", value: self.efficiency.to_f64(), expected: "a number in (0, 1]" });
        }
        check_positive("voltage_limit", self.voltage_limit, report);
    }
}

/// How wheel torques are produced.
///
/// Deliberately exhaustive (like [`crate::control::Command`]): a simulator or firmware must
/// model every kind of actuator, so adding one is a breaking change by design.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Actuator<T: Real = f64> {
    /// Torque applied exactly as commanded (the seed's comparisons).
    #[default]
    Ideal,
    /// A DC motor per wheel, driven by voltage.
    Motor(DcMotor<T>),
}

crate::params::validate_by_inherent!(DcMotor<T>);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_model_gives_commanded_torque_in_steady_current() {
        let m: DcMotor = DcMotor::default();
        for &(tau, w) in &[(0.5, 3.0), (-1.0, -2.0), (0.0, 10.0)] {
            let u = m.voltage_for_torque(tau, w);
            let i = m.algebraic_current(u, w);
            assert!((m.torque(i) - tau).abs() < 1e-12);
        }
    }
}
