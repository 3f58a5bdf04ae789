//! The NMEA checksum: XOR of every byte between `$` (or `!`) and `*`.

use super::read::NmeaError;

/// XOR of the bytes of `body` (the text between `$` and `*`).
pub fn checksum(body: &[u8]) -> u8 {
    body.iter().fold(0u8, |a, &b| a ^ b)
}

/// Splits `$BODY*HH` (surrounding whitespace and CR/LF allowed) into BODY
/// after verifying the checksum. Repeated start characters (`$$GNGGA,…`, as
/// ST Teseo receivers write) count as one: the checksum covers BODY only.
pub fn split_and_verify(line: &str) -> Result<&str, NmeaError> {
    let line = line.trim();
    if !line.is_ascii() {
        return Err(NmeaError::NotAscii);
    }
    let rest = if line.starts_with('$') {
        line.trim_start_matches('$')
    } else {
        line.strip_prefix('!').ok_or(NmeaError::MissingStart)?
    };
    let star = rest.rfind('*').ok_or(NmeaError::MissingChecksum)?;
    let (body, tail) = (&rest[..star], &rest[star + 1..]);
    if tail.len() != 2 {
        return Err(NmeaError::BadChecksumField);
    }
    let found = u8::from_str_radix(tail, 16).map_err(|_| NmeaError::BadChecksumField)?;
    let calculated = checksum(body.as_bytes());
    if calculated != found {
        return Err(NmeaError::ChecksumMismatch { calculated, found });
    }
    Ok(body)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_examples() {
        // The classic GGA example of the NMEA references, checksum 47.
        let s = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n";
        assert!(split_and_verify(s).is_ok());
        assert_eq!(
            split_and_verify("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48"),
            Err(NmeaError::ChecksumMismatch {
                calculated: 0x47,
                found: 0x48
            })
        );
        assert_eq!(split_and_verify("GPGGA,1*00"), Err(NmeaError::MissingStart));
        assert_eq!(
            split_and_verify("$GPGGA,1"),
            Err(NmeaError::MissingChecksum)
        );
        assert_eq!(
            split_and_verify("$GPGGA,1*4"),
            Err(NmeaError::BadChecksumField)
        );
        assert_eq!(
            split_and_verify("$GPGGA,1*ZZ"),
            Err(NmeaError::BadChecksumField)
        );
        assert_eq!(split_and_verify("$GPGGA,é*00"), Err(NmeaError::NotAscii));
        // Lower-case hex is accepted.
        assert!(split_and_verify("$GPHDT,123.456,T*32").is_ok());
        assert!(split_and_verify("$HEHDT,274.07,T*19").is_ok());
        // ST Teseo's doubled start (st-teseo-liv4f.log in gpsd's test logs).
        assert_eq!(
            split_and_verify("$$GNGSA,A,3,44,34,25,11,19,23,38,,,,,,2.5,1.7,1.8,4*3E"),
            Ok("GNGSA,A,3,44,34,25,11,19,23,38,,,,,,2.5,1.7,1.8,4")
        );
    }
}
