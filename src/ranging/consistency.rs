//! Cross-channel consistency of one ping's three arrivals.
//!
//! The three hydrophones sit on a triangle of side `s` (0.6 m), so the
//! ranges of one emission satisfy `|ρi − ρj| ≤ s` (Eq. (1)–(3) of Li et al.
//! 2023). A channel whose first accepted candidate breaks that against the
//! others picked something else (a click or a burst that passed the shape
//! check, a late echo): if that arrival is `Marginal`, the channel is decided
//! again with only arrivals inside the band the others allow, and reported
//! missing if nothing fits there. Any arrival LATER than a pulse start on
//! which at least two channels agree is replaced by a pulse start the
//! channel holds in their band (the direct path is the first: a later
//! candidate is a later path, `later_than_agreed_start`); when the channel
//! holds none there and its arrival is weaker than the agreeing pulse, it
//! is that emission's later path and reported missing
//! (`later_path_is_weaker`). Otherwise a `Good` (clean) arrival is never
//! removed: an impossible but clean triple is reported as measured, for
//! the preprocessing triangle check to flag with its reason.
//!
//! Which channels are trusted: among the subsets of detected channels whose
//! ranges all lie within `s + tolerance`, the largest, then the one with the
//! highest quality score (`Good`/`Clipped` count 3, `Marginal` 1), then the
//! higher SNR sum. An untrusted arrival EARLIER than the trusted band wins
//! instead if a trusted channel, decided again inside its band, confirms it
//! with a clean (not `Marginal`) fit (first arrival first). With a single
//! detection there is nothing to check against and it is kept. (Measured
//! on the synthesizer's presets: this removes most single-channel false
//! fixes in harbour noise; when two channels agree on a wrong arrival it
//! cannot help.)

use super::config::RangingConfig;
use super::decide::SHAPE_Z;
use super::record::{ArrivalQuality, ChannelArrival, PingRecord, CHANNELS};

fn weight(a: &ChannelArrival) -> u32 {
    match a.quality {
        ArrivalQuality::Good | ArrivalQuality::Clipped => 3,
        ArrivalQuality::Marginal => 1,
    }
}

/// Applies the check to `rec`; `redo(ch, lo_s, hi_s)` decides channel `ch`
/// again keeping only arrivals in `[lo_s, hi_s)`.
pub(crate) fn enforce(
    rec: &mut PingRecord,
    config: &RangingConfig,
    redo: &mut impl FnMut(usize, f64, f64) -> Option<ChannelArrival>,
) {
    let mut best: Option<(u32, u32, f32, u8)> = None;
    for mask in 1u8..(1 << CHANNELS) {
        // No allocation: at most three members.
        let mut members = [None::<ChannelArrival>; CHANNELS];
        let mut n = 0;
        let mut complete = true;
        for ch in (0..CHANNELS).filter(|&ch| mask & (1 << ch) != 0) {
            match rec.channels[ch] {
                Some(a) => {
                    members[n] = Some(a);
                    n += 1;
                }
                None => complete = false,
            }
        }
        if !complete {
            continue;
        }
        let members = &members[..n];
        let consistent = members
            .iter()
            .flatten()
            .all(|a| members.iter().flatten().all(|b| agree(config, a, b)));
        if !consistent {
            continue;
        }
        let key = (
            members.iter().flatten().map(weight).sum::<u32>(),
            n as u32,
            members.iter().flatten().map(|a| a.snr_db).sum::<f32>(),
            mask,
        );
        let better = match best {
            None => true,
            Some(b) => (key.1, key.0) > (b.1, b.0) || ((key.1, key.0) == (b.1, b.0) && key.2 > b.2),
        };
        if better {
            best = Some(key);
        }
    }
    let Some((_, size, _, mask)) = best else {
        return;
    };
    if size < 1 || rec.detected_count() == size as usize {
        return;
    }
    let band = |mask: u8, rec: &PingRecord| band_s(rec, mask, config);
    let mut mask = mask;
    // First arrival first: an untrusted arrival earlier than the trusted
    // band wins if a trusted channel, decided again inside its band, finds
    // a clean arrival there too (a direct path the others missed behind
    // their echoes; `confirms_an_earlier_arrival`). A lone click earlier
    // than the ping is not confirmed.
    let (trust_lo, _) = band(mask, rec);
    let early = (0..CHANNELS)
        .filter(|&ch| mask & (1 << ch) == 0)
        .filter_map(|ch| rec.channels[ch].map(|a| (ch, a.arrival_s)))
        .filter(|&(_, t)| t < trust_lo)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((ech, _)) = early {
        let (lo, hi) = band_s(rec, 1 << ech, config);
        let mut confirmed = 1u8 << ech;
        let mut found = [None; CHANNELS];
        for ch in (0..CHANNELS).filter(|&ch| mask & (1 << ch) != 0) {
            if let Some(a) = redo(ch, lo, hi).filter(confirms_an_earlier_arrival) {
                found[ch] = Some(a);
                confirmed |= 1 << ch;
            }
        }
        if confirmed.count_ones() >= 2 {
            for (slot, f) in rec.channels.iter_mut().zip(found) {
                if f.is_some() {
                    *slot = f;
                }
            }
            mask = confirmed;
        }
    }
    let (band_lo, band_hi) = band(mask, rec);
    let agreeing = mask.count_ones();
    for ch in 0..CHANNELS {
        // Doubtful (`Marginal`) arrivals are replaced, and so is any arrival
        // LATER than a pulse start on which at least two channels agree
        // (`later_than_agreed_start`). Otherwise a clean pulse that breaks
        // the triangle is reported as measured, for the preprocessing check
        // of Eq. (1)–(3) to flag.
        if mask & (1 << ch) != 0 {
            continue;
        }
        let Some(a) = rec.channels[ch] else { continue };
        if a.quality == ArrivalQuality::Marginal {
            rec.channels[ch] = redo(ch, band_lo, band_hi);
        } else if later_than_agreed_start(a.arrival_s, band_hi, agreeing) {
            // Replaced when this channel's own samples hold the pulse start
            // in the band; otherwise missing when the agreeing channels'
            // pulse is the stronger (`later_path_is_weaker`), else reported
            // as measured, for the triangle check.
            let strongest = (0..CHANNELS)
                .filter(|&c| mask & (1 << c) != 0)
                .filter_map(|c| rec.channels[c].map(|b| b.snr_db))
                .fold(f32::NEG_INFINITY, f32::max);
            rec.channels[ch] = match redo(ch, band_lo, band_hi) {
                Some(found) => Some(found),
                None if later_path_is_weaker(config, a.snr_db, strongest) => None,
                None => Some(a),
            };
        }
    }
}

/// Rule "a doubtful fit does not overturn the trusted channels": a trusted
/// channel decided again in an earlier arrival's band confirms it only with
/// a clean fit, not a `Marginal` one (a fit whose refit left impulsive
/// samples out). The confirmation replaces the trusted channels' arrivals
/// with earlier ones; an impulse in that band, its samples masked, leaves
/// a fit at 11–18 dB on what remains. Sweep seed 1 (harbour, shrimp
/// clicks from random directions, so one click is consistent across
/// channels): indices 653, 948, 1258 and 1613 reported two channels on one
/// click 23–60 m ahead of a 17–23 dB pulse, each confirmed by a `Marginal`
/// fit; with this rule the class's false fixes fall 128 → 119 and its
/// largest error 60.7 → 20.7 m (session 10, `docs/ranging.md`).
fn confirms_an_earlier_arrival(a: &ChannelArrival) -> bool {
    a.quality != ArrivalQuality::Marginal
}

/// Rule "the first arrival is the direct path" across channels: an arrival
/// at `arrival_s`, after the band `..band_hi_s` in which `agreeing` ≥ 2
/// channels found a consistent pulse start, cannot be the direct path when
/// the channel's own samples hold a pulse start in that band (the caller
/// decides the channel again there and keeps the arrival if none is found:
/// a clean impossible triple goes to the triangle check). One
/// emission reaches hydrophones 0.6 m apart within the array's 0.4 ms
/// (`band_s`); the direct path is the shortest, so a pulse start that two
/// channels agree on before it is the direct path and this channel's
/// arrival is a later path (a bottom echo that passes every shape check:
/// sweep seed 2026 index 173, 19.6 m late on one channel on every ping).
fn later_than_agreed_start(arrival_s: f64, band_hi_s: f64, agreeing: u32) -> bool {
    agreeing >= 2 && arrival_s >= band_hi_s
}

/// Rule "a later path is weaker than the direct path": a clean arrival
/// after a pulse start two channels agree on, with no pulse start of its
/// own in their band, is a later path of that emission (it cannot be its
/// direct path: `later_than_agreed_start`) when it is weaker than the
/// agreeing pulse (`snr_db` below their strongest): a reflection (|R| ≤ 1)
/// over a longer path arrives weaker than the direct path. It is then
/// reported missing instead of as this channel's range (sweep seed 1,
/// index 177: a bottom echo 19.6 m late on one channel on 6 of 7 pings,
/// its direct pair failing the shape check there). "Weaker" is a test:
/// the difference of the two SNRs beyond `SHAPE_Z` of its standard
/// deviation (`snr_db_sd`), so an arrival as strong as the pair is called
/// weaker with probability 1e-4. A clean arrival not weaker than the
/// agreeing pair (two channels' fits at noise level on one click, ahead of
/// the true pulse; or a pulse the others cannot be the direct path of) is
/// kept, for the triangle check.
fn later_path_is_weaker(config: &RangingConfig, later_snr_db: f32, agreeing_snr_db: f32) -> bool {
    let sd = snr_db_sd(config, later_snr_db).hypot(snr_db_sd(config, agreeing_snr_db));
    f64::from(agreeing_snr_db - later_snr_db) > SHAPE_Z * sd
}

/// Standard deviation of an arrival's `snr_db`, dB: the fitted amplitude's
/// relative error is `1/√(SNR·N)` (unknown amplitude and phase; `N` the
/// pulse's energy in samples of unit amplitude, [`pulse_energy_over_noise`]), and
/// `snr_db` is 20·log10 of the amplitude: `8.69/√(SNR·N)` (0.04 dB for the
/// 1 ms pulse at 40 kHz and 31 dB, 0.4 dB at 12 dB).
fn snr_db_sd(config: &RangingConfig, snr_db: f32) -> f64 {
    20.0 * core::f64::consts::LOG10_E / pulse_energy_over_noise(config, snr_db).sqrt()
}

/// The pulse's energy over the noise variance per sample, `E/σ² = SNR·N`,
/// at an arrival's `snr_db` (`N` the pulse's energy in samples of unit
/// amplitude, at least 1; the SNR clamped to −20…60 dB).
fn pulse_energy_over_noise(config: &RangingConfig, snr_db: f32) -> f64 {
    let wf = &config.waveform;
    let energy = wf.support_s() * config.sample_rate_hz * wf.energy_fraction();
    let snr = 10f64.powf(snr_db.clamp(-20.0, 60.0) as f64 / 10.0);
    snr * energy.max(1.0)
}

/// Whether two arrivals of one ping can be one emission: their ranges
/// within the triangle's side plus the tolerance and both arrivals' timing
/// slack (Eq. (1)–(3)).
pub(crate) fn agree(config: &RangingConfig, a: &ChannelArrival, b: &ChannelArrival) -> bool {
    let base_m = config.detection.array_side_m + config.detection.consistency_tolerance_m;
    (a.range_m - b.range_m).abs() <= base_m + slack_m(config, a.snr_db) + slack_m(config, b.snr_db)
}

/// Allowance for one arrival's timing error at its SNR, m: the spread of
/// the matched-filter envelope's peak, `c·T / √(2·E/σ²)` with `T` the pulse
/// length and `E/σ²` its energy over the noise variance per sample. It
/// bounds a weak pulse's fit error (measured: the fit's RMSE is below it at
/// every SNR of the accuracy report), and is 1.7 cm for the 1 ms pulse at
/// 20 dB, 12 cm at 3 dB.
pub(crate) fn slack_m(config: &RangingConfig, snr_db: f32) -> f64 {
    config.sound_speed.m_per_s() * config.waveform.support_s()
        / (2.0 * pulse_energy_over_noise(config, snr_db)).sqrt()
}

/// The band of arrival times, s, consistent with every arrival of the
/// channels in `mask`: within `side + tolerance + 2·slack` of each (the new
/// arrival is given the same slack as the one it is checked against).
pub(crate) fn band_s(rec: &PingRecord, mask: u8, config: &RangingConfig) -> (f64, f64) {
    let c = config.sound_speed.m_per_s();
    let base_m = config.detection.array_side_m + config.detection.consistency_tolerance_m;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for ch in (0..CHANNELS).filter(|&ch| mask & (1 << ch) != 0) {
        if let Some(a) = rec.channels[ch] {
            let span_s = (base_m + 2.0 * slack_m(config, a.snr_db)) / c;
            lo = lo.max(a.arrival_s - span_s);
            hi = hi.min(a.arrival_s + span_s);
        }
    }
    (lo, hi)
}

/// Most pings back a channel's last trusted range gates its arrival.
const GATE_PINGS: u64 = 5;

/// Continuity gate, two rules against the channel's last trusted range (at
/// most `GATE_PINGS` pings back):
///
/// - **A later path** (`later_path_allowance_m`): any arrival later than
///   the channel's last range that another channel agreed with (`agreed`,
///   any quality: noise does not agree across hydrophones, and the
///   two-path fits of a direct path and its surface echo are `Marginal`)
///   by more than the range can grow in the elapsed time is not
///   the direct path; it is decided again inside the band the track
///   allows, or reported missing. The direct path is the first: an
///   earlier arrival is never gated by this rule.
/// - **A jump**: a `Marginal` arrival more than `max_jump_m` per ping
///   elapsed from the last `Good`/`Clipped` range (`good`) either way is
///   decided again inside that band, or reported missing. A vehicle does not jump tens of metres between
///   pings; a click or a burst that passed the shape check near the noise
///   level does.
///
/// Neither rule holds for long: after `GATE_PINGS` pings without a trusted
/// range the channel's next arrival is taken as it is.
pub(crate) fn gate(
    rec: &mut PingRecord,
    memory: &Trusted,
    config: &RangingConfig,
    redo: &mut impl FnMut(usize, f64, f64) -> Option<ChannelArrival>,
) {
    let jump = config.detection.max_jump_m;
    let c = config.sound_speed.m_per_s();
    let recent = |slot: Option<(u64, f64)>| {
        slot.and_then(|(k, r)| {
            let gap = rec.ping.saturating_sub(k);
            (gap > 0 && gap <= GATE_PINGS).then_some((gap, r))
        })
    };
    let band = |r: f64, allowed: f64| {
        (
            rec.emission_s + (r - allowed) / c,
            rec.emission_s + (r + allowed) / c,
        )
    };
    for ch in 0..CHANNELS {
        let Some(a) = rec.channels[ch] else { continue };
        if let Some((gap, r)) = recent(memory.agreed[ch]).filter(|_| memory.on_track(ch, config)) {
            let observed = memory.agreed_rate_m_per_s(ch, config.interval_s);
            if let Some(allowed) = later_path_allowance_m(config, gap, observed, a.snr_db) {
                if a.range_m - r > allowed {
                    let (lo, hi) = band(r, allowed);
                    rec.channels[ch] = redo(ch, lo, hi);
                    continue;
                }
            }
        }
        let Some((gap, r)) = recent(memory.good[ch]) else {
            continue;
        };
        if a.quality != ArrivalQuality::Marginal || jump.is_nan() || jump <= 0.0 {
            continue;
        }
        let allowed = jump * gap as f64;
        if (a.range_m - r).abs() <= allowed {
            continue;
        }
        let (lo, hi) = band(r, allowed);
        rec.channels[ch] = redo(ch, lo, hi);
    }
}

/// Rule "a later path cannot follow the track": the most a channel's
/// range can have grown in `gap` pings since the last agreed range, m:
/// `max_range_rate_m_per_s` plus the rate the channel's last two agreed
/// ranges show (`observed_m_per_s`: a buoy racing after its UUV at 8 m/s
/// keeps growing ranges at its speed), over the elapsed time; plus the
/// array's side (a hydrophone moves by up to it as the buoy turns or
/// tilts) and twice the timing slack of an arrival at `snr_db` (`slack_m`:
/// this one's and the trusted one's). At the default 4 m/s, a still track
/// and 0.2 s pings, one ping allows 1.4 m; a bottom echo in issue 8's
/// stated range arrives 2–15 ms (3–22 m) after the direct path, a surface
/// echo overlaps it (0.05–0.6 ms) and is the two-path model's. `None`:
/// the rule is off.
fn later_path_allowance_m(
    config: &RangingConfig,
    gap: u64,
    observed_m_per_s: f64,
    snr_db: f32,
) -> Option<f64> {
    let rate = config.detection.max_range_rate_m_per_s;
    (rate > 0.0).then(|| {
        (rate + observed_m_per_s.abs()) * gap as f64 * config.interval_s
            + config.detection.array_side_m
            + 2.0 * slack_m(config, snr_db)
    })
}

/// Each channel's last trusted ranges, `(ping, range_m)`, for [`gate`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Trusted {
    /// The last `Good`/`Clipped` range (the jump rule).
    pub good: [Option<(u64, f64)>; CHANNELS],
    /// The last range another channel of the same ping agreed with, within
    /// the triangle's side plus both timing slacks (the later-path rule).
    pub agreed: [Option<(u64, f64)>; CHANNELS],
    /// The agreed range before it.
    pub agreed_before: [Option<(u64, f64)>; CHANNELS],
}

impl Trusted {
    /// Whether channel `ch`'s last agreed range continues the one before
    /// it: within `GATE_PINGS` pings, no farther from it than the range can
    /// move in that time (`later_path_allowance_m` on a still track).
    /// Two channels can agree on a click (a plane wave from any direction
    /// crosses the array within its side); two clicks on one track of
    /// consecutive pings are as unlikely as the ranges of a true track are
    /// likely to continue. A lone agreed range gates nothing.
    fn on_track(&self, ch: usize, config: &RangingConfig) -> bool {
        self.last_two_agreed(ch).is_some_and(|(gap, dr)| {
            later_path_allowance_m(config, gap, 0.0, f32::INFINITY)
                .is_some_and(|allowed| dr.abs() <= allowed)
        })
    }

    /// The rate channel `ch`'s last two agreed ranges show, m/s (0 without
    /// two within `GATE_PINGS` pings of each other).
    fn agreed_rate_m_per_s(&self, ch: usize, interval_s: f64) -> f64 {
        self.last_two_agreed(ch)
            .map_or(0.0, |(gap, dr)| dr / (gap as f64 * interval_s))
    }

    /// Channel `ch`'s last two agreed ranges, when within `GATE_PINGS`
    /// pings of each other: the pings between them and the range's change.
    fn last_two_agreed(&self, ch: usize) -> Option<(u64, f64)> {
        match (self.agreed_before[ch], self.agreed[ch]) {
            (Some((k0, r0)), Some((k1, r1))) if k1 > k0 && k1 - k0 <= GATE_PINGS => {
                Some((k1 - k0, r1 - r0))
            }
            _ => None,
        }
    }
}

/// Updates each channel's last trusted ranges after a record.
pub(crate) fn remember(rec: &PingRecord, config: &RangingConfig, memory: &mut Trusted) {
    for ch in 0..CHANNELS {
        let Some(a) = rec.channels[ch] else { continue };
        if a.quality != ArrivalQuality::Marginal {
            memory.good[ch] = Some((rec.ping, a.range_m));
        }
        let agreed = rec
            .channels
            .iter()
            .enumerate()
            .any(|(j, b)| j != ch && b.is_some_and(|b| agree(config, &a, &b)));
        if agreed {
            memory.agreed_before[ch] = memory.agreed[ch];
            memory.agreed[ch] = Some((rec.ping, a.range_m));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arrival(range_m: f64, quality: ArrivalQuality) -> Option<ChannelArrival> {
        Some(ChannelArrival {
            arrival_s: 1.0 + range_m / 1500.0,
            range_m,
            snr_db: 20.0,
            phase_rad: 0.0,
            quality,
        })
    }

    #[test]
    fn the_odd_channel_out_is_decided_again_inside_the_band() {
        use ArrivalQuality::*;
        let cfg = RangingConfig::default();
        let mut rec = PingRecord {
            ping: 5,
            emission_s: 1.0,
            channels: [
                arrival(80.0, Good),
                arrival(52.0, Marginal),
                arrival(80.3, Good),
            ],
        };
        let mut asked = vec![];
        enforce(&mut rec, &cfg, &mut |ch, lo, hi| {
            asked.push((ch, lo, hi));
            None
        });
        // First the earlier arrival asks the trusted channels to confirm it
        // (they find nothing there), then channel B is decided again.
        assert_eq!(asked.iter().map(|a| a.0).collect::<Vec<_>>(), vec![0, 2, 1]);
        let (_, lo, hi) = asked[2];
        // Band: within side + tolerance (0.75 m) + twice the 20 dB slack
        // (1.7 cm) of both trusted arrivals.
        let slack = slack_m(&cfg, 20.0);
        assert!((slack - 0.0174).abs() < 0.001, "{slack}");
        assert!(
            ((hi - 1.0) * 1500.0 - (80.75 + 2.0 * slack)).abs() < 1e-9
                && ((lo - 1.0) * 1500.0 - (79.55 - 2.0 * slack)).abs() < 1e-9
        );
        assert_eq!(rec.channels[1], None);
        assert_eq!(rec.detected_count(), 2);
        // Consistent records are left alone.
        let mut ok = PingRecord {
            ping: 6,
            emission_s: 1.0,
            channels: [
                arrival(80.0, Good),
                arrival(80.5, Marginal),
                arrival(80.3, Good),
            ],
        };
        let before = ok;
        enforce(&mut ok, &cfg, &mut |_, _, _| {
            unreachable!("nothing to redo")
        });
        assert_eq!(ok, before);
    }

    #[test]
    fn only_a_clean_fit_confirms_an_earlier_arrival() {
        use ArrivalQuality::*;
        let cfg = RangingConfig::default();
        // Two clean channels agree at 104 m; channel C holds a weak,
        // doubtful arrival 31 m earlier (seed 1 index 653, ping 0).
        let rec = PingRecord {
            ping: 0,
            emission_s: 1.0,
            channels: [
                arrival(104.0, Good),
                arrival(104.3, Good),
                arrival(72.5, Marginal),
            ],
        };
        // Decided again in channel C's band, channel A (or B) finds a fit
        // there: a `Marginal` one (a masked click) confirms nothing, and
        // channel C is decided again inside the trusted band.
        for (quality, confirmed) in [(Marginal, false), (Good, true)] {
            let mut r = rec;
            enforce(&mut r, &cfg, &mut |ch, lo, hi| {
                let mid = 0.5 * (lo + hi);
                if mid < 1.0 + 90.0 / 1500.0 {
                    (ch != 2).then(|| arrival(72.6, quality)).flatten()
                } else {
                    (ch == 2).then(|| arrival(104.1, Good)).flatten()
                }
            });
            let ranges = r.channels.map(|a| a.map(|a| a.range_m));
            if confirmed {
                assert_eq!(ranges, [Some(72.6), Some(72.6), Some(72.5)], "{quality:?}");
            } else {
                assert_eq!(
                    ranges,
                    [Some(104.0), Some(104.3), Some(104.1)],
                    "{quality:?}"
                );
            }
        }
        assert!(!confirms_an_earlier_arrival(
            &arrival(72.6, Marginal).unwrap()
        ));
        assert!(confirms_an_earlier_arrival(
            &arrival(72.6, Clipped).unwrap()
        ));
    }

    #[test]
    fn a_clean_arrival_after_a_start_two_channels_agree_on_is_a_later_path() {
        use ArrivalQuality::*;
        let cfg = RangingConfig::default();
        // Channel C clean but 19.6 m behind A and B (a bottom echo).
        let mut rec = PingRecord {
            ping: 5,
            emission_s: 1.0,
            channels: [
                arrival(18.9, Marginal),
                arrival(19.0, Marginal),
                arrival(38.6, Good),
            ],
        };
        let mut asked = vec![];
        enforce(&mut rec, &cfg, &mut |ch, lo, hi| {
            asked.push((ch, lo, hi));
            arrival(19.2, Marginal)
        });
        assert_eq!(asked.len(), 1);
        assert_eq!(asked[0].0, 2);
        assert_eq!(rec.channels[2].map(|a| a.range_m), Some(19.2));
        // A clean arrival EARLIER than the pair is kept (first arrival; the
        // trusted channels are asked to confirm it, and find nothing).
        let mut early = PingRecord {
            ping: 6,
            emission_s: 1.0,
            channels: [
                arrival(30.0, Marginal),
                arrival(30.1, Marginal),
                arrival(12.0, Good),
            ],
        };
        enforce(&mut early, &cfg, &mut |_, _, _| None);
        assert_eq!(early.channels[2].map(|a| a.range_m), Some(12.0));
        // A clean later arrival with no pulse start of its own in the band
        // and as strong as the pair is kept (an impossible triple, for the
        // triangle check); weaker than the pair, it is a later path of the
        // pair's emission and reported missing.
        let mut alone = PingRecord {
            ping: 7,
            emission_s: 1.0,
            channels: [
                arrival(18.9, Marginal),
                arrival(19.0, Marginal),
                arrival(38.6, Good),
            ],
        };
        enforce(&mut alone, &cfg, &mut |_, _, _| None);
        assert_eq!(alone.channels[2].map(|a| a.range_m), Some(38.6));
        // Within the SNR estimate's noise of the pair (20 dB: sd 0.14 dB
        // each, 3.719 × 0.19 = 0.72 dB) it is not called weaker; 1 dB
        // weaker it is.
        for (drop_db, kept) in [(0.5f32, true), (1.0, false), (3.0, false)] {
            let mut weaker = alone;
            weaker.channels[2] = arrival(38.6, Good);
            if let Some(a) = weaker.channels[2].as_mut() {
                a.snr_db -= drop_db;
            }
            enforce(&mut weaker, &cfg, &mut |_, _, _| None);
            assert_eq!(weaker.channels[2].is_some(), kept, "{drop_db} dB weaker");
        }
        assert!(
            !later_than_agreed_start(1.2, 1.1, 1),
            "one channel is no agreement"
        );
    }

    #[test]
    fn marginal_jumps_are_gated_good_ones_are_not() {
        use ArrivalQuality::*;
        let cfg = RangingConfig::default();
        let last = Trusted {
            good: [Some((4, 80.0)), Some((4, 80.0)), Some((4, 80.0))],
            ..Trusted::default()
        };
        let mut rec = PingRecord {
            ping: 5,
            emission_s: 1.0,
            channels: [
                arrival(60.0, Marginal),
                arrival(60.0, Good),
                arrival(81.0, Marginal),
            ],
        };
        let mut asked = vec![];
        gate(&mut rec, &last, &cfg, &mut |ch, _, _| {
            asked.push(ch);
            None
        });
        assert_eq!(asked, vec![0]);
        assert_eq!(rec.channels[0], None);
        assert!(rec.channels[1].is_some() && rec.channels[2].is_some());
        let mut memory = Trusted::default();
        remember(&rec, &cfg, &mut memory);
        assert_eq!(memory.good, [None, Some((5, 60.0)), None]);
        // Channel A is gone; B (60 m) and C (81 m) do not agree.
        assert_eq!(memory.agreed, [None; CHANNELS]);
    }

    #[test]
    fn a_later_path_after_an_agreed_range_is_decided_again_near_it() {
        use ArrivalQuality::*;
        let cfg = RangingConfig::default();
        // Two pings ago and one ping ago all three channels agreed at
        // 22 m; now all three are 3.4 m later (a bottom echo 2.3 ms behind
        // the direct path), Good.
        let mut memory = Trusted::default();
        for ping in [3, 4] {
            let prev = PingRecord {
                ping,
                emission_s: 0.8,
                channels: [
                    arrival(22.0, Marginal),
                    arrival(22.3, Marginal),
                    arrival(21.9, Marginal),
                ],
            };
            remember(&prev, &cfg, &mut memory);
            if ping == 3 {
                // A lone agreed range (it could be a click two channels
                // heard) gates nothing.
                let mut rec = prev;
                rec.ping = 4;
                rec.channels = [arrival(25.4, Good); 3];
                let before = rec;
                gate(&mut rec, &memory, &cfg, &mut |_, _, _| unreachable!("lone"));
                assert_eq!(rec, before);
            }
        }
        assert_eq!(memory.good, [None; CHANNELS], "Marginal: not Good");
        assert_eq!(memory.agreed[1], Some((4, 22.3)));
        let later = |r: f64| PingRecord {
            ping: 5,
            emission_s: 1.0,
            channels: [
                arrival(r, Good),
                arrival(r + 0.3, Good),
                arrival(r - 0.1, Good),
            ],
        };
        let mut rec = later(25.4);
        let mut asked = vec![];
        gate(&mut rec, &memory, &cfg, &mut |ch, lo, hi| {
            asked.push((ch, lo, hi));
            (ch == 0).then(|| arrival(22.1, Marginal)).flatten()
        });
        assert_eq!(asked.iter().map(|a| a.0).collect::<Vec<_>>(), vec![0, 1, 2]);
        // The band: the agreed range ± 4 m/s × 0.2 s + the side (0.6 m) +
        // twice the 20 dB slack.
        let allowed = 0.8 + 0.6 + 2.0 * slack_m(&cfg, 20.0);
        let (_, lo, hi) = asked[0];
        assert!(((hi - 1.0) * 1500.0 - (22.0 + allowed)).abs() < 1e-9);
        assert!(((lo - 1.0) * 1500.0 - (22.0 - allowed)).abs() < 1e-9);
        // Found near the track on A; B and C have nothing there: missing,
        // not the later path.
        assert_eq!(rec.channels[0].map(|a| a.range_m), Some(22.1));
        assert_eq!((rec.channels[1], rec.channels[2]), (None, None));
        // Within the allowance (1.2 m later in one ping: 6 m/s with the
        // hydrophone's turn), or earlier by any amount: left alone.
        for r in [23.2, 10.0] {
            let mut ok = later(r);
            let before = ok;
            gate(&mut ok, &memory, &cfg, &mut |_, _, _| {
                unreachable!("not gated")
            });
            assert_eq!(ok, before);
        }
        // Five pings on, the allowance has grown (4.6 m): 3.4 m passes; six
        // pings on, the agreed range has expired.
        for ping in [9, 10] {
            let mut old = later(25.4);
            old.ping = ping;
            let before = old;
            gate(&mut old, &memory, &cfg, &mut |_, _, _| {
                unreachable!("not gated")
            });
            assert_eq!(old, before);
        }
        // A buoy racing away at 6 m/s: two agreed ranges 1.2 m apart make
        // the next 1.6 m allowed, but not 1.2 m + a bottom echo.
        let track = |ranges: [(u64, f64); 2]| {
            let mut memory = Trusted::default();
            for (ping, r) in ranges {
                let mut seen = later(r);
                seen.ping = ping;
                seen.channels = [arrival(r, Marginal); 3];
                remember(&seen, &cfg, &mut memory);
            }
            memory
        };
        let racing = track([(3, 20.8), (4, 22.0)]);
        assert!((racing.agreed_rate_m_per_s(0, 0.2) - 6.0).abs() < 1e-9);
        let mut fast = later(23.6);
        fast.channels = [arrival(23.6, Good); 3];
        let before = fast;
        gate(&mut fast, &racing, &cfg, &mut |_, _, _| {
            unreachable!("its pace")
        });
        assert_eq!(fast, before);
        let mut echo = later(23.2 + 3.4);
        gate(&mut echo, &racing, &cfg, &mut |_, _, _| None);
        assert_eq!(echo.detected_count(), 0);
        // Two agreed ranges 1.6 m apart in one ping (8 m/s, or a click):
        // not a track this rule trusts.
        let jumpy = track([(3, 20.4), (4, 22.0)]);
        let mut rec = later(25.4);
        let before = rec;
        gate(&mut rec, &jumpy, &cfg, &mut |_, _, _| {
            unreachable!("no track")
        });
        assert_eq!(rec, before);
        // Off at a rate of 0.
        let mut off = cfg;
        off.detection.max_range_rate_m_per_s = 0.0;
        let mut rec = later(25.4);
        let before = rec;
        gate(&mut rec, &memory, &off, &mut |_, _, _| unreachable!("off"));
        assert_eq!(rec, before);
    }
}
