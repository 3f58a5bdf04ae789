//! `--nmea-out`: every ping's outcome as NMEA 0183 sentences, CRLF-ended,
//! one sentence per message (one UDP datagram each).
//!
//! Per valid fix, in this order:
//! 1. `$GPGGA` — position, time = the fix's time of validity (the ping's
//!    emission, UTC), quality [`NmeaWriterConfig::gga_quality`];
//! 2. `$GPGST` — its 1σ accuracy;
//! 3. `$PSIMSSB` — the HiPAP USBL position telegram (degrees form);
//! 4. `$PSIMSNS` — the HiPAP attitude telegram of the transceiver (the
//!    buoy): roll, pitch, heading at the ping; unknown parts empty.
//!
//! Per ping without a valid fix: `$GPGGA` with quality **0** (invalid) and
//! empty position fields at the ping's emission time, and `$PSIMSSB` with
//! status **V** and empty position, so a listener always knows the tracker
//! is alive and has no fix; the last fix is never sent again as if new (a
//! fix for a ping already published is refused and counted).

use super::net::{MessageSink, SinkCounters};
use super::nmea::{checksum, write_gga, write_gst, write_psimssb, NmeaWriterConfig, SentenceBuf};
use super::outcome::{BuoyAttitude, PingOutcome};
use core::fmt::{self, Write};
use std::io;

/// Appends `*HH` (checksum of everything after the leading `$`).
fn finish(out: &mut SentenceBuf) -> fmt::Result {
    let sum = checksum(&out.as_str().as_bytes()[1..]);
    write!(out, "*{sum:02X}")
}

fn write_time(out: &mut SentenceBuf, seconds_of_day: Option<f64>, decimals: u32) -> fmt::Result {
    let Some(sod) = seconds_of_day else {
        return Ok(());
    };
    let scale = 10u64.pow(decimals);
    let ticks = ((sod * scale as f64).round() as u64) % (86_400 * scale);
    let (w, f) = (ticks / scale, ticks % scale);
    write!(out, "{:02}{:02}{:02}", w / 3600, w / 60 % 60, w % 60)?;
    write!(out, ".{:0width$}", f, width = decimals as usize)
}

fn opt(out: &mut SentenceBuf, v: Option<f64>, decimals: usize) -> fmt::Result {
    match v {
        Some(v) if v.is_finite() => write!(out, ",{v:.decimals$}"),
        _ => out.write_char(','),
    }
}

/// `$GPGGA` for a ping without a fix: quality 0, empty position, time =
/// the ping's emission time (empty when the clock is unknown).
pub fn write_gga_no_fix<'a>(
    seconds_of_day: Option<f64>,
    cfg: &NmeaWriterConfig,
    out: &'a mut SentenceBuf,
) -> Result<&'a str, fmt::Error> {
    out.clear();
    let [t0, t1] = cfg.talker;
    write!(out, "${}{}GGA,", t0 as char, t1 as char)?;
    write_time(out, seconds_of_day, 2)?;
    out.write_str(",,,,,0,,,,M,,M,,")?;
    finish(out)?;
    Ok(out.as_str())
}

/// `$PSIMSSB` for a ping without a fix: status `V`, empty position.
pub fn write_psimssb_no_fix(
    seconds_of_day: Option<f64>,
    beacon_id: u8,
    out: &mut SentenceBuf,
) -> Result<&str, fmt::Error> {
    out.clear();
    out.write_str("$PSIMSSB,")?;
    write_time(out, seconds_of_day, 3)?;
    write!(out, ",B{:02},V,,D,N,M,,,,,,,N,,", beacon_id.min(99))?;
    finish(out)?;
    Ok(out.as_str())
}

/// The HiPAP attitude telegram of the transceiver (the buoy) at the ping:
///
/// `$PSIMSNS,hhmmss.sss,,1,1,roll,pitch,,heading,,,,,*hh`
///
/// fields: time, name (empty), transceiver 1, transducer 1, roll °, pitch °,
/// heave (empty: not measured), heading ° true, tag, parameters, time age,
/// spare, master/slave (empty). Unknown angles are empty fields, never 0.
pub fn write_psimsns<'a>(
    seconds_of_day: f64,
    att: &BuoyAttitude,
    out: &'a mut SentenceBuf,
) -> Result<&'a str, fmt::Error> {
    out.clear();
    out.write_str("$PSIMSNS,")?;
    write_time(out, Some(seconds_of_day), 3)?;
    out.write_str(",,1,1")?;
    opt(out, att.roll_deg, 2)?;
    opt(out, att.pitch_deg, 2)?;
    out.write_char(',')?;
    opt(out, att.heading_deg.map(|h| h.rem_euclid(360.0)), 2)?;
    out.write_str(",,,,,")?;
    finish(out)?;
    Ok(out.as_str())
}

/// Counters of the NMEA publisher.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NmeaOutCounters {
    /// Pings published with a fix.
    pub fixes: u64,
    /// Pings published as no-fix.
    pub no_fixes: u64,
    /// Outcomes refused because their ping was already published.
    pub repeats_refused: u64,
    /// Sentences that did not fit the sentence buffer (never expected).
    pub format_errors: u64,
}

/// Publishes ping outcomes as NMEA to one sink.
pub struct NmeaPublisher {
    sink: Box<dyn MessageSink>,
    cfg: NmeaWriterConfig,
    sentence: SentenceBuf,
    line: Vec<u8>,
    last_ping: Option<u64>,
    counters: NmeaOutCounters,
}

impl NmeaPublisher {
    /// A publisher writing to `sink`.
    pub fn new(sink: Box<dyn MessageSink>, cfg: NmeaWriterConfig) -> Self {
        NmeaPublisher {
            sink,
            cfg,
            sentence: SentenceBuf::new(),
            line: Vec::with_capacity(super::nmea::MAX_SENTENCE_LEN + 2),
            last_ping: None,
            counters: NmeaOutCounters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> NmeaOutCounters {
        self.counters
    }

    /// The sink's counters (sent, dropped, errors).
    pub fn sink_counters(&self) -> SinkCounters {
        self.sink.counters()
    }

    fn send_sentence(&mut self) -> io::Result<()> {
        self.line.clear();
        self.line
            .extend_from_slice(self.sentence.as_str().as_bytes());
        self.line.extend_from_slice(b"\r\n");
        self.sink.send(&self.line).map(|_| ())
    }

    /// Publishes one ping's outcome. A ping index not above the last one
    /// published is refused (`Ok(false)`): nothing is repeated as new.
    pub fn publish(&mut self, outcome: &PingOutcome, attitude: &BuoyAttitude) -> io::Result<bool> {
        let ping = outcome.ping();
        if self.last_ping.is_some_and(|last| ping <= last) {
            self.counters.repeats_refused += 1;
            return Ok(false);
        }
        self.last_ping = Some(ping);
        let sod = outcome.time_of_validity().map(|t| t.seconds_of_day());
        let mut first_err = None;
        let mut emit = |me: &mut Self, r: fmt::Result| {
            if r.is_err() {
                me.counters.format_errors += 1;
                return;
            }
            if let Err(e) = me.send_sentence() {
                first_err.get_or_insert(e);
            }
        };
        match outcome {
            PingOutcome::Fix(fix) => {
                self.counters.fixes += 1;
                let cfg = self.cfg;
                let r = write_gga(fix, &cfg, &mut self.sentence).map(|_| ());
                emit(self, r);
                let r = write_gst(fix, &cfg, &mut self.sentence).map(|_| ());
                emit(self, r);
                let r = write_psimssb(fix, &cfg, &mut self.sentence).map(|_| ());
                emit(self, r);
                let sod = fix.time_of_validity.seconds_of_day();
                let r = write_psimsns(sod, attitude, &mut self.sentence).map(|_| ());
                emit(self, r);
            }
            PingOutcome::NoFix { .. } => {
                self.counters.no_fixes += 1;
                let cfg = self.cfg;
                let r = write_gga_no_fix(sod, &cfg, &mut self.sentence).map(|_| ());
                emit(self, r);
                let r = write_psimssb_no_fix(sod, 1, &mut self.sentence).map(|_| ());
                emit(self, r);
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(true),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::nmea::{parse_sentence, split_and_verify, NmeaError};

    #[test]
    fn no_fix_gga_is_quality_zero_with_a_valid_checksum() {
        let mut b = SentenceBuf::new();
        let s = write_gga_no_fix(Some(45_319.25), &NmeaWriterConfig::default(), &mut b).unwrap();
        assert!(s.starts_with("$GPGGA,123519.25,,,,,0,"), "{s}");
        split_and_verify(s).unwrap();
        let s = write_gga_no_fix(None, &NmeaWriterConfig::default(), &mut b).unwrap();
        assert!(s.starts_with("$GPGGA,,,,,,0,"), "{s}");
        split_and_verify(s).unwrap();
        let s = write_psimssb_no_fix(Some(1.0), 1, &mut b)
            .unwrap()
            .to_string();
        assert!(s.starts_with("$PSIMSSB,000001.000,B01,V,"), "{s}");
        split_and_verify(&s).unwrap();
    }

    #[test]
    fn psimsns_leaves_unknown_angles_empty() {
        let mut b = SentenceBuf::new();
        let att = BuoyAttitude {
            roll_deg: Some(-1.27),
            pitch_deg: None,
            heading_deg: Some(-109.13),
        };
        let s = write_psimsns(28_577.446, &att, &mut b).unwrap();
        let body = split_and_verify(s).unwrap();
        assert_eq!(body, "PSIMSNS,075617.446,,1,1,-1.27,,,250.87,,,,,");
        // Our own reader sees a well-formed proprietary sentence it skips.
        assert!(matches!(
            parse_sentence(s),
            Err(NmeaError::Unsupported { address }) if &address[..7] == b"PSIMSNS"
        ));
    }
}
