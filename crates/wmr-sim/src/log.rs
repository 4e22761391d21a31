//! The per-tick log of a run, and its CSV form.
//!
//! One [`LogRow`] per control tick `t_k` (§8): the plant state sampled at the start of the tick
//! (true state, before sensor noise), the reference, the body-frame errors of the true pose, the
//! kinematic law's `v_c` and `e_c = v_c − ν`, the command held over the tick and what the
//! actuators deliver at its start, and the Lyapunov functions. Columns are documented in
//! `docs/output.md`; every header names its unit. Angles are wrapped to (−π, π].

use std::io::{self, Write};
use wmr_core::control::{Controller, Signal, MAX_SIGNALS};
use wmr_core::wrap_angle;

/// One row of a run log.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LogRow {
    /// Tick time, s.
    pub t: f64,
    /// True pose of A: x (m), y (m), θ (rad, continuous; wrapped when written).
    pub pose: [f64; 3],
    /// True body velocities (v m/s, ω rad/s).
    pub nu: [f64; 2],
    /// Reference pose (x_r, y_r, θ_r).
    pub ref_pose: [f64; 3],
    /// Reference velocities (v_r, ω_r).
    pub ref_nu: [f64; 2],
    /// Body-frame tracking error of the true pose (e_x m, e_y m, e_θ rad wrapped).
    pub error: [f64; 3],
    /// Velocity command of the controller's kinematic level (v_c m/s, ω_c rad/s,
    /// [`Controller::velocity_command`]); NaN for controllers without one (open loop).
    pub v_c: [f64; 2],
    /// Velocity error e_c = v_c − ν; NaN without a velocity command.
    pub e_c: [f64; 2],
    /// Wheel torques delivered by the actuators at the start of the tick (τ_R, τ_L), N·m.
    pub torque: [f64; 2],
    /// Commanded wheel torques (τ_R, τ_L), N·m (NaN when the controller commands voltages).
    pub torque_cmd: [f64; 2],
    /// Applied (clipped) motor voltages (u_R, u_L), V; zero with ideal actuators.
    pub voltage: [f64; 2],
    /// Armature currents (i_R, i_L), A; zero with ideal actuators.
    pub current: [f64; 2],
    /// Whether an actuator is at its limit this tick (voltage at ±U_max, or torque at the
    /// scenario's `torque_limit`).
    pub saturated: bool,
    /// Kinematic Lyapunov function V₁ = (e_x² + e_y²)/2 + (1 − cos e_θ)/K_y, m².
    pub v1: f64,
    /// V₂ = V₁ + ½ e_cᵀ M̄ e_c with the true M̄ (mixed units, as in Fierro & Lewis).
    pub v2: f64,
    /// The controller's own signals at this tick ([`Controller::signals`]; e.g. the NN's
    /// weight norms), in the controller's order.
    pub signals: SignalValues,
}

/// The values of a controller's signals at one tick: fixed-size, `Copy`, no allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalValues {
    len: u8,
    values: [f64; MAX_SIGNALS],
}

impl Default for SignalValues {
    fn default() -> Self {
        Self { len: 0, values: [0.0; MAX_SIGNALS] }
    }
}

impl SignalValues {
    /// The values of the controller's signals after its last step (at most [`MAX_SIGNALS`]; a
    /// controller that lists more has the rest dropped — validated when it is built).
    #[inline]
    pub fn read<C: Controller + ?Sized>(c: &C) -> Self {
        let n = c.signals().len().min(MAX_SIGNALS);
        let mut s = Self { len: n as u8, values: [0.0; MAX_SIGNALS] };
        if n > 0 {
            c.read_signals(&mut s.values[..n]);
        }
        s
    }

    /// Values from a slice (at most [`MAX_SIGNALS`] are kept).
    pub fn from_slice(v: &[f64]) -> Self {
        let n = v.len().min(MAX_SIGNALS);
        let mut s = Self { len: n as u8, values: [0.0; MAX_SIGNALS] };
        s.values[..n].copy_from_slice(&v[..n]);
        s
    }

    /// The values, in the controller's order.
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len as usize]
    }

    /// The value of signal `i`, if there is one.
    #[inline]
    pub fn get(&self, i: usize) -> Option<f64> {
        self.as_slice().get(i).copied()
    }
}

/// Which optional columns a CSV has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Columns<'a> {
    /// Motor voltage and current columns.
    pub motors: bool,
    /// The controller's signal columns, after the standard ones.
    pub signals: &'a [Signal],
}

/// The CSV header (with units) for the given column groups.
pub fn csv_header(cols: Columns) -> String {
    let mut h = String::from(
        "t_s,x_m,y_m,theta_rad,v_mps,omega_radps,xr_m,yr_m,thetar_rad,vr_mps,omegar_radps,\
         ex_m,ey_m,etheta_rad,vc_mps,omegac_radps,ecv_mps,ecomega_radps,\
         tau_r_Nm,tau_l_Nm,taucmd_r_Nm,taucmd_l_Nm",
    );
    if cols.motors {
        h.push_str(",u_r_V,u_l_V,i_r_A,i_l_A");
    }
    h.push_str(",saturated,V1_m2,V2_mixed");
    for sig in cols.signals {
        h.push(',');
        h.push_str(sig.name);
    }
    h
}

/// The comment line of a decimated log, right after its header: `# decimated: every K-th logged row (one row every S s);
/// metrics are computed from the full-rate run; --logs full writes every row`, where `every` is
/// K and `spacing` S, in seconds (the kept rows' time step, written in shortest round-trip
/// form). A `#` line is skipped by wmr's CSV readers ([`read_training_columns`]), by
/// `numpy.loadtxt` and by `pandas.read_csv(..., comment="#")`; after the header, it leaves a
/// header-first reader's column names intact.
///
/// ```
/// let c = wmr_sim::log::decimation_comment(10, 0.01);
/// assert_eq!(c, "# decimated: every 10th logged row (one row every 0.01 s); metrics are computed from the full-rate run; --logs full writes every row");
/// ```
pub fn decimation_comment(every: u64, spacing: f64) -> String {
    let suffix = match (every % 10, every % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!(
        "{DECIMATED} every {every}{suffix} logged row (one row every {spacing:?} s); metrics are computed from the full-rate run; \
         --logs full writes every row"
    )
}

/// Every value of a row, in the order of [`csv_header`]'s columns for `cols`: angles wrapped to
/// (−π, π] as written, `saturated` as 0 or 1, and NaN for a signal the row has no value for (a
/// controller that published fewer). What [`write_csv_row`] writes, and what the Python
/// bindings' arrays hold.
pub fn row_values(cols: Columns, r: &LogRow, mut f: impl FnMut(f64)) {
    f(r.t);
    f(r.pose[0]);
    f(r.pose[1]);
    f(wrap_angle(r.pose[2]));
    r.nu.iter().for_each(|x| f(*x));
    f(r.ref_pose[0]);
    f(r.ref_pose[1]);
    f(wrap_angle(r.ref_pose[2]));
    for x in r.ref_nu.iter().chain(&r.error).chain(&r.v_c).chain(&r.e_c).chain(&r.torque).chain(&r.torque_cmd) {
        f(*x);
    }
    if cols.motors {
        r.voltage.iter().chain(&r.current).for_each(|x| f(*x));
    }
    f(if r.saturated { 1.0 } else { 0.0 });
    f(r.v1);
    f(r.v2);
    for i in 0..cols.signals.len() {
        f(r.signals.get(i).unwrap_or(f64::NAN));
    }
}

/// The 0-based column of `saturated` in a CSV with columns `cols` (written as `0`/`1`).
///
/// ```
/// use wmr_sim::log::{csv_header, saturated_column, Columns};
/// for motors in [false, true] {
///     let cols = Columns { motors, signals: &[] };
///     assert_eq!(csv_header(cols).split(',').position(|c| c == "saturated"), Some(saturated_column(cols)));
/// }
/// ```
pub fn saturated_column(cols: Columns) -> usize {
    22 + if cols.motors { 4 } else { 0 }
}

/// Writes one row: every number in the shortest form that round-trips exactly (Rust's `{:?}` for
/// f64: plain decimals for ordinary magnitudes, an exponent for very small or large ones),
/// `saturated` as `0`/`1`, and a `\n`.
pub fn write_csv_row(out: &mut impl Write, cols: Columns, r: &LogRow) -> io::Result<()> {
    let saturated = saturated_column(cols);
    let mut result = Ok(());
    let mut i = 0;
    row_values(cols, r, |x| {
        if result.is_ok() {
            result = match i {
                0 => write!(out, "{x:?}"),
                _ if i == saturated => write!(out, ",{}", u8::from(x != 0.0)),
                _ => write!(out, ",{x:?}"),
            };
        }
        i += 1;
    });
    result?;
    out.write_all(b"\n")
}

/// A quantity of a logged run, for its physical bound ([`Logged::check`]): what
/// [`read_training_columns`] and the rosbag2 reader of wmr-ros2 accept in a log for `wmr
/// identify` and `wmr train`.
///
/// The bounds are far beyond any wheeled robot (the fastest wheeled vehicle ever, ThrustSSC,
/// reached 341 m/s; a simulation diverges at `simulation.max_speed` = 50 m/s and
/// `max_yaw_rate` = 500 rad/s unless told otherwise): they refuse corrupted values — a torque of
/// 1e300 N m, a bit flipped in a float's exponent — not unusual robots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Logged {
    /// Forward speed `v`, m/s: at most [`Logged::max_abs`] = 1000 in magnitude.
    Speed,
    /// Yaw rate `ω`, rad/s: at most 10⁴ in magnitude.
    YawRate,
    /// A wheel torque, N m: at most 10⁶ in magnitude.
    Torque,
}

impl Logged {
    /// The largest magnitude accepted.
    pub const fn max_abs(self) -> f64 {
        match self {
            Self::Speed => 1e3,
            Self::YawRate => 1e4,
            Self::Torque => 1e6,
        }
    }

    /// The unit, as the messages write it.
    pub const fn unit(self) -> &'static str {
        match self {
            Self::Speed => "m/s",
            Self::YawRate => "rad/s",
            Self::Torque => "N m",
        }
    }

    /// `x` if it is finite and within ±[`max_abs`](Self::max_abs); otherwise what was expected,
    /// in words (for an error message that also names the file, the place and the value).
    pub fn check(self, x: f64) -> Result<f64, String> {
        if x.is_finite() && x.abs() <= self.max_abs() {
            return Ok(x);
        }
        let what = match self {
            Self::Speed => "a speed",
            Self::YawRate => "a yaw rate",
            Self::Torque => "a wheel torque",
        };
        Err(format!(
            "a finite number within ±{:e} {} ({what} of a wheeled robot; larger is a corrupted value)",
            self.max_abs(),
            self.unit()
        ))
    }
}

/// Reads the columns a training set needs (`t_s`, `v_mps`, `omega_radps`, `tau_r_Nm`,
/// `tau_l_Nm`) from a run CSV written by `wmr run` (or any CSV with those columns), line by
/// line. Other columns are ignored; `#` lines (e.g. a divergence note) are skipped. The rows
/// returned carry only those fields.
///
/// Refused, with an error naming the file, line and column: a needed column written twice
/// (both positions named), a value that is not a finite number or is beyond the bounds of
/// [`Logged`] (`t_s` must only be finite), and a log that wmr marked as decimated
/// ([`decimation_comment`]): identification and training difference consecutive rows under the
/// torque of the first, so they need every control tick.
pub fn read_training_columns(path: &std::path::Path) -> Result<Vec<LogRow>, crate::error::InputError> {
    use crate::error::{InputError, InputIssue};
    use std::io::BufRead;
    let name = path.display().to_string();
    let f = crate::io::open_csv(path).map_err(|e| InputError::io(path, e))?;
    let mut rows = Vec::new();
    let mut idx: Option<[usize; 5]> = None;
    const NEED: [&str; 5] = ["t_s", "v_mps", "omega_radps", "tau_r_Nm", "tau_l_Nm"];
    const BOUND: [Option<Logged>; 5] = [None, Some(Logged::Speed), Some(Logged::YawRate), Some(Logged::Torque), Some(Logged::Torque)];
    let refuse = |key: &str, value: String, expected: String, line: (usize, usize)| {
        InputError::one(&name, InputIssue { key: key.into(), value: Some(value), expected, line: Some(line) })
    };
    for (i, line) in f.lines().enumerate() {
        let line = line.map_err(|e| InputError::io(path, e))?;
        let l = line.trim();
        if l.starts_with(DECIMATED) {
            return Err(refuse(
                "log",
                format!("\"{l}\""),
                "a log of every control tick: identification and training difference consecutive rows under the torque held \
                 from the first, and a decimated log holds one tick in K; write a full log with `wmr run` (every tick unless \
                 simulation.log_every > 1) or `wmr compare --logs full`"
                    .into(),
                (i + 1, 1),
            ));
        }
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        let Some(ix) = idx else {
            let mut found = [0; 5];
            for (k, col) in NEED.iter().enumerate() {
                let mut at = fields.iter().enumerate().filter(|(_, f)| *f == col).map(|(j, _)| j);
                found[k] =
                    at.next().ok_or_else(|| refuse("header", format!("\"{l}\""), format!("a header with column `{col}`"), (i + 1, 1)))?;
                if let Some(again) = at.next() {
                    return Err(refuse(
                        "header",
                        format!("`{col}` at columns {} and {}", found[k] + 1, again + 1),
                        format!("each of the columns {} once", NEED.join(", ")),
                        (i + 1, again + 1),
                    ));
                }
            }
            idx = Some(found);
            continue;
        };
        let mut v = [0.0; 5];
        for (k, &j) in ix.iter().enumerate() {
            let text = fields.get(j).copied().unwrap_or("");
            let x = text.parse::<f64>().ok().filter(|x| x.is_finite());
            v[k] = match (x, BOUND[k]) {
                (Some(x), None) => Ok(x),
                (Some(x), Some(b)) => b.check(x),
                (None, _) => Err("a finite number".into()),
            }
            .map_err(|expected| refuse(NEED[k], format!("\"{text}\""), expected, (i + 1, j + 1)))?;
        }
        rows.push(LogRow { t: v[0], nu: [v[1], v[2]], torque: [v[3], v[4]], ..LogRow::default() });
    }
    if idx.is_none() {
        return Err(InputError::one(
            &name,
            InputIssue { key: "header".into(), value: None, expected: "a CSV header line (the file is empty)".into(), line: None },
        ));
    }
    Ok(rows)
}

/// How [`decimation_comment`]'s line starts.
const DECIMATED: &str = "# decimated:";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_has_as_many_fields_as_header() {
        let nn = &wmr_core::control::nn::NN_SIGNALS[..];
        for cols in [
            Columns::default(),
            Columns { motors: true, signals: &[] },
            Columns { motors: true, signals: nn },
            Columns { motors: false, signals: nn },
        ] {
            let mut buf = Vec::new();
            write_csv_row(&mut buf, cols, &LogRow::default()).unwrap();
            let line = String::from_utf8(buf).unwrap();
            assert_eq!(line.trim_end().split(',').count(), csv_header(cols).split(',').count());
        }
    }

    #[test]
    fn angles_are_wrapped_when_written() {
        let r = LogRow { pose: [0.0, 0.0, 7.0], ref_pose: [0.0, 0.0, -7.0], ..Default::default() };
        let mut buf = Vec::new();
        write_csv_row(&mut buf, Columns::default(), &r).unwrap();
        let s = String::from_utf8(buf).unwrap();
        let f: Vec<f64> = s.trim_end().split(',').map(|x| x.parse().unwrap()).collect();
        assert!((f[3] - wrap_angle(7.0)).abs() < 1e-15 && (f[8] - wrap_angle(-7.0)).abs() < 1e-15);
    }
}
