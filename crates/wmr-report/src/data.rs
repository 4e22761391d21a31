//! Turning log rows into plottable polylines: decimation and NaN handling.
//!
//! A polyline is a list of segments of finite points; a non-finite value (an open-loop run's
//! NaN `e_c`, a run that diverged) ends a segment, so gaps show as gaps instead of as lines to
//! infinity.

/// Finite points, split where the data had non-finite values.
pub(crate) type Segments = Vec<Vec<(f64, f64)>>;

/// Builds [`Segments`] point by point.
#[derive(Default)]
struct Builder {
    segments: Segments,
    current: Vec<(f64, f64)>,
}

impl Builder {
    fn push(&mut self, p: (f64, f64)) {
        if p.0.is_finite() && p.1.is_finite() {
            self.current.push(p);
        } else {
            self.gap();
        }
    }
    fn gap(&mut self) {
        if !self.current.is_empty() {
            self.segments.push(std::mem::take(&mut self.current));
        }
    }
    fn finish(mut self) -> Segments {
        self.gap();
        self.segments
    }
}

/// `y(t)` of rows, at most `budget` points: when there are more rows, each bucket of
/// consecutive rows is replaced by its minimum and maximum (in time order), which keeps peaks
/// and oscillation envelopes visible. A bucket with no finite value is a gap.
pub(crate) fn time_series<R>(rows: &[R], budget: usize, t: impl Fn(&R) -> f64, y: impl Fn(&R) -> f64) -> Segments {
    let mut b = Builder::default();
    let buckets = (budget / 2).max(1);
    if rows.len() <= budget.max(1) {
        rows.iter().for_each(|r| b.push((t(r), y(r))));
        return b.finish();
    }
    let size = rows.len().div_ceil(buckets);
    for chunk in rows.chunks(size) {
        let mut lo: Option<(f64, f64, usize)> = None;
        let mut hi: Option<(f64, f64, usize)> = None;
        for (i, r) in chunk.iter().enumerate() {
            let (tv, yv) = (t(r), y(r));
            if !(tv.is_finite() && yv.is_finite()) {
                continue;
            }
            if lo.is_none_or(|l| yv < l.1) {
                lo = Some((tv, yv, i));
            }
            if hi.is_none_or(|h| yv > h.1) {
                hi = Some((tv, yv, i));
            }
        }
        match (lo, hi) {
            (Some(l), Some(h)) if l.2 == h.2 => b.push((l.0, l.1)),
            (Some(l), Some(h)) => {
                let (first, second) = if l.2 < h.2 { (l, h) } else { (h, l) };
                b.push((first.0, first.1));
                b.push((second.0, second.1));
            }
            _ => b.gap(),
        }
    }
    b.finish()
}

/// A path `(x, y)` of rows, at most about `budget` points: every k-th row (and the last one).
/// A stride containing a non-finite point is a gap.
pub(crate) fn path<R>(rows: &[R], budget: usize, xy: impl Fn(&R) -> (f64, f64)) -> Segments {
    let mut b = Builder::default();
    let size = rows.len().div_ceil(budget.max(1)).max(1);
    let finite = |p: (f64, f64)| p.0.is_finite() && p.1.is_finite();
    for chunk in rows.chunks(size) {
        if chunk.iter().all(|r| finite(xy(r))) {
            b.push(xy(&chunk[0]));
        } else {
            b.gap();
        }
    }
    if let Some(last) = rows.last() {
        if size > 1 {
            b.push(xy(last));
        }
    }
    b.finish()
}

/// The parts of polylines with `lo ≤ y ≤ hi`: each piece that leaves the band ends at the
/// point where it crosses the edge (linear interpolation), and a new segment starts where it
/// comes back, so nothing is drawn outside a fitted axis and no line runs along its edge.
pub(crate) fn clip_y(segments: &Segments, lo: f64, hi: f64) -> Segments {
    let mut b = Builder::default();
    let inside = |y: f64| (lo..=hi).contains(&y);
    // The point of p→q at height `edge`.
    let cross = |p: (f64, f64), q: (f64, f64), edge: f64| {
        let a = (edge - p.1) / (q.1 - p.1);
        (p.0 + a * (q.0 - p.0), edge)
    };
    for seg in segments {
        for (k, &q) in seg.iter().enumerate() {
            let Some(&p) = k.checked_sub(1).and_then(|j| seg.get(j)) else {
                if inside(q.1) {
                    b.push(q);
                }
                continue;
            };
            match (inside(p.1), inside(q.1)) {
                (true, true) => b.push(q),
                (true, false) => {
                    b.push(cross(p, q, if q.1 > hi { hi } else { lo }));
                    b.gap();
                }
                (false, true) => {
                    b.push(cross(p, q, if p.1 > hi { hi } else { lo }));
                    b.push(q);
                }
                (false, false) => {
                    // Straight through the band from one side to the other.
                    if (p.1 > hi && q.1 < lo) || (p.1 < lo && q.1 > hi) {
                        let (e1, e2) = if p.1 > hi { (hi, lo) } else { (lo, hi) };
                        b.push(cross(p, q, e1));
                        b.push(cross(p, q, e2));
                        b.gap();
                    }
                }
            }
        }
        b.gap();
    }
    b.finish()
}

/// `(min, max)` of the finite values, or `None`.
pub(crate) fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(s: &Segments) -> usize {
        s.iter().map(Vec::len).sum()
    }

    #[test]
    fn short_series_are_kept_whole() {
        let rows: Vec<f64> = (0..100).map(f64::from).collect();
        let s = time_series(&rows, 4000, |r| *r, |r| r * 2.0);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].len(), 100);
        assert_eq!(s[0][10], (10.0, 20.0));
    }

    #[test]
    fn long_series_keep_budget_and_extremes() {
        // 120 s at 1 kHz with one spike.
        let mut rows: Vec<(f64, f64)> = (0..120_000).map(|i| (f64::from(i) * 1e-3, (f64::from(i) * 1e-3).sin())).collect();
        rows[54_321].1 = 42.0;
        rows[77_777].1 = -42.0;
        let s = time_series(&rows, 4000, |r| r.0, |r| r.1);
        assert!(count(&s) <= 4000, "{}", count(&s));
        let ys: Vec<f64> = s.iter().flatten().map(|p| p.1).collect();
        assert!(ys.contains(&42.0) && ys.contains(&-42.0));
        let ts: Vec<f64> = s.iter().flatten().map(|p| p.0).collect();
        assert!(ts.windows(2).all(|w| w[0] < w[1]), "time order kept");
    }

    #[test]
    fn nan_makes_gaps_and_all_nan_gives_nothing() {
        let rows: Vec<f64> = (0..10).map(f64::from).collect();
        let s = time_series(&rows, 4000, |r| *r, |r| if (4.0..6.0).contains(r) { f64::NAN } else { *r });
        assert_eq!(s.len(), 2);
        assert_eq!(count(&s), 8);
        assert!(time_series(&rows, 4000, |r| *r, |_| f64::NAN).is_empty());
        assert!(time_series(&rows, 4000, |r| *r, |_| f64::INFINITY).is_empty());
        let long: Vec<f64> = (0..100_000).map(f64::from).collect();
        let s = time_series(&long, 100, |r| *r, |r| if (50_000.0..60_000.0).contains(r) { f64::NAN } else { *r });
        assert_eq!(s.len(), 2);
        assert!(time_series::<f64>(&[], 4000, |r| *r, |r| *r).is_empty());
    }

    #[test]
    fn paths_are_strided_and_end_at_the_last_point() {
        let rows: Vec<f64> = (0..10_001).map(f64::from).collect();
        let s = path(&rows, 1000, |r| (*r, -*r));
        assert!(count(&s) <= 1002);
        assert_eq!(s[0][0], (0.0, 0.0));
        assert_eq!(*s.last().unwrap().last().unwrap(), (10_000.0, -10_000.0));
        let s = path(&rows, 100_000, |r| if *r == 5.0 { (f64::NAN, 0.0) } else { (*r, 0.0) });
        assert_eq!(s.len(), 2);
    }

    #[test]
    fn clipping_keeps_the_band_and_cuts_at_its_edges() {
        // A triangle wave 0 → 4 → 0 → −4 → 0 clipped to [−1, 1].
        let seg = vec![(0.0, 0.0), (4.0, 4.0), (8.0, 0.0), (12.0, -4.0), (16.0, 0.0)];
        let c = clip_y(&vec![seg], -1.0, 1.0);
        assert_eq!(c, vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(7.0, 1.0), (8.0, 0.0), (9.0, -1.0)], vec![(15.0, -1.0), (16.0, 0.0)]]);
        assert!(c.iter().flatten().all(|p| (-1.0..=1.0).contains(&p.1)));
        // A jump across the whole band keeps the part inside it.
        assert_eq!(clip_y(&vec![vec![(0.0, 3.0), (1.0, -3.0)]], -1.0, 1.0), vec![vec![(1.0 / 3.0, 1.0), (2.0 / 3.0, -1.0)]]);
        assert!(clip_y(&vec![vec![(0.0, 5.0), (1.0, 6.0)]], -1.0, 1.0).is_empty());
    }

    #[test]
    fn bounds_skip_non_finite() {
        assert_eq!(bounds([f64::NAN, 1.0, -2.0, f64::INFINITY].into_iter()), Some((-2.0, 1.0)));
        assert_eq!(bounds([f64::NAN].into_iter()), None);
    }
}
