//! Synthetic logs for the tests (the simulator is not wired to the report yet): a robot that
//! starts off a circular reference and converges onto it, with controller-dependent speed.
#![allow(dead_code)]

use wmr_core::control::nn::{NnDiagnostics, NN_SIGNALS};
use wmr_core::control::Signal;
use wmr_report::LogRow;
use wmr_sim::log::SignalValues;

/// Reference circle radius, m.
pub const RADIUS: f64 = 1.5;
/// Reference forward speed, m/s.
pub const V_REF: f64 = 0.3;

/// `duration` seconds at `hz` ticks per second. `rate` (1/s) sets how fast the errors decay;
/// `nn` adds NN diagnostics.
pub fn circle_run(duration: f64, hz: f64, rate: f64, nn: bool) -> Vec<LogRow> {
    let n = (duration * hz).round() as usize;
    let w_ref = V_REF / RADIUS;
    (0..=n)
        .map(|k| {
            let t = k as f64 / hz;
            let th_r = w_ref * t;
            let ref_pose = [RADIUS * th_r.sin(), RADIUS * (1.0 - th_r.cos()), th_r];
            let decay = (-rate * t).exp();
            // Initial offset (−0.4 m, −0.3 m, 0.6 rad), decaying with a slight oscillation.
            let wobble = (3.0 * t).cos();
            let pose = [ref_pose[0] - 0.4 * decay * wobble, ref_pose[1] - 0.3 * decay, ref_pose[2] + 0.6 * decay * wobble];
            let (dx, dy) = (ref_pose[0] - pose[0], ref_pose[1] - pose[1]);
            let (s, c) = pose[2].sin_cos();
            let e_th = (ref_pose[2] - pose[2] + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
            let error = [c * dx + s * dy, -s * dx + c * dy, e_th];
            let e_c = [0.2 * decay * (5.0 * t).sin(), 0.5 * decay * (4.0 * t).cos()];
            let nu = [V_REF * (1.0 - 0.5 * decay), w_ref + 0.3 * decay * wobble];
            let torque = [0.4 + 2.0 * decay * (2.0 * t).sin() + 0.05 * (40.0 * t).sin(), 0.3 - 1.5 * decay * (2.0 * t).cos()];
            let v1 = 0.5 * (error[0] * error[0] + error[1] * error[1]) + (1.0 - e_th.cos()) / 10.0;
            let signals = nn.then(|| NnDiagnostics {
                w_norm: 2.0 - decay,
                v_norm: 1.5 - 0.5 * decay * wobble,
                w_sel: [0.3 * (1.0 - decay), -0.2 * (1.0 - decay) + 0.05 * decay * wobble],
                v_sel: [0.1, -0.1],
                ..Default::default()
            });
            let signals = signals.map_or_else(SignalValues::default, |d| SignalValues::from_slice(&d.to_array()));
            LogRow {
                t,
                pose,
                nu,
                ref_pose,
                ref_nu: [V_REF, w_ref],
                error,
                v_c: [nu[0] + e_c[0], nu[1] + e_c[1]],
                e_c,
                torque,
                torque_cmd: torque,
                v1,
                v2: v1 * 1.1,
                signals,
                ..Default::default()
            }
        })
        .collect()
}

/// The study's three controllers on the circle: `(name, rows)`.
pub fn study(duration: f64, hz: f64) -> Vec<(&'static str, Vec<LogRow>)> {
    vec![
        ("kinematic_pd", circle_run(duration, hz, 0.3, false)),
        ("computed_torque", circle_run(duration, hz, 0.6, false)),
        ("nn", circle_run(duration, hz, 0.9, true)),
    ]
}

/// A decoded PNG as RGB pixels (alpha dropped).
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[u8; 3]>,
}

impl Image {
    pub fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.width + x]
    }

    /// Distinct colours in the rectangle `[x0, x1) × [y0, y1)`.
    pub fn distinct_colours(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> usize {
        let mut set = std::collections::HashSet::new();
        for y in y0..y1.min(self.height) {
            for x in x0..x1.min(self.width) {
                set.insert(self.at(x, y));
            }
        }
        set.len()
    }

    /// Pixels in the rectangle that differ from `bg`.
    pub fn count_not(&self, bg: [u8; 3], x0: usize, y0: usize, x1: usize, y1: usize) -> usize {
        let mut n = 0;
        for y in y0..y1.min(self.height) {
            for x in x0..x1.min(self.width) {
                n += usize::from(self.at(x, y) != bg);
            }
        }
        n
    }

    /// Pixels within `tol` (per channel) of `c`.
    pub fn count_near(&self, c: [u8; 3], tol: u8) -> usize {
        self.rgb.iter().filter(|p| p.iter().zip(c).all(|(a, b)| a.abs_diff(b) <= tol)).count()
    }
}

pub fn decode_png(path: &std::path::Path) -> Image {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        other => panic!("{}: unexpected colour type {other:?}", path.display()),
    };
    let rgb =
        buf[..info.buffer_size()].chunks(channels).map(|p| if channels >= 3 { [p[0], p[1], p[2]] } else { [p[0], p[0], p[0]] }).collect();
    Image { width: info.width as usize, height: info.height as usize, rgb }
}

/// The signals of a run of [`study`]: the NN's for `"nn"`, none for the others.
pub fn signals_of(controller: &str) -> &'static [Signal] {
    if controller == "nn" {
        &NN_SIGNALS
    } else {
        &[]
    }
}
