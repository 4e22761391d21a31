//! Open-loop playback of logged commands: wheel torques or motor voltages from a CSV with
//! header `t,left,right` (s, then N·m or V), held constant between samples (zero-order hold).
//!
//! This is how a user drives the model with logged commands, and how it can be checked against
//! another simulator fed the same file. Before the first sample the command is zero; after the
//! last, the last value is held. The file is read line by line (streamed).

use crate::error::{InputError, InputIssue};
use nalgebra::Vector2;
use std::io::BufRead;
use std::path::Path;
use wmr_core::control::{Command, ControlInput, Controller};

/// What an open-loop file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Channel {
    /// Wheel torques, N·m.
    Torque,
    /// Motor voltages, V.
    Voltage,
}

/// Logged commands played back with zero-order hold.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenLoop {
    times: Vec<f64>,
    /// `(right, left)` per sample.
    values: Vec<Vector2<f64>>,
    kind: Channel,
    cursor: usize,
}

impl OpenLoop {
    /// Reads `t,left,right` rows from a CSV file.
    pub fn from_csv_path(path: &Path, kind: Channel) -> Result<Self, InputError> {
        let f = crate::io::open_csv(path).map_err(|e| InputError::io(path, e))?;
        Self::from_reader(&path.display().to_string(), f, kind)
    }

    /// Reads `t,left,right` rows; `name` names the source in messages.
    pub fn from_reader(name: &str, reader: impl BufRead, kind: Channel) -> Result<Self, InputError> {
        let err = |line: usize, col: usize, key: &str, value: &str, expected: &str| {
            InputError::one(
                name,
                InputIssue { key: key.into(), value: Some(format!("\"{value}\"")), expected: expected.into(), line: Some((line, col)) },
            )
        };
        let mut times = Vec::new();
        let mut values = Vec::new();
        let mut header_seen = false;
        for (i, line) in reader.lines().enumerate() {
            let n = i + 1;
            let line = line.map_err(|e| InputError::io(Path::new(name), e))?;
            let l = line.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            if !header_seen {
                let cols: Vec<&str> = l.split(',').map(str::trim).collect();
                if cols != ["t", "left", "right"] {
                    return Err(err(n, 1, "header", l, "the header `t,left,right`"));
                }
                header_seen = true;
                continue;
            }
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if fields.len() != 3 {
                return Err(err(n, 1, "row", l, "3 comma-separated numbers `t,left,right`"));
            }
            let mut v = [0.0; 3];
            for (j, (f, key)) in fields.iter().zip(["t", "left", "right"]).enumerate() {
                v[j] = match f.parse::<f64>() {
                    Ok(x) if x.is_finite() => x,
                    _ => return Err(err(n, 1, key, f, "a finite number")),
                };
            }
            if let Some(&prev) = times.last() {
                if v[0] <= prev {
                    return Err(err(n, 1, "t", fields[0], &format!("a time greater than the previous t = {prev}")));
                }
            }
            times.push(v[0]);
            values.push(Vector2::new(v[2], v[1]));
        }
        if !header_seen {
            return Err(InputError::one(
                name,
                InputIssue {
                    key: "header".into(),
                    value: None,
                    expected: "the header `t,left,right` (the file is empty)".into(),
                    line: None,
                },
            ));
        }
        if times.is_empty() {
            return Err(InputError::one(
                name,
                InputIssue { key: "row".into(), value: None, expected: "at least one data row after the header".into(), line: None },
            ));
        }
        Ok(Self { times, values, kind, cursor: 0 })
    }

    /// The held value at time `t` (O(1) amortised for increasing `t`).
    pub fn value_at(&mut self, t: f64) -> Vector2<f64> {
        if t < self.times[0] {
            self.cursor = 0;
            return Vector2::zeros();
        }
        if self.times[self.cursor] > t {
            self.cursor = 0;
        }
        while self.cursor + 1 < self.times.len() && self.times[self.cursor + 1] <= t {
            self.cursor += 1;
        }
        self.values[self.cursor]
    }
}

impl Controller for OpenLoop {
    fn step(&mut self, input: &ControlInput) -> Command {
        let value = self.value_at(input.t);
        match self.kind {
            Channel::Torque => Command::Torque(value),
            Channel::Voltage => Command::Voltage(value),
        }
    }

    fn reset(&mut self) {
        self.cursor = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_order_hold_and_order_of_columns() {
        let csv = "# logged\nt,left,right\n0.0,1,2\n0.5,3,4\n";
        let mut o = OpenLoop::from_reader("x.csv", csv.as_bytes(), Channel::Torque).unwrap();
        assert_eq!(o.value_at(-0.1), Vector2::zeros());
        assert_eq!(o.value_at(0.2), Vector2::new(2.0, 1.0)); // (right, left)
        assert_eq!(o.value_at(0.5), Vector2::new(4.0, 3.0));
        assert_eq!(o.value_at(9.0), Vector2::new(4.0, 3.0));
        assert_eq!(o.value_at(0.1), Vector2::new(2.0, 1.0)); // rewinds
    }

    #[test]
    fn bad_rows_name_file_line_and_column() {
        for (csv, needle) in [
            ("t,l,r\n", "header"),
            ("t,left,right\n0,1,x\n", "x.csv:2:1: key `right` = \"x\""),
            ("t,left,right\n0,1,2\n0,1,2\n", "greater than the previous"),
            ("t,left,right\n0,1\n", "3 comma-separated"),
            ("t,left,right\n0,nan,1\n", "key `left`"),
            ("", "empty"),
        ] {
            let e = OpenLoop::from_reader("x.csv", csv.as_bytes(), Channel::Torque).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains("x.csv"), "{csv:?}: {e}");
        }
    }
}
