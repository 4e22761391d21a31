//! The time grid of a run, computed exactly as the run loop computes it: control ticks, plant
//! steps, and the RK4 stage times at which disturbance windows are gated. Shared by the
//! schema's validation (will an entry act?) and the run's disturbances (when does it act?).

/// Plant steps per control period, if `control_period` is a whole multiple of `plant_step`
/// (to 1e-9 relative).
pub fn substeps(plant_step: f64, control_period: f64) -> Option<u64> {
    if !(plant_step > 0.0 && control_period > 0.0) {
        return None;
    }
    let n = (control_period / plant_step).round();
    if n >= 1.0 && ((n * plant_step - control_period).abs() <= 1e-9 * control_period) {
        Some(n as u64)
    } else {
        None
    }
}

/// Whether `duration` is a whole number of control periods, to 1e-9 relative — the rule
/// [`substeps`] applies to `control_period / plant_step`, so `20.0 / 0.001` (not exact in
/// binary) passes and `1.0 / 0.3` does not. `None` when either is not a finite number > 0, or
/// the duration is shorter than one period.
pub fn whole_ticks(duration: f64, control_period: f64) -> Option<u64> {
    let (d, tc) = (duration, control_period);
    if !(d.is_finite() && d > 0.0 && tc.is_finite() && tc > 0.0) {
        return None;
    }
    let n = (d / tc).round();
    (n >= 1.0 && (n * tc - d).abs() <= 1e-9 * d).then_some(n as u64)
}

/// Number of control ticks in a run: `round(duration / T_c)`.
pub fn ticks(duration: f64, control_period: f64) -> u64 {
    (duration / control_period).round().max(0.0) as u64
}

/// The instants at which a run looks at its disturbances, computed exactly as the run loop
/// computes them: control ticks `t_k = k·T_c` (`k = 0 … ticks`, `T_c = plant_step × substeps`)
/// and, with RK4, the stage times of every plant step (`t₀`, `t₀ + h/2` and the left limit of
/// `t₀ + h`; see [`crate::disturbance::Disturbances::torque`]). Used by
/// [`crate::disturbance_spec::DisturbanceSpec::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleGrid {
    /// Control period as the run uses it (`plant_step × substeps`), s.
    pub control_period: f64,
    /// Plant step h, s.
    pub plant_step: f64,
    /// Plant steps per control period (≥ 1).
    pub substeps: u64,
    /// Index N of the last tick (the run has ticks `0 … N`).
    pub ticks: u64,
    /// Whether the plant is integrated by fixed-step RK4 (then every stage time is known).
    pub rk4: bool,
}

impl SampleGrid {
    /// Time of tick `k`, as the run loop computes it.
    #[inline]
    pub fn tick(&self, k: u64) -> f64 {
        k as f64 * self.control_period
    }

    /// The index of the first tick at or after `t` (`ticks + 1` or more when there is none; 0
    /// for `t ≤ 0`).
    pub fn first_tick_at_or_after(&self, t: f64) -> u64 {
        if t.is_nan() || t == f64::INFINITY {
            return u64::MAX;
        }
        let mut k = (t / self.control_period).ceil().max(0.0) as u64;
        while k > 0 && self.tick(k - 1) >= t {
            k -= 1;
        }
        while self.tick(k) < t && k < u64::MAX {
            k += 1;
        }
        k
    }

    /// Whether an RK4 stage of some plant step of the run gates `[start, end)` open
    /// (`start ≥ 0` finite, `end > start`).
    pub fn stage_in(&self, start: f64, end: f64) -> bool {
        let (dt, h, n) = (self.control_period, self.plant_step, self.substeps.max(1));
        if end.min(self.tick(self.ticks)) - start >= h {
            return true; // every half-step of the run holds a stage time
        }
        // The step holding `start`, its neighbours, and the stage times the loop gates with.
        let k = ((start / dt).floor().max(0.0) as u64).min(self.ticks);
        let j = (((start - self.tick(k)) / h).floor().max(0.0) as u64).min(n - 1);
        let q = k.saturating_mul(n).saturating_add(j);
        for q in q.saturating_sub(1)..=q.saturating_add(2) {
            let (k, j) = (q / n, q % n);
            if k >= self.ticks {
                break; // no plant steps after the last tick
            }
            let t0 = self.tick(k) + j as f64 * h;
            let t1 = t0 + h;
            if [t0, t0 + 0.5 * h, t0 + h].iter().any(|&ts| in_window(gate(ts, t0, t1), start, end)) {
                return true;
            }
        }
        false
    }
}

/// Where the on/off gates of windows and pulses are evaluated for RK4 stage time `t` of the
/// step `[t0, t1)`: `t` clamped into the step, its end replaced by the left limit.
#[inline]
pub fn gate(t: f64, t0: f64, t1: f64) -> f64 {
    if t >= t1 {
        t0 + (t1 - t0) * (1.0 - 1e-9)
    } else {
        t.max(t0)
    }
}

/// Whether `t` lies in the window `[start, end)`.
#[inline]
pub fn in_window(t: f64, start: f64, end: f64) -> bool {
    t >= start && t < end
}
