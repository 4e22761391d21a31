//! # wmr-core — the robot and its controllers, for the desk and for the robot
//!
//! `#![no_std]`, no allocation, fixed sizes. Everything here is what would run on a robot's
//! micro-controller: the model of a differential-drive wheeled mobile robot (kinematics,
//! reduced Lagrangian dynamics, DC motors), reference trajectories, and the three tracking
//! controllers of the seed study (Gjonaj, Çiço & Myrtellari, *Comparative analysis for NN
//! inverse model controller and back-stepping controller on mobile robots*):
//!
//! ```text
//!  reference ──► kinematic law (Kanayama) ──► ┌ (a) PD wheel loops          ┐ ──► actuators ──► robot
//!      ▲              (S-19, S-20)           ├ (b) backstepping computed τ ┤        (§5)        (§§3–4)
//!      │                                     └ (c) NN inverse model        ┘                      │
//!      └──────────────────────────────── measurement (q, ν) ◄────────────────────────────────────┘
//! ```
//!
//! Module map (one block of the diagram each): [`reference`](mod@reference), [`control::kinematic`],
//! [`control::pd`], [`control::computed_torque`], [`control::nn`], [`actuator`], [`dynamics`],
//! [`kinematics`]. Equation numbers `(S-n)` refer to the seed paper; `§n` to the project's
//! `docs/model.md`, which restates every equation with its source.
//!
//! Units are SI throughout; angles in radians; wheel order is always `(right, left)`.
//!
//! Everything is generic over its scalar type ([`real::Real`]: `f64`, the default of every type
//! and what the simulator runs, or `f32` for a micro-controller's single-precision FPU), and the
//! NN's width is a const generic ([`control::nn::NnController`]`<T, H>`). [`closed_loop`] runs a
//! controller against an on-chip copy of the robot; the repository's `firmware/` example runs it
//! on a Cortex-M4F (docs/on_robot.md).
//!
//! ```
//! use wmr_core::{params::RobotParams, dynamics, nalgebra::Vector2};
//! let robot: RobotParams = RobotParams::default(); // f64; `RobotParams<f32>` for a micro-controller
//! // Equal wheel torques from rest accelerate the robot straight ahead: v̇ = 2τ/(r M̄₁₁).
//! let nu_dot = dynamics::acceleration(&robot, Vector2::zeros(), Vector2::new(1.0, 1.0), Vector2::zeros());
//! let m = robot.m_bar();
//! assert!((nu_dot[0] - 2.0 / (robot.wheel_radius * m[0])).abs() < 1e-12);
//! assert_eq!(nu_dot[1], 0.0);
//! ```
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

#[cfg(any(feature = "std", test))]
extern crate std;

pub use nalgebra;

pub mod actuator;
pub mod angle;
pub mod closed_loop;
pub mod control;
pub mod dynamics;
pub mod integrate;
pub mod kinematics;
pub mod params;
pub mod plant;
pub mod qp;
pub mod real;
pub mod reference;
pub mod rng;
#[cfg(test)]
mod test_support;

pub use angle::wrap_angle;
pub use kinematics::Pose;
