//! Sampled references (§6): a reference read from a CSV file of sampled poses.
//!
//! # Format
//!
//! ```text
//! # a circle of radius 2 m at 0.5 m/s      ← comment lines start with '#' (anywhere)
//! t,x,y,theta                               ← header, required: exactly t,x,y or t,x,y,theta
//! 0,2,0,1.5707963267948966
//! 0.01,1.99999375,0.00499999,1.57329633
//! ```
//!
//! Columns: `t` (s), `x` (m), `y` (m) and optionally `theta` (rad, wrapped or continuous). Fields
//! are separated by commas; spaces around a field, blank lines, a trailing `\r` and a leading
//! UTF-8 byte-order mark are ignored; there is no quoting. Times must be strictly increasing and
//! at least [`crate::spline::MIN_WAYPOINTS`] rows are needed. The file is read line by line (streamed).
//!
//! # The reference
//!
//! The `(t, x, y)` samples are the waypoints of a [`WaypointSpline`] with its default not-a-knot
//! ends: the reference is C², and its pose, `v_r`, `ω_r`, `v̇_r`, `ω̇_r` follow from the spline's
//! derivatives by flatness (analytic, no finite differences). Before the first and after the last
//! sample it stands still at the end pose (see [`crate::spline`]).
//!
//! **`theta` is checked, not used.** A unicycle reference's heading is the direction of motion,
//! `θ_r = atan2(ẏ, ẋ)`; a heading taken from the file instead would contradict `(v_r, ω_r)`. So at
//! every sample where the spline moves faster than [`THETA_CHECK_MIN_SPEED`], the given `theta`
//! must agree with `atan2(ẏ, ẋ)` within [`THETA_TOLERANCE`] (differences wrapped to (−π, π]).
//! This catches a file in degrees, a robot driving backwards (which this forward-driving
//! reference cannot represent) and columns in the wrong order.
//!
//! # Errors
//!
//! Every error names the file, the line (1-based) and, where there is one, the column, the
//! offending text or value and what was expected, e.g.
//!
//! ```text
//! path/to/ref.csv:17: column "t": "abc" is not a number
//! path/to/ref.csv:17: column "t": t = 1 is not greater than the previous t = 1.2 (line 16)
//! ```
//!
//! Errors in the text of a line are found while reading; the checks on the values (finite,
//! increasing, enough rows) are [`WaypointSpline`]'s, mapped back to the lines they came from,
//! and the `theta` check comes last.
//!
//! ```
//! use wmr_sim::sampled::SampledReference;
//! use wmr_core::reference::Reference;
//! let csv = "# straight ahead at 0.5 m/s\nt,x,y\n0,0,0\n1,0.5,0\n2,1,0\n";
//! let r = SampledReference::from_reader("inline.csv", csv.as_bytes())?;
//! let p = r.eval(1.5);
//! assert!((p.pose.x - 0.75).abs() < 1e-12 && (p.v - 0.5).abs() < 1e-12 && p.omega.abs() < 1e-12);
//!
//! let err = SampledReference::from_reader("bad.csv", "t,x,y\n0,0,0\n1,abc,0\n".as_bytes()).unwrap_err();
//! assert_eq!(err.to_string(), r#"bad.csv:3: column "x": "abc" is not a number"#);
//! # Ok::<(), wmr_sim::sampled::SampledError>(())
//! ```

use std::io::BufRead;
use std::path::Path;
use wmr_core::reference::{RefPoint, Reference};
use wmr_core::wrap_angle;

pub use crate::error::{SampledError, THETA_TOLERANCE};
use crate::spline::{SplineError, WaypointSpline};

/// Below this speed of the spline at a sample, m/s, the direction of motion is too uncertain to
/// check `theta` against.
pub const THETA_CHECK_MIN_SPEED: f64 = 1e-3;

/// The header columns, in order (`theta` optional).
const COLUMNS: [&str; 4] = ["t", "x", "y", "theta"];

/// A reference through sampled poses read from CSV (module docs): a [`WaypointSpline`] through the
/// `(t, x, y)` samples, with `theta`, if given, checked against the direction of motion.
#[derive(Clone, Debug, PartialEq)]
pub struct SampledReference {
    spline: WaypointSpline,
    has_theta: bool,
}

impl SampledReference {
    /// Reads the CSV file at `path` (streamed). Errors name the path as given.
    pub fn from_csv_path(path: &Path) -> Result<Self, SampledError> {
        let file = path.display().to_string();
        let reader = crate::io::open_csv(path).map_err(|source| SampledError::Open { file: file.clone(), source })?;
        Self::from_reader(&file, reader)
    }

    /// Reads CSV text line by line from `reader`; errors call it `name_for_errors`.
    pub fn from_reader(name_for_errors: &str, reader: impl BufRead) -> Result<Self, SampledError> {
        let file = name_for_errors;
        let samples = read_samples(file, reader)?;
        let spline = WaypointSpline::new(&samples.t, &samples.x, &samples.y).map_err(|e| located(file, &samples, e))?;
        if let Some(thetas) = &samples.theta {
            check_theta(file, &spline, &samples, thetas)?;
        }
        Ok(Self { spline, has_theta: samples.theta.is_some() })
    }

    /// The spline through the samples.
    pub fn spline(&self) -> &WaypointSpline {
        &self.spline
    }

    /// Whether the file had a `theta` column (checked; see the module docs).
    pub fn has_theta(&self) -> bool {
        self.has_theta
    }
}

impl Reference for SampledReference {
    fn eval(&self, t: f64) -> RefPoint {
        self.spline.eval(t)
    }
}

/// The columns of the data rows, with the line each row came from.
struct Samples {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    theta: Option<Vec<f64>>,
    lines: Vec<usize>,
    /// Number of lines in the file.
    last_line: usize,
}

fn read_samples(file: &str, mut reader: impl BufRead) -> Result<Samples, SampledError> {
    let mut s = Samples { t: Vec::new(), x: Vec::new(), y: Vec::new(), theta: None, lines: Vec::new(), last_line: 0 };
    let mut columns = None; // set by the header
    let mut buf = String::new();
    loop {
        buf.clear();
        let line = s.last_line + 1;
        if reader.read_line(&mut buf).map_err(|source| SampledError::Read { file: file.to_owned(), line, source })? == 0 {
            break;
        }
        s.last_line = line;
        let text = if line == 1 { buf.trim_start_matches('\u{feff}') } else { buf.as_str() }.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let Some(n) = columns else {
            let n = parse_header(file, line, text)?;
            if n == COLUMNS.len() {
                s.theta = Some(Vec::new());
            }
            columns = Some(n);
            continue;
        };
        let row = parse_row(file, line, text, n)?;
        s.t.push(row[0]);
        s.x.push(row[1]);
        s.y.push(row[2]);
        if let Some(theta) = &mut s.theta {
            if !row[3].is_finite() {
                return Err(SampledError::NonFinite { file: file.to_owned(), line, column: "theta", value: row[3] });
            }
            theta.push(row[3]);
        }
        s.lines.push(line);
    }
    if columns.is_none() {
        return Err(SampledError::NoHeader { file: file.to_owned(), line: s.last_line.max(1) });
    }
    Ok(s)
}

/// Checks the header; returns its number of columns (3 or 4).
fn parse_header(file: &str, line: usize, text: &str) -> Result<usize, SampledError> {
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    if fields[0].parse::<f64>().is_ok() {
        return Err(SampledError::MissingHeader { file: file.to_owned(), line, found: text.to_owned() });
    }
    for (k, &expected) in COLUMNS.iter().enumerate() {
        match fields.get(k) {
            None if k < 3 => return Err(SampledError::MissingColumn { file: file.to_owned(), line, column: expected }),
            None => break,
            Some(&found) if found != expected => {
                let found = found.to_owned();
                return Err(SampledError::WrongColumn { file: file.to_owned(), line, position: k + 1, found, expected });
            }
            Some(_) => {}
        }
    }
    if let Some(&found) = fields.get(COLUMNS.len()) {
        return Err(SampledError::ExtraColumn { file: file.to_owned(), line, position: COLUMNS.len() + 1, found: found.to_owned() });
    }
    Ok(fields.len())
}

/// Parses the `n` numbers of a data line (trailing entries beyond `n` stay 0).
fn parse_row(file: &str, line: usize, text: &str, n: usize) -> Result<[f64; 4], SampledError> {
    let mut row = [0.0; 4];
    let mut fields = text.split(',').map(str::trim);
    for (k, &column) in COLUMNS[..n].iter().enumerate() {
        let Some(field) = fields.next() else {
            return Err(SampledError::MissingField { file: file.to_owned(), line, column, found: k, expected: n });
        };
        row[k] = field.parse().map_err(|_| SampledError::NotANumber { file: file.to_owned(), line, column, text: field.to_owned() })?;
    }
    if let Some(extra) = fields.next() {
        return Err(SampledError::ExtraField { file: file.to_owned(), line, position: n + 1, text: extra.to_owned(), expected: n });
    }
    Ok(row)
}

/// The spline's verdict on the samples, located at the file's lines.
fn located(file: &str, s: &Samples, e: SplineError) -> SampledError {
    let file = file.to_owned();
    match e {
        SplineError::TooFewWaypoints { got } => SampledError::TooFewRows { file, line: s.last_line, rows: got },
        SplineError::NonFinite { index, name, value } => SampledError::NonFinite { file, line: s.lines[index], column: name, value },
        SplineError::NotIncreasing { index, prev, t } => {
            SampledError::NotIncreasing { file, line: s.lines[index], t, prev, prev_line: s.lines[index - 1] }
        }
        source @ (SplineError::LengthMismatch { .. } | SplineError::NonFiniteVelocity { .. } | SplineError::Singular { .. }) => {
            SampledError::Spline { file, source }
        }
    }
}

fn check_theta(file: &str, spline: &WaypointSpline, s: &Samples, thetas: &[f64]) -> Result<(), SampledError> {
    for ((&t, &theta), &line) in s.t.iter().zip(thetas).zip(&s.lines) {
        let [xd, yd] = spline.flat(t).d1;
        if libm::hypot(xd, yd) < THETA_CHECK_MIN_SPEED {
            continue;
        }
        let heading = libm::atan2(yd, xd);
        let diff = wrap_angle(theta - heading);
        if diff.abs() > THETA_TOLERANCE {
            return Err(SampledError::ThetaMismatch { file: file.to_owned(), line, theta, heading, diff });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use wmr_core::reference::Circle;

    fn parse(text: &str) -> Result<SampledReference, SampledError> {
        SampledReference::from_reader("ref.csv", text.as_bytes())
    }

    /// The error's message, which must contain every one of `parts`.
    fn assert_error(text: &str, parts: &[&str]) {
        let msg = parse(text).expect_err(text).to_string();
        for p in parts {
            assert!(msg.contains(p), "{msg:?} lacks {p:?}");
        }
    }

    /// A file in the temporary directory, removed when dropped.
    struct TempFile(std::path::PathBuf);

    impl TempFile {
        fn new(name: &str, contents: impl FnOnce(&mut dyn Write)) -> Self {
            let path = std::env::temp_dir().join(format!("wmr-sampled-{}-{name}", std::process::id()));
            let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
            contents(&mut out);
            out.flush().unwrap();
            Self(path)
        }
    }

    impl Drop for TempFile {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    /// A circle sampled at 100 Hz, written to a file and read back, reproduces the circle in the
    /// interior: pose within 1e-6, v_r and ω_r within 1e-4 (between samples too).
    #[test]
    fn circle_sampled_at_100_hz_is_reproduced() {
        let circle = Circle { centre: [0.5, -1.0], radius: 2.0, speed: 0.8, start_angle: 0.3, clockwise: false };
        let file = TempFile::new("circle.csv", |out| {
            writeln!(out, "# circle R = 2 m, 0.8 m/s, 100 Hz\nt,x,y,theta").unwrap();
            for k in 0..=2000 {
                let t = k as f64 * 0.01;
                let p = circle.eval(t).pose;
                writeln!(out, "{t},{},{},{}", p.x, p.y, p.theta).unwrap();
            }
        });
        let r = SampledReference::from_csv_path(&file.0).unwrap();
        assert!(r.has_theta() && r.spline().times().len() == 2001);
        let mut t = 0.5;
        while t < 19.5 {
            let (got, want) = (r.eval(t), circle.eval(t));
            assert!((got.pose.x - want.pose.x).abs() < 1e-6 && (got.pose.y - want.pose.y).abs() < 1e-6, "pose at {t}");
            assert!(wrap_angle(got.pose.theta - want.pose.theta).abs() < 1e-6, "θ at {t}");
            assert!((got.v - want.v).abs() < 1e-4 && (got.omega - want.omega).abs() < 1e-4, "v, ω at {t}: {got:?} vs {want:?}");
            t += 0.0137;
        }
    }

    #[test]
    fn comments_blank_lines_spaces_and_crlf_are_accepted() {
        let r = parse("\u{feff}# made by hand\r\n\r\n t , x , y \r\n# start\r\n0, 0, 0\r\n\r\n1, 1, 0\r\n2,2,0").unwrap();
        assert!(!r.has_theta());
        assert_eq!(r.spline().times(), &[0.0, 1.0, 2.0]);
        assert!((r.eval(0.5).v - 1.0).abs() < 1e-12);
    }

    #[test]
    fn file_errors_name_the_file() {
        let path = std::env::temp_dir().join(format!("wmr-sampled-{}-does-not-exist.csv", std::process::id()));
        let msg = SampledReference::from_csv_path(&path).unwrap_err().to_string();
        assert!(msg.starts_with(&format!("{}: cannot open", path.display())), "{msg}");
        let file = TempFile::new("bad.csv", |out| write!(out, "t,x,y\n0,0,0\n1,1,0\n2,2\n").unwrap());
        let msg = SampledReference::from_csv_path(&file.0).unwrap_err().to_string();
        assert_eq!(msg, format!("{}:4: column \"y\" is missing (the line has 2 fields, the header 3)", file.0.display()));
        let msg = SampledReference::from_reader("bin.csv", &b"t,x,y\n0,0,\xff\n"[..]).unwrap_err().to_string();
        assert!(msg.starts_with("bin.csv:2: cannot read"), "{msg}");
    }

    #[test]
    fn header_errors_name_the_line_and_column() {
        assert_error("", &["ref.csv:1: end of file before the header"]);
        assert_error("# only\n\n# comments\n", &["ref.csv:3: end of file before the header"]);
        assert_error("# data first\n0,0,0\n1,1,1\n", &["ref.csv:2: expected the header", "found data \"0,0,0\""]);
        assert_error("t,x\n0,0\n", &["ref.csv:1: header lacks column \"y\""]);
        assert_error("t,y,x\n", &["ref.csv:1: header column 2 is \"y\", expected \"x\""]);
        assert_error("T,x,y\n", &["ref.csv:1: header column 1 is \"T\", expected \"t\""]);
        assert_error("t,x,y,heading\n", &["ref.csv:1: header column 4 is \"heading\", expected \"theta\""]);
        assert_error("t,x,y,theta,v\n", &["ref.csv:1: header column 5 \"v\" is one too many"]);
    }

    #[test]
    fn row_errors_name_the_line_column_and_value() {
        let head = "# header next\nt,x,y\n0,0,0\n";
        assert_error(&format!("{head}abc,1,0\n"), &["ref.csv:4: column \"t\": \"abc\" is not a number"]);
        assert_error(&format!("{head}1,,0\n"), &["ref.csv:4: column \"x\": \"\" is not a number"]);
        assert_error(&format!("{head}1,1\n"), &["ref.csv:4: column \"y\" is missing (the line has 2 fields, the header 3)"]);
        assert_error(&format!("{head}1,1,0,0.5\n"), &["ref.csv:4: column 4: unexpected field \"0.5\" (the header has 3 columns)"]);
        assert_error(&format!("{head}1,inf,0\n"), &["ref.csv:4: column \"x\": inf is not finite"]);
        assert_error(&format!("{head}1,1,NaN\n"), &["ref.csv:4: column \"y\": NaN is not finite"]);
        assert_error("t,x,y,theta\n0,0,0,0\n1,1,0,nan\n", &["ref.csv:3: column \"theta\": NaN is not finite"]);
        assert_error(
            &format!("{head}1.2,1,0\n# comment\n1.0,2,0\n"),
            &["ref.csv:6: column \"t\": t = 1 is not greater than the previous t = 1.2 (line 4)"],
        );
        assert_error(&format!("{head}0,1,0\n"), &["ref.csv:4: column \"t\": t = 0 is not greater than the previous t = 0 (line 3)"]);
        assert_error(&format!("{head}\n# end\n"), &["ref.csv:5: end of file after 1 data row(s), at least 2 are needed"]);
        assert_error("t,x,y\n", &["ref.csv:1: end of file after 0 data row(s)"]);
    }

    /// theta must follow the direction of motion: degrees, reversing, or noise beyond the
    /// tolerance are rejected at the offending line; a stop is not checked.
    #[test]
    fn theta_is_checked_against_the_direction_of_motion() {
        // Along +y: heading π/2.
        let good = "t,x,y,theta\n0,0,0,1.5708\n1,0,1,1.5\n2,0,2,1.7\n";
        assert!(parse(good).unwrap().has_theta());
        assert_error("t,x,y,theta\n0,0,0,1.5708\n1,0,1,90\n2,0,2,1.5708\n", &["ref.csv:3: column \"theta\": 90 rad differs", "in degrees"]);
        assert_error("t,x,y,theta\n0,0,0,-1.5708\n1,0,1,-1.5708\n2,0,2,-1.5708\n", &["ref.csv:2: column \"theta\": -1.5708 rad"]);
        // Continuous (unwrapped) theta is fine: π/2 + 2π.
        assert!(parse("t,x,y,theta\n0,0,0,7.854\n1,0,1,7.854\n").is_ok());
        // A line that comes back: the spline stops at t = 1 (x = 1, ẋ = 0), where theta is free.
        assert!(parse("t,x,y,theta\n0,0,0,0\n1,1,0,2.5\n2,0,0,3.14159\n").is_ok());
    }
}
