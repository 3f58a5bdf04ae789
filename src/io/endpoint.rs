//! `KIND:ADDRESS` arguments of `tracking-buoy run` (`udp:127.0.0.1:10110`,
//! `serial:/dev/ttyUSB0:115200`, `file:out.nmea`, `gpsd:127.0.0.1:2947`,
//! `const:12.5`, `mavlink:udp:0.0.0.0:14550`, `stdin:s16le`, `alsa:hw:1`).

use std::fmt;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;

/// One parsed endpoint.
#[derive(Clone, Debug, PartialEq)]
pub enum Endpoint {
    /// A UDP address (a destination for outputs, a bind address for inputs).
    Udp(SocketAddr),
    /// A serial device and its baud rate.
    Serial {
        /// Device path, e.g. `/dev/ttyUSB0`.
        device: String,
        /// Baud rate.
        baud: u32,
    },
    /// A file path.
    File(PathBuf),
    /// gpsd's JSON service (TCP).
    Gpsd(SocketAddr),
    /// MAVLink over UDP (bind address).
    MavlinkUdp(SocketAddr),
    /// A constant value (depth, m).
    Const(f64),
    /// Raw interleaved samples on standard input in this encoding.
    Stdin(RawEncoding),
    /// An ALSA PCM device name (`hw:1,0`, `default`).
    Alsa(String),
}

/// Sample encodings of raw interleaved audio (`arecord -t raw -f …`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RawEncoding {
    /// Signed 16-bit little-endian.
    S16Le,
    /// Signed 32-bit little-endian.
    S32Le,
    /// 32-bit IEEE float little-endian.
    F32Le,
}

impl RawEncoding {
    /// Bytes per sample.
    pub fn bytes(self) -> usize {
        match self {
            RawEncoding::S16Le => 2,
            RawEncoding::S32Le | RawEncoding::F32Le => 4,
        }
    }
}

/// Why an endpoint argument was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EndpointError {
    /// The option it was given to (`--nmea-out`, …).
    pub option: &'static str,
    /// The text given.
    pub given: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for EndpointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {:?}: {}", self.option, self.given, self.reason)
    }
}

impl std::error::Error for EndpointError {}

/// The endpoint kinds an option accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `udp:HOST:PORT`
    Udp,
    /// `serial:DEV:BAUD`
    Serial,
    /// `file:PATH`
    File,
    /// `gpsd:HOST:PORT`
    Gpsd,
    /// `mavlink:udp:HOST:PORT`
    MavlinkUdp,
    /// `const:VALUE`
    Const,
    /// `stdin:s16le|s32le|f32le`
    Stdin,
    /// `alsa:DEVICE`
    Alsa,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Udp => "udp:HOST:PORT",
            Kind::Serial => "serial:DEV:BAUD",
            Kind::File => "file:PATH",
            Kind::Gpsd => "gpsd:HOST:PORT",
            Kind::MavlinkUdp => "mavlink:udp:HOST:PORT",
            Kind::Const => "const:VALUE",
            Kind::Stdin => "stdin:s16le|s32le|f32le",
            Kind::Alsa => "alsa:DEVICE",
        }
    }
}

fn socket(s: &str) -> Result<SocketAddr, String> {
    s.to_socket_addrs()
        .map_err(|e| format!("address {s:?}: {e}"))?
        .next()
        .ok_or_else(|| format!("address {s:?} resolves to nothing"))
}

/// Parses `text` as one of the `allowed` kinds for option `option`.
pub fn parse(
    option: &'static str,
    text: &str,
    allowed: &[Kind],
) -> Result<Endpoint, EndpointError> {
    let err = |reason: String| EndpointError {
        option,
        given: text.to_string(),
        reason,
    };
    let (kind, rest) = text
        .split_once(':')
        .ok_or_else(|| err("expected KIND:ADDRESS".into()))?;
    let (k, ep) = match kind {
        "udp" => (Kind::Udp, socket(rest).map(Endpoint::Udp)),
        "gpsd" => (Kind::Gpsd, socket(rest).map(Endpoint::Gpsd)),
        "mavlink" => (
            Kind::MavlinkUdp,
            match rest.strip_prefix("udp:") {
                Some(a) => socket(a).map(Endpoint::MavlinkUdp),
                None => Err("only mavlink:udp:HOST:PORT is supported".into()),
            },
        ),
        "serial" => (
            Kind::Serial,
            match rest.rsplit_once(':') {
                Some((dev, baud)) if !dev.is_empty() => baud
                    .parse::<u32>()
                    .ok()
                    .filter(|&b| b > 0)
                    .map(|baud| Endpoint::Serial {
                        device: dev.to_string(),
                        baud,
                    })
                    .ok_or_else(|| format!("baud rate {baud:?} is not a positive integer")),
                _ => Err("expected serial:DEVICE:BAUD".into()),
            },
        ),
        "file" => (
            Kind::File,
            if rest.is_empty() {
                Err("empty path".into())
            } else {
                Ok(Endpoint::File(PathBuf::from(rest)))
            },
        ),
        "const" => (
            Kind::Const,
            rest.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .map(Endpoint::Const)
                .ok_or_else(|| format!("{rest:?} is not a finite number")),
        ),
        "stdin" => (
            Kind::Stdin,
            match rest {
                "s16le" => Ok(Endpoint::Stdin(RawEncoding::S16Le)),
                "s32le" => Ok(Endpoint::Stdin(RawEncoding::S32Le)),
                "f32le" => Ok(Endpoint::Stdin(RawEncoding::F32Le)),
                _ => Err(format!("encoding {rest:?}: expected s16le, s32le or f32le")),
            },
        ),
        "alsa" => (
            Kind::Alsa,
            if rest.is_empty() {
                Err("empty device name".into())
            } else {
                Ok(Endpoint::Alsa(rest.to_string()))
            },
        ),
        other => return Err(err(format!("unknown kind {other:?}"))),
    };
    if !allowed.contains(&k) {
        let names: Vec<&str> = allowed.iter().map(|k| k.name()).collect();
        return Err(err(format!("this option takes {}", names.join(" | "))));
    }
    ep.map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_kind() {
        let all = [
            Kind::Udp,
            Kind::Serial,
            Kind::File,
            Kind::Gpsd,
            Kind::MavlinkUdp,
            Kind::Const,
            Kind::Stdin,
            Kind::Alsa,
        ];
        let p = |s| parse("--x", s, &all).unwrap();
        assert_eq!(
            p("udp:127.0.0.1:10110"),
            Endpoint::Udp("127.0.0.1:10110".parse().unwrap())
        );
        assert_eq!(
            p("serial:/dev/ttyUSB0:115200"),
            Endpoint::Serial {
                device: "/dev/ttyUSB0".into(),
                baud: 115_200
            }
        );
        assert_eq!(p("file:a:b.nmea"), Endpoint::File("a:b.nmea".into()));
        assert_eq!(
            p("gpsd:127.0.0.1:2947"),
            Endpoint::Gpsd("127.0.0.1:2947".parse().unwrap())
        );
        assert_eq!(
            p("mavlink:udp:0.0.0.0:14550"),
            Endpoint::MavlinkUdp("0.0.0.0:14550".parse().unwrap())
        );
        assert_eq!(p("const:12.5"), Endpoint::Const(12.5));
        assert_eq!(p("stdin:s32le"), Endpoint::Stdin(RawEncoding::S32Le));
        assert_eq!(p("alsa:hw:1,0"), Endpoint::Alsa("hw:1,0".into()));
    }

    #[test]
    fn refusals_name_the_option_and_the_problem() {
        let e = parse("--nmea-out", "udp:nohost", &[Kind::Udp]).unwrap_err();
        assert_eq!(e.option, "--nmea-out");
        assert!(e.reason.contains("nohost"), "{e}");
        let e = parse("--nmea-out", "const:3", &[Kind::Udp, Kind::File]).unwrap_err();
        assert!(e.reason.contains("udp:HOST:PORT | file:PATH"), "{e}");
        assert!(parse("--depth", "const:nan", &[Kind::Const]).is_err());
        assert!(parse("--gnss", "serial:/dev/x:0", &[Kind::Serial]).is_err());
        assert!(parse("--gnss", "serial:115200", &[Kind::Serial]).is_err());
        assert!(parse("--audio", "stdin:u8", &[Kind::Stdin]).is_err());
        assert!(parse("--audio", "wav", &[Kind::File]).is_err());
        assert!(parse("--audio", "tcp:1.2.3.4:5", &[Kind::File]).is_err());
    }
}
