//! The GNSS epoch assembler on each log style real receivers write (crafted
//! here after the sentence orders of published logs, checksums computed):
//! Hemisphere (HDT, GGA, VTG, ZDA, no RMC), ST Teseo (`$$`-doubled starts,
//! long `$PSTM` lines), THS with its mode, GNS, HDG with and without
//! variation, Garmin (GGA quality 1 while RMC says V), u-blox (RMC, VTG, GGA,
//! GSA, GSV, GLL, GST, ZDA), and the rules: not-real fixes, VTG mode N, an
//! empty HDT, maximum ages, bad checksums and garbage counted, line and byte
//! input identical in any chunking.

use tracking_buoy::io::nmea::{
    checksum, BuoyEpoch, EpochAssembler, EpochConfig, EpochCounters, GnssReader, HeadingKind,
    HeadingSource, ModeSet, UntimedOrder,
};

fn s(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body.as_bytes()))
}

fn by_lines(lines: &[String], config: EpochConfig) -> (Vec<BuoyEpoch>, EpochCounters) {
    let mut a = EpochAssembler::new(config);
    let mut out = Vec::new();
    for l in lines {
        a.push_line(l, &mut |e| out.push(*e));
    }
    a.finish(&mut |e| out.push(*e));
    (out, a.counters())
}

fn by_bytes(text: &[u8], chunk: usize, config: EpochConfig) -> (Vec<BuoyEpoch>, EpochCounters) {
    let mut a = EpochAssembler::new(config);
    let mut out = Vec::new();
    for c in text.chunks(chunk) {
        a.push_bytes(c, &mut |e| out.push(*e));
    }
    a.finish(&mut |e| out.push(*e));
    (out, a.counters())
}

/// Lines and every chunking of the bytes give the same epochs and counters.
fn all_ways(lines: &[String], config: EpochConfig) -> (Vec<BuoyEpoch>, EpochCounters) {
    let got = by_lines(lines, config);
    let text = lines.join("\r\n") + "\r\n";
    for chunk in [1, 2, 3, 7, 61, 4096] {
        let b = by_bytes(text.as_bytes(), chunk, config);
        assert_eq!(b.0, got.0, "epochs, chunk {chunk}");
        assert_eq!(b.1, got.1, "counters, chunk {chunk}");
    }
    got
}

fn hms(t: f64) -> String {
    let whole = t.floor() as u32;
    format!(
        "{:02}{:02}{:05.2}",
        whole / 3600,
        whole / 60 % 60,
        t - f64::from(whole / 3600 * 3600 + whole / 60 % 60 * 60)
    )
}

fn gga(talker: &str, t: f64, quality: u8) -> String {
    s(&format!(
        "{talker}GGA,{},4807.0380,N,01131.0000,E,{quality},12,0.8,545.4,M,46.9,M,,",
        hms(t)
    ))
}

fn sod(h: u32, m: u32, sec: f64) -> f64 {
    f64::from(h * 3600 + m * 60) + sec
}

#[test]
fn hemisphere_gga_vtg_hdt_zda_without_rmc() {
    // hemi.log order: HDT, GGA, VTG, then ZDA every other second; no RMC.
    let mut lines = Vec::new();
    for k in 0..6u32 {
        let t = sod(19, 39, 13.0) + f64::from(k);
        lines.push(s(&format!("GPHDT,{}.5,T", 100 + k)));
        lines.push(gga("GP", t, 2));
        lines.push(s("GPVTG,054.7,T,034.4,M,000.4,N,000.7,K,D"));
        if k % 2 == 0 {
            lines.push(s(&format!("GPZDA,{},07,09,2018,00,00", hms(t))));
        }
    }
    let (e, c) = all_ways(&lines, EpochConfig::default());
    assert_eq!(c.epochs, 6);
    assert_eq!(c.nmea.bad(), 0);
    for (k, ep) in e.iter().enumerate() {
        let p = ep.time.parts();
        assert_eq!(
            (p.year, p.month, p.day, p.hour, p.minute),
            (2018, 9, 7, 19, 39)
        );
        assert_eq!(p.second, 13 + k as u32);
        // Each HDT leads its epoch (it came before the epoch's GGA).
        let h = ep.heading.unwrap();
        assert_eq!(h.deg, 100.5 + k as f64, "epoch {k}");
        assert_eq!((h.kind, h.source), (HeadingKind::True, HeadingSource::Hdt));
        assert_eq!(h.time, ep.time);
        let pos = ep.position.unwrap();
        assert_eq!(pos.quality, 2);
        // Altitudes stay in the GGA's datum.
        assert_eq!(
            (pos.alt_msl_m, pos.geoid_separation_m),
            (Some(545.4), Some(46.9))
        );
        assert!((ep.velocity.unwrap().sog_m_s - 0.4 * 1852.0 / 3600.0).abs() < 1e-12);
    }
    // The old reader now dates a Hemisphere log too (ZDA).
    let mut r = GnssReader::new();
    for l in &lines {
        r.push_line(l);
    }
    assert_eq!(r.buoy_fix().unwrap().date, Some((2018, 9, 7)));
    // Forcing the other order moves every heading one epoch back.
    let cfg = EpochConfig {
        untimed_order: UntimedOrder::Previous,
        ..EpochConfig::default()
    };
    let (e, _) = by_lines(&lines, cfg);
    assert_eq!(e[0].heading.unwrap().deg, 101.5);
    assert_eq!(e[1].heading.unwrap().deg, 102.5);
}

#[test]
fn teseo_doubled_starts_and_long_proprietary_lines() {
    // st-teseo-liv4f.log: every sentence starts "$$", status dumps $$PSTM….
    let mut text = String::new();
    let mut lines = Vec::new();
    for k in 0..4u32 {
        let t = sod(10, 0, 0.0) + f64::from(k);
        let gga = gga("GN", t, 1);
        let rmc = s(&format!(
            "GNRMC,{},A,4807.0380,N,01131.0000,E,0.1,0.0,140326,,,A",
            hms(t)
        ));
        let gst = s(&format!("GNGST,{},1.2,0.9,0.5,45.0,0.8,0.6,1.5", hms(t)));
        let pstm = format!("$PSTMANTENNASTATUS,{}*00", "0,".repeat(100));
        for l in [gga, rmc, gst, pstm] {
            let doubled = format!("${l}");
            text.push_str(&doubled);
            text.push_str("\r\n");
            lines.push(doubled);
        }
    }
    let (e, c) = all_ways(&lines, EpochConfig::default());
    assert_eq!(c.epochs, 4);
    assert_eq!(c.nmea.skipped_proprietary, 4);
    assert_eq!(c.nmea.bad(), 0, "{c:?}");
    assert_eq!(c.nmea.ok, 12);
    let sigma = e[2].position.unwrap().sigma.unwrap();
    assert_eq!(
        (sigma.lat_m, sigma.lon_m, sigma.alt_m),
        (Some(0.8), Some(0.6), Some(1.5))
    );
    assert_eq!(e[0].time.parts().day, 14);
    // The plain reader counts the same through lines and bytes.
    let mut a = GnssReader::new();
    let mut b = GnssReader::new();
    for l in &lines {
        a.push_line(l);
    }
    b.push_bytes(text.as_bytes(), &mut |_| {});
    assert_eq!(a.counters(), b.counters());
    assert_eq!(a.buoy_fix(), b.buoy_fix());
}

fn dated(mut lines: Vec<String>) -> Vec<String> {
    lines.insert(0, s("GPZDA,095959.00,14,03,2026,00,00"));
    lines
}

#[test]
fn ths_mode_is_honoured() {
    let t = |k: u32| sod(10, 0, f64::from(k));
    let lines = dated(vec![
        gga("GN", t(0), 4),
        s("GNTHS,10.0,A"),
        gga("GN", t(1), 4),
        s("GNTHS,20.0,E"),
        gga("GN", t(2), 4),
        s("GNTHS,,V"),
        gga("GN", t(3), 4),
    ]);
    let (e, c) = all_ways(&lines, EpochConfig::default());
    let h: Vec<_> = e.iter().map(|e| e.heading.map(|h| h.deg)).collect();
    // ZDA epoch, then: A taken; E refused (the A one is carried, 1 s old);
    // V ends the heading.
    assert_eq!(h, [None, Some(10.0), Some(10.0), None, None]);
    assert_eq!(c.headings_refused, 1);
    assert_eq!(e[1].heading.unwrap().source, HeadingSource::Ths);
    let cfg = EpochConfig {
        ths_modes: ModeSet::of(b"AE"),
        ..EpochConfig::default()
    };
    let (e, _) = by_lines(&lines, cfg);
    assert_eq!(e[2].heading.unwrap().deg, 20.0);
}

#[test]
fn gns_positions_by_mode() {
    let t = |k: u32| hms(sod(10, 0, f64::from(k)));
    let lines = dated(vec![
        s(&format!(
            "GNGNS,{},4807.0380,N,01131.0000,E,RRNN,20,0.6,545.4,46.9,1.0,0000,V",
            t(0)
        )),
        s(&format!(
            "GNGNS,{},4807.0380,N,01131.0000,E,NNNN,00,,,,,,V",
            t(1)
        )),
        s(&format!(
            "GNGNS,{},4807.0380,N,01131.0000,E,EENN,04,9.0,545.4,46.9,,,V",
            t(2)
        )),
    ]);
    let mut cfg = EpochConfig {
        position_max_age_s: 0.0,
        ..EpochConfig::default()
    };
    let (e, c) = all_ways(&lines, cfg);
    let q: Vec<_> = e.iter().map(|e| e.position.map(|p| p.quality)).collect();
    assert_eq!(q, [None, Some(4), None, None]);
    assert_eq!(c.not_fixes, 2);
    let p = e[1].position.unwrap();
    assert_eq!(
        (p.satellites, p.hdop, p.alt_msl_m),
        (Some(20), Some(0.6), Some(545.4))
    );
    cfg.accept_estimated = true;
    let (e, _) = by_lines(&lines, cfg);
    assert_eq!(e[3].position.unwrap().quality, 6);
}

#[test]
fn hdg_only_with_variation_and_flagged() {
    let t = |k: u32| sod(10, 0, f64::from(k));
    let lines = dated(vec![
        gga("II", t(0), 1),
        s("IIHDG,101.1,2.0,W,3.5,E"),
        gga("II", t(5), 1),
        s("IIHDG,101.1,,,,"),
    ]);
    let (e, c) = all_ways(&lines, EpochConfig::default());
    let h = e[1].heading.unwrap();
    assert_eq!(h.kind, HeadingKind::MagneticCorrected);
    assert!((h.deg - 102.6).abs() < 1e-9, "{}", h.deg);
    assert!(e[2].heading.is_none(), "no variation: no heading");
    assert_eq!(c.headings_refused, 1);
    // A true heading wins over a magnetic one of the same epoch.
    let both = dated(vec![
        gga("II", t(0), 1),
        s("IIHDG,101.1,0.0,E,3.5,E"),
        s("HEHDT,99.0,T"),
    ]);
    let (e, _) = by_lines(&both, EpochConfig::default());
    assert_eq!(e[1].heading.unwrap().kind, HeadingKind::True);
}

#[test]
fn garmin_rmc_void_is_not_a_fix() {
    // eXplorist/Garmin logs: GGA says quality 1 while RMC says V.
    let t = |k: u32| hms(sod(10, 0, f64::from(k)));
    let lines = vec![
        s(&format!(
            "GPRMC,{},V,4807.0380,N,01131.0000,E,0.0,0.0,140326,,,N",
            t(0)
        )),
        gga("GP", sod(10, 0, 0.0), 1),
        s(&format!(
            "GPRMC,{},A,4807.0380,N,01131.0000,E,0.0,0.0,140326,,,A",
            t(1)
        )),
        gga("GP", sod(10, 0, 1.0), 1),
    ];
    let cfg = EpochConfig {
        position_max_age_s: 0.0,
        ..EpochConfig::default()
    };
    let (e, c) = all_ways(&lines, cfg);
    assert!(e[0].position.is_none());
    assert!(e[1].position.is_some());
    assert_eq!(c.not_fixes, 1);
    let (e, _) = by_lines(
        &lines,
        EpochConfig {
            accept_void_rmc: true,
            ..cfg
        },
    );
    assert!(e[0].position.is_some());
    // The plain reader agrees.
    let mut r = GnssReader::new();
    r.push_line(&lines[0]);
    r.push_line(&lines[1]);
    assert!(r.buoy_fix().is_none());
}

#[test]
fn ublox_burst_with_gst_and_course_fallback() {
    // u-blox order: RMC, VTG, GGA, GSA, GSV…, GLL, GST, ZDA (no heading).
    let mut lines = Vec::new();
    for k in 0..3u32 {
        let t = hms(sod(12, 0, f64::from(k)));
        lines.push(s(&format!(
            "GNRMC,{t},A,4807.0380,N,01131.0000,E,3.000,77.50,140326,,,D"
        )));
        lines.push(s("GNVTG,77.50,T,,M,3.000,N,5.556,K,D"));
        lines.push(gga("GN", sod(12, 0, f64::from(k)), 2));
        lines.push(s("GNGSA,A,3,10,23,18,,,,,,,,,,1.5,0.8,1.2"));
        lines.push(s("GPGSV,1,1,03,10,63,137,17,23,35,289,39,18,20,050,31"));
        lines.push(s(&format!("GNGLL,4807.0380,N,01131.0000,E,{t},A,D")));
        lines.push(s(&format!("GNGST,{t},10,1.2,0.8,30,0.9,0.7,1.9")));
        lines.push(s(&format!("GNZDA,{t},14,03,2026,00,00")));
    }
    let (e, c) = all_ways(&lines, EpochConfig::default());
    assert_eq!(c.epochs, 3);
    assert_eq!(c.nmea.unsupported, 9, "GSA, GSV, GLL");
    assert!(
        e.iter().all(|e| e.heading.is_none()),
        "course is not heading by default"
    );
    let cfg = EpochConfig {
        course_fallback: true,
        ..EpochConfig::default()
    };
    let (e, _) = by_lines(&lines, cfg);
    let h = e[2].heading.unwrap();
    assert_eq!(
        (h.deg, h.kind, h.source),
        (77.5, HeadingKind::CourseOverGround, HeadingSource::Vtg)
    );
    assert_eq!(
        e[2].position.unwrap().sigma.unwrap().semi_major_m,
        Some(1.2)
    );
}

#[test]
fn not_real_fixes_vtg_mode_n_empty_hdt_and_max_ages() {
    let t = |k: f64| sod(10, 0, k);
    let lines = dated(vec![
        gga("GP", t(0.0), 4),
        s("GPHDT,45.0,T"),
        s("GPVTG,,T,,M,0.0,N,0.0,K,N"),
        gga("GP", t(0.5), 6),
        gga("GP", t(1.0), 7),
        gga("GP", t(1.5), 8),
        gga("GP", t(2.0), 0),
        gga("GP", t(3.0), 5),
        s("GPHDT,46.0,T"),
        gga("GP", t(3.5), 5),
        s("GPHDT,,T"),
        gga("GP", t(4.0), 5),
    ]);
    let (e, c) = all_ways(&lines, EpochConfig::default());
    assert_eq!(c.vtg_not_valid, 1);
    assert_eq!(c.not_fixes, 4);
    assert!(e[1].velocity.is_none());
    let pos_time: Vec<_> = e[1..]
        .iter()
        .map(|e| e.position.map(|p| p.time.unix_s - e.time.unix_s))
        .collect();
    // 0.5 and 1.0 s old positions are carried (max age 1 s); 1.5 s is not.
    assert_eq!(
        pos_time,
        [
            Some(0.0),
            Some(-0.5),
            Some(-1.0),
            None,
            None,
            Some(0.0),
            Some(0.0),
            Some(0.0)
        ]
    );
    let heads: Vec<_> = e[1..].iter().map(|e| e.heading.map(|h| h.deg)).collect();
    assert_eq!(
        heads,
        [
            Some(45.0),
            Some(45.0),
            Some(45.0),
            None,
            None,
            Some(46.0),
            None,
            None
        ],
        "the empty HDT ends the heading"
    );
    let cfg = EpochConfig {
        accept_estimated: true,
        accept_manual: true,
        accept_simulated: true,
        position_max_age_s: 0.0,
        ..EpochConfig::default()
    };
    let (e, _) = by_lines(&lines, cfg);
    let q: Vec<_> = e[2..5]
        .iter()
        .map(|e| e.position.map(|p| p.quality))
        .collect();
    assert_eq!(q, [Some(6), Some(7), Some(8)]);
}

#[test]
fn bad_checksums_and_garbage_are_counted_not_fatal() {
    let good = gga("GP", sod(10, 0, 1.0), 1);
    let mut bad = good.clone();
    bad.replace_range(bad.len() - 2.., "00");
    let lines = dated(vec![
        "# log started".to_string(),
        bad,
        "\u{1}\u{2}binary noise".to_string(),
        good,
        s("GPTXT,01,01,02,ANTSTATUS=OK"),
    ]);
    let (e, c) = all_ways(&lines, EpochConfig::default());
    assert_eq!(c.nmea.checksum_errors, 1);
    assert_eq!(c.nmea.garbage, 2);
    assert_eq!(c.nmea.unsupported, 1);
    assert_eq!(c.epochs, 2);
    assert!(e[1].position.is_some());
}

#[test]
fn log_without_a_date_uses_the_fallback_or_drops_counted() {
    let lines = vec![gga("GP", sod(10, 0, 0.0), 1), gga("GP", sod(10, 0, 1.0), 1)];
    let (e, c) = by_lines(&lines, EpochConfig::default());
    assert!(e.is_empty());
    assert_eq!(c.undated_dropped, 2);
    let cfg = EpochConfig {
        fallback_date: Some((2026, 3, 14)),
        ..EpochConfig::default()
    };
    let (e, c) = by_lines(&lines, cfg);
    assert_eq!((e.len(), c.undated_dropped), (2, 0));
    assert_eq!(e[0].time.parts().day, 14);
}

#[test]
fn fast_heading_under_slow_fixes_takes_the_nearest_hdt() {
    // 10 Hz HDT, 1 Hz GGA: headings 0.0, 1.0, … one per 0.1 s.
    let build = |hdt_first: bool| {
        let mut lines = Vec::new();
        let mut h = 0.0;
        for k in 0..3u32 {
            let t = sod(10, 0, f64::from(k));
            let fix = [
                gga("GP", t, 4),
                s(&format!("GPZDA,{},14,03,2026,00,00", hms(t))),
            ];
            if !hdt_first {
                lines.extend_from_slice(&fix);
            }
            for _ in 0..10 {
                lines.push(s(&format!("HEHDT,{h:.1},T")));
                h += 1.0;
            }
            if hdt_first {
                lines.extend_from_slice(&fix);
            }
        }
        lines
    };
    // GGA then its HDTs (trailing): the first HDT after each GGA.
    let (e, _) = all_ways(&build(false), EpochConfig::default());
    let h: Vec<_> = e.iter().map(|e| e.heading.map(|h| h.deg)).collect();
    assert_eq!(h, [Some(0.0), Some(10.0), Some(20.0)]);
    // HDTs then their GGA (leading): the last HDT before each GGA.
    let (e, _) = all_ways(&build(true), EpochConfig::default());
    let h: Vec<_> = e.iter().map(|e| e.heading.map(|h| h.deg)).collect();
    assert_eq!(h, [Some(9.0), Some(19.0), Some(29.0)]);
}

mod props {
    use super::*;
    use proptest::prelude::*;

    fn pool() -> Vec<String> {
        let t = |k: u32| hms(sod(23, 59, 58.0) + f64::from(k) * 0.5);
        vec![
            gga("GN", sod(23, 59, 58.0), 4),
            gga("GN", sod(23, 59, 59.5), 6),
            gga("GP", sod(0, 0, 0.5), 1),
            s(&format!(
                "GNRMC,{},A,4807.0380,N,01131.0000,E,1.0,45.0,140326,,,A",
                t(1)
            )),
            s(&format!("GNRMC,{},V,,,,,,,140326,,,N", t(2))),
            s(&format!("GNZDA,{},14,03,2026,00,00", t(0))),
            s(&format!("GNGST,{},1,1,1,0,1,1,1", t(0))),
            s("HEHDT,12.5,T"),
            s("HEHDT,,T"),
            s("GNTHS,13.0,A"),
            s("GNTHS,14.0,E"),
            s("IIHDG,10.0,1.0,E,2.0,W"),
            s("GNVTG,45.0,T,,M,1.0,N,1.9,K,A"),
            s("GNVTG,,T,,M,,N,,K,N"),
            format!("${}", gga("GN", sod(0, 0, 1.0), 5)),
            format!("$PSTMX,{}*00", "9".repeat(200)),
            "# comment".to_string(),
            "\u{7f}garbage".to_string(),
            "$GPGGA,bad*00".to_string(),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

        #[test]
        fn any_mix_in_any_chunking_gives_the_same_epochs(
            picks in proptest::collection::vec(0usize..19, 0..60),
            noise in proptest::collection::vec(any::<u8>(), 0..40),
            chunk in 1usize..50,
        ) {
            let pool = pool();
            let lines: Vec<String> = picks.iter().map(|&k| pool[k].clone()).collect();
            let cfg = EpochConfig::default();
            let want = by_lines(&lines, cfg);
            let text = lines.join("\n") + "\n";
            prop_assert_eq!(&by_bytes(text.as_bytes(), chunk, cfg), &want);
            // Arbitrary bytes after the log never panic and never touch the
            // epochs already out.
            let mut noisy = text.into_bytes();
            noisy.extend_from_slice(&noise);
            let (e, _) = by_bytes(&noisy, chunk, cfg);
            prop_assert!(e.len() + 1 >= want.0.len());
            for w in want.0.windows(2) {
                prop_assert!(w[1].time.unix_s > w[0].time.unix_s - 43_200.0);
            }
        }
    }
}
