//! Bounded time series of one input, interpolated to the time a ping needs.

use std::collections::VecDeque;

/// How the components of a [`Series`] interpolate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interp {
    /// Every component linearly.
    Linear,
    /// Latitude, longitude (unwrapped across ±180°) in components 0, 1; every
    /// component linearly.
    LatLonHeight,
    /// Component 0 is an angle in degrees: along the shorter arc, result in
    /// [0, 360); the others are labels taken from the nearer sample.
    AngleDeg,
}

/// The value of a series at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lookup<const N: usize> {
    /// Between two samples at most `max_gap_s` apart.
    Interpolated {
        /// The value.
        value: [f64; N],
        /// Time between the two samples, s.
        gap_s: f64,
    },
    /// The nearest sample, at most `max_age_s` away (no bracket).
    Held {
        /// The value.
        value: [f64; N],
        /// Time from that sample to the time asked, s (negative: the sample is later).
        age_s: f64,
    },
    /// Nothing usable.
    Missing {
        /// Distance to the nearest sample, s, if the series has any.
        nearest_s: Option<f64>,
        /// Gap of the bracket when there was one but it was too wide, s.
        gap_s: Option<f64>,
    },
}

impl<const N: usize> Lookup<N> {
    /// The value, if usable.
    pub fn value(&self) -> Option<[f64; N]> {
        match *self {
            Lookup::Interpolated { value, .. } | Lookup::Held { value, .. } => Some(value),
            Lookup::Missing { .. } => None,
        }
    }
}

/// A bounded ring of `(time, value)` samples in time order.
#[derive(Clone, Debug)]
pub struct Series<const N: usize> {
    times: VecDeque<f64>,
    values: VecDeque<[f64; N]>,
    capacity: usize,
    interp: Interp,
    max_gap_s: f64,
    max_age_s: f64,
    ended: bool,
    /// Samples refused because their time went backwards.
    pub out_of_order: u64,
    /// Samples dropped from the front because the ring was full.
    pub overflowed: u64,
}

impl<const N: usize> Series<N> {
    /// An empty series holding at most `capacity` samples (allocated here).
    pub fn new(capacity: usize, interp: Interp, max_gap_s: f64, max_age_s: f64) -> Self {
        let capacity = capacity.max(2);
        Series {
            times: VecDeque::with_capacity(capacity),
            values: VecDeque::with_capacity(capacity),
            capacity,
            interp,
            max_gap_s,
            max_age_s,
            ended: false,
            out_of_order: 0,
            overflowed: 0,
        }
    }

    /// Appends a sample; a time not after the last one, or a non-finite
    /// time or first component, is refused (counted). Other components may
    /// be NaN (an optional field: it interpolates to NaN).
    /// A full ring drops its oldest sample (counted). Never allocates.
    pub fn push(&mut self, t: f64, value: [f64; N]) {
        if !t.is_finite() || (N > 0 && !value[0].is_finite()) {
            self.out_of_order += 1;
            return;
        }
        if self.times.back().is_some_and(|&last| t <= last) {
            self.out_of_order += 1;
            return;
        }
        if self.times.len() == self.capacity {
            self.times.pop_front();
            self.values.pop_front();
            self.overflowed += 1;
        }
        self.times.push_back(t);
        self.values.push_back(value);
    }

    /// The stream will send nothing more.
    pub fn end(&mut self) {
        self.ended = true;
    }

    /// Whether [`Series::end`] was called.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// Time of the latest sample.
    pub fn latest_s(&self) -> Option<f64> {
        self.times.back().copied()
    }

    /// Number of samples held.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Whether the value at `t` can still change: false once the series has
    /// a sample at or after `t`, has ended, or `now_s` (the audio's time) is
    /// past `t` by more than the hold age.
    pub fn settled_for(&self, t: f64, now_s: f64) -> bool {
        self.ended || self.latest_s().is_some_and(|l| l >= t) || now_s > t + self.max_age_s
    }

    /// Drops samples no longer needed by any time ≥ `t`, keeping the last
    /// one at or before `t` (a bracket's left end).
    pub fn prune_before(&mut self, t: f64) {
        while self.times.len() >= 2 && self.times[1] <= t {
            self.times.pop_front();
            self.values.pop_front();
        }
    }

    /// The value at `t`.
    pub fn at(&self, t: f64) -> Lookup<N> {
        let n = self.times.len();
        if n == 0 || !t.is_finite() {
            return Lookup::Missing {
                nearest_s: None,
                gap_s: None,
            };
        }
        // First index with time > t.
        let i = self.times.partition_point(|&x| x <= t);
        let mut gap = None;
        if i > 0 && i < n {
            let (t0, t1) = (self.times[i - 1], self.times[i]);
            let g = t1 - t0;
            if g <= self.max_gap_s {
                let w = (t - t0) / g;
                return Lookup::Interpolated {
                    value: self.mix(self.values[i - 1], self.values[i], w),
                    gap_s: g,
                };
            }
            gap = Some(g);
        } else if i > 0 && self.times[i - 1] == t {
            return Lookup::Interpolated {
                value: self.values[i - 1],
                gap_s: 0.0,
            };
        }
        // Nearest sample.
        let (j, age) = match (i.checked_sub(1), (i < n).then_some(i)) {
            (Some(a), Some(b)) => {
                if t - self.times[a] <= self.times[b] - t {
                    (a, t - self.times[a])
                } else {
                    (b, t - self.times[b])
                }
            }
            (Some(a), None) => (a, t - self.times[a]),
            (None, Some(b)) => (b, t - self.times[b]),
            (None, None) => unreachable_empty(),
        };
        if age.abs() <= self.max_age_s {
            Lookup::Held {
                value: self.values[j],
                age_s: age,
            }
        } else {
            Lookup::Missing {
                nearest_s: Some(age),
                gap_s: gap,
            }
        }
    }

    fn mix(&self, a: [f64; N], b: [f64; N], w: f64) -> [f64; N] {
        let mut out = [0.0; N];
        for k in 0..N {
            out[k] = a[k] + (b[k] - a[k]) * w;
        }
        match self.interp {
            Interp::Linear => {}
            Interp::LatLonHeight if N >= 2 => {
                let mut dlon = b[1] - a[1];
                dlon -= 360.0 * (dlon / 360.0).round();
                let lon = a[1] + dlon * w;
                out[1] = lon - 360.0 * ((lon + 180.0) / 360.0).floor();
            }
            Interp::LatLonHeight => {}
            Interp::AngleDeg => {
                if N >= 1 {
                    let mut d = b[0] - a[0];
                    d -= 360.0 * (d / 360.0).round();
                    out[0] = (a[0] + d * w).rem_euclid(360.0);
                }
                // Labels beside the angle come from the nearer sample.
                let near = if w < 0.5 { a } else { b };
                out[1..N].copy_from_slice(&near[1..N]);
            }
        }
        out
    }
}

// Both neighbours absent means the series is empty, handled above; keep the
// match total without a panic path.
#[inline]
fn unreachable_empty() -> (usize, f64) {
    (0, f64::INFINITY)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_holds_and_refuses() {
        let mut s = Series::<3>::new(4, Interp::Linear, 1.0, 0.2);
        s.push(0.0, [0.0, 10.0, 0.0]);
        s.push(0.5, [1.0, 20.0, 0.0]);
        s.push(3.0, [2.0, 0.0, 0.0]);
        assert_eq!(
            s.at(0.25),
            Lookup::Interpolated {
                value: [0.5, 15.0, 0.0],
                gap_s: 0.5
            }
        );
        // Gap 2.5 s > 1 s: held only within 0.2 s of a sample.
        assert!(matches!(s.at(0.6), Lookup::Held { age_s, .. } if (age_s - 0.1).abs() < 1e-12));
        assert!(matches!(s.at(1.5), Lookup::Missing { gap_s: Some(g), .. } if g == 2.5));
        assert!(matches!(s.at(3.1), Lookup::Held { .. }));
        assert!(matches!(s.at(-0.5), Lookup::Missing { nearest_s: Some(x), .. } if x == -0.5));
        s.push(2.0, [0.0; 3]);
        assert_eq!(s.out_of_order, 1);
        for t in [4.0, 5.0, 6.0] {
            s.push(t, [0.0; 3]);
        }
        assert_eq!((s.len(), s.overflowed), (4, 2));
        s.prune_before(5.5);
        assert_eq!(s.len(), 2);
        assert!(s.settled_for(6.0, 0.0) && !s.settled_for(6.1, 6.2) && s.settled_for(6.1, 6.31));
    }

    #[test]
    fn angles_and_longitudes_take_the_short_way() {
        let mut h = Series::<3>::new(4, Interp::AngleDeg, 1.0, 0.2);
        h.push(0.0, [350.0, 0.0, 0.0]);
        h.push(1.0, [10.0, 0.0, 0.0]);
        let v = h.at(0.75).value().unwrap();
        assert!((v[0] - 5.0).abs() < 1e-9, "{v:?}");
        let mut p = Series::<3>::new(4, Interp::LatLonHeight, 1.0, 0.2);
        p.push(0.0, [0.0, 179.9, 0.0]);
        p.push(1.0, [0.0, -179.9, 0.0]);
        let v = p.at(0.75).value().unwrap();
        assert!((v[1] + 179.95).abs() < 1e-9, "{v:?}");
    }
}
