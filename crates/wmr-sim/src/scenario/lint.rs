//! Warnings on values that are valid but probably a unit slip ([`LoadedScenario::lint`]): angles
//! in degrees, lengths in millimetres or centimetres, and the ranges that tell them apart.

#[cfg(doc)] // for the doc link
use super::parse;
use super::{LoadedScenario, ReferenceSpec};
use crate::diag;
use crate::error::InputWarning;

/// Wheel radii outside this range (m) get a unit-slip warning ([`LoadedScenario::lint`]).
pub const WHEEL_RADIUS_RANGE: (f64, f64) = (0.01, 1.0);
/// Half-tracks outside this range (m) get a unit-slip warning.
pub const HALF_TRACK_RANGE: (f64, f64) = (0.02, 2.0);
/// Centre-of-mass (and payload) offsets beyond ± this (m) get a unit-slip warning.
pub const COM_OFFSET_MAX: f64 = 2.0;

impl LoadedScenario {
    /// Values that are valid but probably a unit slip (`docs/scenarios.md`, "Warnings"): an
    /// angle beyond ±2π rad (degrees meant?), a wheel radius, half-track or centre-of-mass
    /// offset outside the range of wheeled robots (millimetres or centimetres meant?). Only keys
    /// written in the file are checked (`[model]` keys only where `[model]` sets them); without
    /// lines ([`parse`] adds them).
    pub fn lint(&self) -> Vec<InputWarning> {
        let s = &self.scenario;
        let mut out = Vec::new();
        let mut angle = |key: String, x: f64| {
            if x.is_finite() && x.abs() > core::f64::consts::TAU * (1.0 + 1e-12) {
                out.push((
                    key,
                    format!("{} rad", diag::num(x)),
                    format!("more than 2π in magnitude; degrees? write {:.4}", x.to_radians()),
                ));
            }
        };
        angle("initial.pose[2]".into(), s.initial.pose[2]);
        match &s.reference {
            ReferenceSpec::Line { heading, .. } => angle("reference.heading".into(), *heading),
            ReferenceSpec::Circle { start_angle, .. } => angle("reference.start_angle".into(), *start_angle),
            _ => {}
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            match d {
                crate::disturbance_spec::DisturbanceSpec::TorqueSine { phase, .. } => angle(format!("disturbance[{i}].phase"), *phase),
                crate::disturbance_spec::DisturbanceSpec::PoseJump { delta, .. } => angle(format!("disturbance[{i}].delta[2]"), delta[2]),
                crate::disturbance_spec::DisturbanceSpec::SensorNoise { pose_std, .. } => {
                    angle(format!("disturbance[{i}].pose_std[2]"), pose_std[2])
                }
                _ => {}
            }
        }
        let mut length = |key: String, x: f64, (lo, hi): (f64, f64)| {
            let a = x.abs();
            if !x.is_finite() || a == 0.0 || (lo..=hi).contains(&a) {
                return;
            }
            let range = if lo > 0.0 { format!("{lo}–{hi} m") } else { format!("at most {hi} m") };
            // The likelier unit: the one whose value in metres lies nearest the middle of the
            // range (on a log scale, so 95 → 0.095 m for a wheel radius, 24 → 0.24 m for a
            // half-track).
            let mid = if lo > 0.0 { (lo * hi).sqrt() } else { hi / 10.0 };
            let hint = [("millimetres", 1000.0), ("centimetres", 100.0)]
                .into_iter()
                .filter(|(_, per_metre)| a > hi && (lo..=hi).contains(&(a / per_metre)))
                .min_by(|p, q| (a / p.1 / mid).ln().abs().total_cmp(&(a / q.1 / mid).ln().abs()))
                .map_or(String::new(), |(unit, per_metre)| format!("; {unit}? write {}", diag::num(x / per_metre)));
            out.push((key, format!("{} m", diag::num(x)), format!("outside {range}, the range of wheeled robots{hint}")));
        };
        let model_keys: Vec<&str> = s.model.as_ref().map(|m| m.keys().map(String::as_str).collect()).unwrap_or_default();
        for (section, p, only) in [("robot", &s.robot, None), ("model", &self.model, Some(&model_keys))] {
            if section == "model" && s.model.is_none() {
                continue;
            }
            for (key, x, range) in [
                ("wheel_radius", p.wheel_radius, WHEEL_RADIUS_RANGE),
                ("half_track", p.half_track, HALF_TRACK_RANGE),
                ("com_offset", p.com_offset, (0.0, COM_OFFSET_MAX)),
            ] {
                if only.is_none_or(|k| k.contains(&key)) {
                    length(format!("{section}.{key}"), x, range);
                }
            }
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            if let crate::disturbance_spec::DisturbanceSpec::Payload { offset, .. } = d {
                length(format!("disturbance[{i}].offset"), *offset, (0.0, COM_OFFSET_MAX));
            }
        }
        out.into_iter().map(|(key, value, message)| InputWarning { file: self.origin.clone(), key, value, message, line: None }).collect()
    }
}
