//! Sample clock → UTC, and the UTC emission grid.

use crate::geo::UtcTime;

/// Maps sample index `n` of a capture to UTC:
/// `utc(n) = start + n / (fs_nominal · (1 + rate_error_ppm·1e-6))`.
///
/// A sound card whose crystal runs fast by ε delivers `fs(1 + ε)` samples
/// per true second; −87 ppm (reported for consumer cards) is 13 cm of range
/// error per second of capture if ignored. `rate_error_ppm` is that ε, set
/// by hand (`--clock-ppm`) or estimated from a recorded PPS pulse
/// ([`super::pps`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleClock {
    /// UTC of sample 0, POSIX seconds.
    pub start_unix_s: f64,
    /// The rate written in the file header, Hz.
    pub nominal_rate_hz: f64,
    /// How fast the sample clock runs against UTC, ppm (+ = more samples per
    /// second than nominal).
    pub rate_error_ppm: f64,
}

impl SampleClock {
    /// The true sample rate against UTC, Hz.
    pub fn actual_rate_hz(&self) -> f64 {
        self.nominal_rate_hz * (1.0 + self.rate_error_ppm * 1e-6)
    }

    /// UTC of stream time `t_s` (seconds of true time since sample 0, the
    /// ranging core's clock when it is built with [`Self::actual_rate_hz`]).
    pub fn utc_of_stream_s(&self, t_s: f64) -> UtcTime {
        UtcTime {
            unix_s: self.start_unix_s + t_s,
        }
    }

    /// UTC of sample `n`.
    pub fn utc_of_sample(&self, n: u64) -> UtcTime {
        self.utc_of_stream_s(n as f64 / self.actual_rate_hz())
    }
}

/// Emissions on a UTC grid: `t_k = epoch + k·interval` (the beacon's clock
/// is GNSS-disciplined, so with the default epoch — midnight UTC of the
/// capture's day — pings land on whole multiples of the interval).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionGrid {
    /// UTC of emission 0, POSIX seconds.
    pub epoch_unix_s: f64,
    /// Emission interval T, s.
    pub interval_s: f64,
}

impl EmissionGrid {
    /// Midnight UTC of the day containing `t` as the epoch.
    pub fn midnight_of(t: UtcTime, interval_s: f64) -> Self {
        EmissionGrid {
            epoch_unix_s: (t.unix_s / 86_400.0).floor() * 86_400.0,
            interval_s,
        }
    }

    /// UTC of emission `k`.
    pub fn emission(&self, k: u64) -> UtcTime {
        UtcTime {
            unix_s: self.epoch_unix_s + k as f64 * self.interval_s,
        }
    }

    /// The first emission at or after `t` (`None` if `t` is before the epoch
    /// by more than the grid can index, or not finite).
    pub fn first_at_or_after(&self, t: UtcTime) -> Option<u64> {
        let k = ((t.unix_s - self.epoch_unix_s) / self.interval_s - 1e-9).ceil();
        (0.0..9e15).contains(&k).then_some(k as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_and_clock() {
        let g = EmissionGrid::midnight_of(
            UtcTime {
                unix_s: 86_400.0 * 3.0 + 600.013,
            },
            0.2,
        );
        assert_eq!(g.epoch_unix_s, 86_400.0 * 3.0);
        let k = g
            .first_at_or_after(UtcTime {
                unix_s: 86_400.0 * 3.0 + 600.013,
            })
            .unwrap();
        assert_eq!(k, 3001);
        assert!((g.emission(k).unix_s - (86_400.0 * 3.0 + 600.2)).abs() < 1e-6);
        let c = SampleClock {
            start_unix_s: 100.0,
            nominal_rate_hz: 40_000.0,
            rate_error_ppm: -87.0,
        };
        // 40 000 samples at a card running 87 ppm slow take 1/(1 − 87e-6) s.
        assert!((c.utc_of_sample(40_000).unix_s - 100.0 - 1.0 / (1.0 - 87e-6)).abs() < 1e-9);
    }
}
