//! CCSDS messages as other tools write them (fixtures/ccsds/peers/, their sources in
//! its README.md): each is read, or refused at its line for a stated reason. And the
//! conventions a message leaves to its parties: two-way ranges, leap seconds.

use std::path::{Path, PathBuf};

use reentry_fit::ccsds::sites::NamedSite;
use reentry_fit::ccsds::tdm::{self, TdmReadOptions, TwoWayRange};
use reentry_fit::geodesy::Site;
use reentry_fit::track::{load, LoadOptions};

fn peers(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/ccsds/peers")
        .join(name)
}

fn station(name: &str, lat: f64, lon: f64, alt: f64) -> NamedSite {
    NamedSite {
        name: name.into(),
        site: Site::wgs84(lat.to_radians(), lon.to_radians(), alt),
        sigma: [
            Some(0.05),
            Some(0.05f64.to_radians()),
            Some(0.05f64.to_radians()),
            Some(0.001),
        ],
    }
}

/// The stations the peers' messages name (places made up where the file does not
/// say: only the reading is tested).
fn stations() -> LoadOptions {
    LoadOptions {
        stations: vec![
            station("DSS-25", 35.3, -116.9, 1.0),
            station("DSS-24", 35.3, -116.9, 1.0),
            station("HBSTK", 40.0, -100.0, 0.5),
            station("Toulouse", 43.604482, 1.443962, 0.172),
            station("USC1", 31.3, 131.1, 0.2),
            station("DSS-16", 35.3, -116.9, 1.0),
            station("DSS-14", 35.4, -116.9, 1.0),
            station("TFRM", 41.6, 0.6, 0.4),
            station("CAMRA", 51.1, -1.4, 0.1),
            station("SMARTNET-01-A-SUTH", -32.4, 20.8, 1.8),
        ],
        ..LoadOptions::default()
    }
}

/// The points of `p` read with the default options.
fn points_read(p: &Path) -> usize {
    load(p, &LoadOptions::default()).unwrap().track.points.len()
}

#[test]
fn every_peer_message_is_read_or_refused_at_its_line_for_a_stated_reason() {
    // (file, line, words of the reason); line 0: the whole file; None: read.
    let table: &[(&str, Option<(usize, &str)>)] = &[
        ("beyond/tdm.kvn", None),
        ("beyond/tdm.xml", None),
        ("orekit/oem-OEMExample5ITRF.txt", None),
        ("orekit/oem-OEMExample5.txt", None),
        ("orekit/oem-OEMExample2.txt", Some((11, "REF_FRAME = TOD"))),
        (
            "orekit/oem-OEM-too-few-covariance-columns.txt",
            Some((55, "covariance row 5 has 4 value(s), expected 5")),
        ),
        (
            "orekit/oem-OEMExample1.txt",
            Some((10, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "orekit/oem-OEMExample3.xml",
            Some((17, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "orekit/tdm-kvn-TDM-Custom-Frame.txt",
            Some((36, "RANGE_UNITS = ru")),
        ),
        (
            "orekit/tdm-kvn-TDM-data-inconsistent-line.txt",
            Some((25, "RECEIVE_FREQ_1 has 3 field(s) after '='")),
        ),
        (
            "orekit/tdm-kvn-TDM-data-number-format-error.txt",
            Some((26, "RECEIVE_FREQ_1: Invalid float")),
        ),
        (
            "orekit/tdm-kvn-TDM-data-wrong-keyword.txt",
            Some((26, "WRONG_KEYWORD is not a TDM data keyword")),
        ),
        (
            "orekit/tdm-kvn-TDM-inconsistent-time-systems.txt",
            Some((29, "TIME_SYSTEM = TCG")),
        ),
        (
            "orekit/tdm-kvn-TDM-issue963.txt",
            Some((25, "RECEIVE_FREQ_1 has 3 field(s)")),
        ),
        (
            "orekit/tdm-kvn-TDM-metadata-number-format-error.txt",
            Some((17, "TRANSMIT_DELAY_1: Invalid float")),
        ),
        (
            "orekit/tdm-kvn-TDM-metadata-timesystem-not-implemented.txt",
            Some((7, "TIME_SYSTEM = WRONG-TIME-SYSTEM")),
        ),
        (
            "orekit/tdm-kvn-TDM-metadata-wrong-keyword.txt",
            Some((16, "WRONG_KEYWORD: Unexpected TDM Metadata key")),
        ),
        (
            "orekit/tdm-kvn-TDMExample15.txt",
            Some((20, "only CLOCK_BIAS, CLOCK_DRIFT")),
        ),
        (
            "orekit/tdm-kvn-TDMExample2.txt",
            Some((24, "only RECEIVE_FREQ_1, TRANSMIT_FREQ_2")),
        ),
        (
            "orekit/tdm-kvn-TDMExample4.txt",
            Some((18, "RANGE_UNITS = ru")),
        ),
        (
            "orekit/tdm-kvn-TDMExample6.txt",
            Some((14, "PATH = 1,2,3,2,1")),
        ),
        (
            "orekit/tdm-kvn-TDMExample8.txt",
            Some((21, "DOPPLER_INTEGRATED is not read")),
        ),
        (
            "orekit/tdm-kvn-TDMExampleAllKeywordsSequential.txt",
            Some((36, "RANGE_UNITS = ru")),
        ),
        (
            "orekit/tdm-kvn-TDMExampleAllKeywordsSequentialWithRollover.txt",
            Some((36, "RANGE_UNITS = ru")),
        ),
        (
            "orekit/tdm-kvn-TDMExampleAllKeywordsSingleDiff.txt",
            Some((19, "MODE = SINGLE_DIFF")),
        ),
        (
            "orekit/tdm-xml-TDM-data-inconsistent-block.xml",
            Some((31, "<observation> has no <EPOCH>")),
        ),
        (
            "orekit/tdm-xml-TDM-data-number-format-error.xml",
            Some((47, "<RECEIVE_FREQ_1>")),
        ),
        (
            "orekit/tdm-xml-TDM-data-wrong-keyword.xml",
            Some((45, "<WRONG_KEYWORD>, which is not a TDM data keyword")),
        ),
        (
            "orekit/tdm-xml-TDM-external-doctype.xml",
            Some((0, "root <foo>")),
        ),
        (
            "orekit/tdm-xml-TDM-inconsistent-time-systems.xml",
            Some((57, "TIME_SYSTEM = TCG")),
        ),
        (
            "orekit/tdm-xml-TDM-metadata-number-format-error.xml",
            Some((24, "<TRANSMIT_DELAY_1>")),
        ),
        (
            "orekit/tdm-xml-TDM-metadata-timesystem-not-implemented.xml",
            Some((14, "TIME_SYSTEM = WRONG-TIME-SYSTEM")),
        ),
        (
            "orekit/tdm-xml-TDM-metadata-wrong-keyword.xml",
            Some((23, "'WRONG_KEYWORD'")),
        ),
        (
            "orekit/tdm-xml-TDM-missing-participants.xml",
            Some((11, "<metadata> has no <PARTICIPANT_1>")),
        ),
        (
            "orekit/tdm-xml-TDM-missing-timesystem.xml",
            Some((16, "<metadata> has no <TIME_SYSTEM>")),
        ),
        (
            "orekit/tdm-xml-TDMExample15.xml",
            Some((0, "only CLOCK_BIAS, CLOCK_DRIFT")),
        ),
        (
            "orekit/tdm-xml-TDMExample2.xml",
            Some((31, "only RECEIVE_FREQ_1, TRANSMIT_FREQ_2")),
        ),
        (
            "orekit/tdm-xml-TDMExample4.xml",
            Some((25, "RANGE_UNITS = ru")),
        ),
        (
            "orekit/tdm-xml-TDMExample6.xml",
            Some((21, "PATH = 1,2,3,2,1")),
        ),
        (
            "orekit/tdm-xml-TDMExample8.xml",
            Some((28, "DOPPLER_INTEGRATED is not read")),
        ),
        (
            "orekit/tdm-xml-TDMExampleAllKeywordsSequential.xml",
            Some((43, "RANGE_UNITS = ru")),
        ),
        (
            "orekit/tdm-xml-TDMExampleAllKeywordsSingleDiff.xml",
            Some((26, "MODE = SINGLE_DIFF")),
        ),
        ("gmat/oem-DemoLEO-1.oem", None),
        (
            "ccsds-ndm-rs/oem-kvn-oem_g11.kvn",
            Some((7, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "ccsds-ndm-rs/oem-kvn-oem_g12.kvn",
            Some((8, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "ccsds-ndm-rs/oem-kvn-oem_g13.kvn",
            Some((8, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "ccsds-ndm-rs/oem-xml-oem_g14.xml",
            Some((17, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e1.kvn",
            Some((23, "only RECEIVE_FREQ_1, TRANSMIT_FREQ_2")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e2.kvn",
            Some((22, "only RECEIVE_FREQ_1, TRANSMIT_FREQ_2")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e3.kvn",
            Some((
                17,
                "only RECEIVE_FREQ_1, TRANSMIT_FREQ_1, TRANSMIT_FREQ_RATE_1",
            )),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e4.kvn",
            Some((18, "RANGE_UNITS = ru")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e5.kvn",
            Some((
                18,
                "only RECEIVE_FREQ_3, TRANSMIT_FREQ_1, TRANSMIT_FREQ_RATE_1",
            )),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e6.kvn",
            Some((13, "PATH = 1,2,3,2,1")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e7.kvn",
            Some((25, "only RECEIVE_FREQ_1, TRANSMIT_FREQ_1")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e8.kvn",
            Some((19, "DOPPLER_INTEGRATED is not read")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e10.kvn",
            Some((12, "MODE = SINGLE_DIFF")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e11.kvn",
            Some((13, "MODE = SINGLE_DIFF")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e15.kvn",
            Some((18, "only CLOCK_BIAS, CLOCK_DRIFT")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e18.kvn",
            Some((19, "only TRANSMIT_PHASE_CT_1")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e20.kvn",
            Some((26, "only RECEIVE_FREQ_1:")),
        ),
        (
            "ccsds-ndm-rs/tdm-xml-tdm_e21.xml",
            Some((23, "only TRANSMIT_FREQ_1, TRANSMIT_FREQ_RATE_1")),
        ),
        (
            "ccsds-ndm-rs/tdm-xml-tdm_e23.xml",
            Some((37, "only DOPPLER_COUNT")),
        ),
        (
            "ccsds-ndm-py/oem-kvn-odmv2-testcase6_abbrev.kvn",
            Some((16, "altitude above the model sphere: 93900.8")),
        ),
        (
            "ccsds-ndm-py/oem-kvn-odmv2-testcase6_abbrev.xml",
            Some((21, "altitude above the model sphere: 93900.8")),
        ),
        (
            "ccsds-ndm-py/oem-kvn-odmv2-testcase7a_xxx.kvn",
            Some((12, "CENTER_NAME = MARS: only EARTH")),
        ),
        (
            "ccsds-ndm-py/oem-kvn-odmv2-testcase7a_xxx.xml",
            Some((14, "CENTER_NAME = MARS: only EARTH")),
        ),
        (
            "ccsds-ndm-py/oem-xml-ndmxml-1.0-oem-2.0-single.xml",
            Some((15, "CENTER_NAME = Saturn")),
        ),
        (
            "ccsds-ndm-py/oem-xml-write_test.xml",
            Some((12, "CENTER_NAME = Saturn")),
        ),
        (
            "ccsds-ndm-py/tdm-kvn-tdm-testcase01b.kvn",
            Some((277, "PARTICIPANT_1 = 'DSS-26' receives the signal")),
        ),
        (
            "ccsds-ndm-py/tdm-kvn-tdm-testcase01b.xml",
            Some((994, "PARTICIPANT_1 = 'DSS-26' receives the signal")),
        ),
        (
            "ccsds-ndm-py/tdm-xml-tdm-testcase01a-fordocument.xml",
            Some((517, "PARTICIPANT_1 = 'DSS-25' receives the signal")),
        ),
        (
            "nyx/oem-GEO_20s.oem",
            Some((24, "altitude above the model sphere: 35787.1")),
        ),
        (
            "nyx/oem-MEO_60s.oem",
            Some((24, "altitude above the model sphere: 20549.2")),
        ),
        (
            "osc/oem-oem_g11.kvn",
            Some((8, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "osc/oem-oem_g12_accelerations.kvn",
            Some((11, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "osc/oem-oem_g13_covariance.kvn",
            Some((9, "CENTER_NAME = MARS BARYCENTER")),
        ),
        (
            "osc/oem-oem_g14.xml",
            Some((17, "CENTER_NAME = MARS BARYCENTER")),
        ),
        // The standard's examples E-9, E-12, E-13, E-14, E-16, E-17, E-19, E-22
        // (503.0-B-2 annex E) as the Rust crate keeps them.
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e9.kvn",
            Some((25, "every time needs RANGE, ANGLE_1 and ANGLE_2")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e12.kvn",
            Some((14, "ANGLE_TYPE = XSYE")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e13.kvn",
            Some((5, "holds only TROPO_DRY, TROPO_WET")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e14.kvn",
            Some((6, "holds only PRESSURE, RHUMIDITY, TEMPERATURE")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e16.kvn",
            Some((17, "from one site leaves the distance")),
        ),
        ("ccsds-ndm-rs/tdm-kvn-tdm_e17.kvn", None),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e19.kvn",
            Some((25, "RANGE_UNITS = ru")),
        ),
        (
            "ccsds-ndm-rs/tdm-kvn-tdm_e22.kvn",
            Some((20, "from one site leaves the distance")),
        ),
        (
            "nyx/oem-LEO_10s.oem",
            Some((368, "two states of one time in one segment")),
        ),
    ];
    let (radar, ephemeris) = (stations(), LoadOptions::default());
    let mut failures = Vec::new();
    for (name, expected) in table {
        let path = peers(name);
        let o = if name.contains("/oem-") {
            &ephemeris
        } else {
            &radar
        };
        let got = load(&path, o);
        match (expected, got) {
            (None, Ok(l)) => assert!(!l.track.points.is_empty(), "{name}"),
            (Some((line, words)), Err(e)) => {
                let shown = e.to_string();
                let at = match e {
                    reentry_fit::Error::Input(i) => i.line.unwrap_or(0),
                    _ => usize::MAX,
                };
                // line 0: the place is not checked (an XML segment's line), only that
                // the reason is the stated one.
                if (*line != 0 && at != *line) || !shown.contains(words) {
                    failures.push(format!(
                        "{name}: expected line {line} {words:?}, got line {at}: {shown}"
                    ));
                }
            }
            (None, Err(e)) => failures.push(format!("{name}: refused: {e}")),
            (Some(_), Ok(_)) => failures.push(format!("{name}: read, expected a refusal")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The Orekit KVN messages are TAB-indented, with blank lines: read as blanks, said.
    let text = std::fs::read_to_string(peers("orekit/tdm-kvn-TDMExample8.txt")).unwrap();
    assert!(text.contains('\t') || text.contains("\n\n") || text.contains("\n "));
}

#[test]
fn a_tdm_inside_an_ndm_root_reads_as_the_tdm_alone() {
    let xml = std::fs::read_to_string(peers("beyond/tdm.xml")).unwrap();
    let start = xml.find("<tdm").unwrap();
    let wrapped = format!(
        "{}<ndm>\n{}\n</ndm>\n",
        &xml[..start],
        xml[start..].trim_end()
    );
    let o = stations();
    let alone = load(&peers("beyond/tdm.xml"), &o).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wrapped.xml");
    std::fs::write(&p, &wrapped).unwrap();
    let inside = load(&p, &o).unwrap();
    assert_eq!(
        alone.track.points,
        inside
            .track
            .points
            .iter()
            .map(|q| {
                let mut q = q.clone();
                q.line -= 1; // the <ndm> line
                q
            })
            .collect::<Vec<_>>()
    );
    // Two messages in one <ndm> are refused at the second.
    let two = wrapped.replace("</ndm>", &format!("{}</ndm>", xml[start..].trim_end()));
    std::fs::write(&p, &two).unwrap();
    let e = load(&p, &o).unwrap_err().to_string();
    assert!(e.contains("2 <tdm> messages"), "{e}");
}

/// beyond writes a two-way RANGE as the round trip 2 rho: read so, the ranges are
/// halved and the note says which convention was applied.
#[test]
fn two_way_ranges_follow_the_stated_convention_and_say_it() {
    let text = std::fs::read_to_string(peers("beyond/tdm.kvn")).unwrap();
    let read = |c: TwoWayRange| {
        let o = TdmReadOptions {
            sites: stations().stations,
            radar_sigma: [None; 4],
            radius_km: 6378.135,
            two_way_range: c,
        };
        tdm::parse_tdm(Path::new("tdm.kvn"), &text, &o).unwrap()
    };
    let half = read(TwoWayRange::Half);
    let trip = read(TwoWayRange::RoundTrip);
    assert_eq!(half.track.points.len(), 108);
    for (h, t) in half.track.points.iter().zip(&trip.track.points) {
        let (h, t) = (h.radar.unwrap(), t.radar.unwrap());
        assert_eq!(t.range_km * 2.0, h.range_km);
        assert_eq!(t.az_rad, h.az_rad);
    }
    // The first tag 2008-09-20T18:16:03.690790, RANGE 4304.325558 km: the bounce
    // time is rho/c before it, rho the one-way distance of the convention.
    let c = reentry_fit::ccsds::SPEED_OF_LIGHT_KM_S;
    let first = |t: &reentry_fit::track::Track| t.epoch_utc.clone().unwrap();
    assert_eq!(
        first(&half.track),
        reentry_fit::track::utc_at("2008-09-20T18:16:03.690790Z", -4304.325558 / c).unwrap()
    );
    assert_eq!(
        first(&trip.track),
        reentry_fit::track::utc_at("2008-09-20T18:16:03.690790Z", -4304.325558 / 2.0 / c).unwrap()
    );
    for (t, words) in [
        (&half, "--two-way-range half, the default"),
        (&trip, "--two-way-range round-trip"),
    ] {
        assert!(
            t.notes
                .iter()
                .any(|n| n.starts_with(tdm::TWO_WAY_NOTE) && n.contains(words)),
            "{:?}",
            t.notes
        );
    }
}

/// A tag inside a leap second is the instant it names (hifitime alone reads
/// 23:59:60.69 as 23:59:59.69), and a track starting just before one keeps its UTC.
#[test]
fn leap_seconds_of_2008_and_2016_are_counted_in_a_tdm() {
    for (day, next) in [("2008-12-31", "2009-01-01"), ("2016-12-31", "2017-01-01")] {
        let mut lines = vec![
            "CCSDS_TDM_VERS = 2.0".to_string(),
            "CREATION_DATE = 2026-12-24T00:00:00".into(),
            "ORIGINATOR = TEST".into(),
            "META_START".into(),
            "TIME_SYSTEM = UTC".into(),
            "PARTICIPANT_1 = Toulouse".into(),
            "PARTICIPANT_2 = V".into(),
            "MODE = SEQUENTIAL".into(),
            "PATH = 1,2,1".into(),
            "TIMETAG_REF = TRANSMIT".into(),
            "ANGLE_TYPE = AZEL".into(),
            "DATA_QUALITY = DEGRADED".into(),
            "META_STOP".into(),
            "DATA_START".into(),
        ];
        let tags = [
            format!("{day}T23:59:58.69"),
            format!("{day}T23:59:59.69"),
            format!("{day}T23:59:60.69"),
            format!("{next}T00:00:00.69"),
        ];
        for t in &tags {
            for (k, v) in [
                ("RANGE", "1000.0"),
                ("ANGLE_1", "10.0"),
                ("ANGLE_2", "20.0"),
            ] {
                lines.push(format!("{k} = {t} {v}"));
            }
        }
        lines.push("DATA_STOP".into());
        let o = TdmReadOptions {
            sites: stations().stations,
            radar_sigma: [None; 4],
            radius_km: 6378.135,
            two_way_range: TwoWayRange::Half,
        };
        let read = tdm::parse_tdm(Path::new("leap.tdm"), &lines.join("\n"), &o).unwrap();
        assert!(
            read.notes
                .iter()
                .any(|n| n.contains("DATA_QUALITY = DEGRADED")),
            "{:?}",
            read.notes
        );
        let t = read.track;
        let ts: Vec<f64> = t.points.iter().map(|p| p.t_s).collect();
        for (i, w) in ts.windows(2).enumerate() {
            assert!((w[1] - w[0] - 1.0).abs() < 1e-9, "{day}: step {i}: {ts:?}");
        }
        // t = 0 is the first bounce, 1000/c after 23:59:58.69; the third point is
        // inside the leap second, written as :60.
        let lt = 1000.0 / reentry_fit::ccsds::SPEED_OF_LIGHT_KM_S;
        let e0 = t.epoch_utc.clone().unwrap();
        assert_eq!(
            reentry_fit::track::utc_at(&e0, 2.0).unwrap(),
            reentry_fit::track::utc_at(&format!("{day}T23:59:60.69Z"), lt).unwrap()
        );
        assert!(reentry_fit::track::utc_at(&e0, 2.0)
            .unwrap()
            .starts_with(&format!("{day}T23:59:60.69")));
    }
}

/// Every UTC time written across a leap second names its instant: a track's times
/// (the report's, a CSV's `time_utc`) and the CCSDS epochs the OEM and RDM write.
#[test]
fn times_written_across_the_2016_leap_second_count_it() {
    let e0 = "2016-12-31T23:59:58.5Z";
    let at = |t: f64| reentry_fit::track::utc_at(e0, t).unwrap();
    assert_eq!(at(1.0), "2016-12-31T23:59:59.500000000Z");
    assert_eq!(at(2.0), "2016-12-31T23:59:60.500000000Z");
    assert_eq!(at(3.0), "2017-01-01T00:00:00.500000000Z");
    let e = reentry_fit::ccsds::epoch_from_track(e0).unwrap();
    let ccsds = |t: f64| {
        reentry_fit::ccsds::format_epoch(
            reentry_fit::ccsds::epoch_plus(e, t),
            hifitime::TimeScale::UTC,
        )
    };
    assert_eq!(ccsds(1.0), "2016-12-31T23:59:59.500000000");
    assert_eq!(ccsds(2.0), "2016-12-31T23:59:60.500000000");
    assert_eq!(ccsds(3.0), "2017-01-01T00:00:00.500000000");
    assert_eq!(
        reentry_fit::track::parse_utc("2016-12-31T23:59:60.5Z").unwrap(),
        at(2.0)
    );
}

/// Rows a day apart cannot be one re-entry: refused at the row after the gap.
#[test]
fn a_gap_longer_than_any_flight_is_refused_at_its_row() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("gap.csv");
    let mut text = String::from("t_s,lat_deg,lon_deg,alt_km\n");
    for (i, t) in [0.0, 1.0, 2.0, 100_002.0, 100_003.0].iter().enumerate() {
        text.push_str(&format!(
            "{t},10.0,{},{}\n",
            20.0 + 0.06 * i as f64,
            100.0 - i as f64
        ));
    }
    std::fs::write(&p, &text).unwrap();
    let e = load(&p, &LoadOptions::default()).unwrap_err();
    let shown = e.to_string();
    assert!(
        shown.contains(":5:") && shown.contains("a gap of 100000 s"),
        "{shown}"
    );
    // A long gap inside a day is kept.
    std::fs::write(
        &p,
        text.replace("\n100002,", "\n1002,")
            .replace("\n100003,", "\n1003,"),
    )
    .unwrap();
    assert_eq!(points_read(&p), 5);
}

/// An OEM's useable span is honoured, and two segments that give one epoch two
/// positions are refused at the second (Orekit's ISS ephemeris, edited).
#[test]
fn useable_times_are_honoured_and_repeated_epochs_refused() {
    let text = std::fs::read_to_string(peers("orekit/oem-OEMExample5ITRF.txt")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("iss.oem");
    let useable = text.replace(
        "STOP_TIME = 2017-04-12T22:31:43.121856\n",
        "USEABLE_START_TIME = 2017-04-11T23:31:43.121856\nUSEABLE_STOP_TIME = 2017-04-12T01:01:43.121856\nSTOP_TIME = 2017-04-12T22:31:43.121856\n",
    );
    std::fs::write(&p, &useable).unwrap();
    let l = load(&p, &LoadOptions::default()).unwrap();
    assert_eq!(l.track.points.len(), 4);
    assert!(l
        .track
        .epoch_utc
        .as_deref()
        .unwrap()
        .starts_with("2017-04-11T23:31:43.121856"));
    assert!(
        l.notes()
            .iter()
            .any(|n| n.contains("45 state(s) outside USEABLE_START_TIME")),
        "{:?}",
        l.notes()
    );
    // The first segment again, 10 m off, as a second segment (1 m or less is one
    // state written twice, read once).
    let start = text.find("META_START").unwrap();
    let shifted = text[start..].replacen("-2757.3016318893897", "-2757.2916318893897", 1);
    std::fs::write(&p, format!("{text}\n{shifted}")).unwrap();
    let e = load(&p, &LoadOptions::default()).unwrap_err().to_string();
    let second = text.lines().count() + 2 + 11; // the blank line, then the copy from META_START
    assert!(
        e.contains(&format!(":{second}:")) && e.contains("lies 10.000 m from it"),
        "{e}"
    );
    // An identical copy is read once.
    std::fs::write(&p, format!("{text}\n{}", &text[start..])).unwrap();
    assert_eq!(points_read(&p), 49);
}

/// Orekit wrote the same ISS ephemeris in GCRF (OEMExample5) and in ITRF
/// (OEMExample5ITRF, its "CIO/2010-based ITRF, simple EOP"): the GCRF one converted
/// here (satkit's IAU 2006/2000A with the bundled IERS EOP) lands on Orekit's ITRF.
/// A frame this tool does not convert (TOD) is refused by name.
#[test]
fn an_inertial_ephemeris_lands_on_another_librarys_itrf() {
    let o = LoadOptions::default();
    let gcrf = load(&peers("orekit/oem-OEMExample5.txt"), &o).unwrap();
    let itrf = load(&peers("orekit/oem-OEMExample5ITRF.txt"), &o).unwrap();
    assert!(gcrf
        .notes()
        .iter()
        .any(|n| n.contains("REF_FRAME = GCRF converted to ITRF")));
    assert_eq!(gcrf.track.points.len(), itrf.track.points.len());
    // Orekit's test ITRF turns out to have no Earth orientation data for 2017 (UT1 =
    // UTC, no polar motion): ours differs from it by the Earth's rotation over UT1 -
    // UTC = +0.4554060 s (the IERS value of the day, bundled), a turn about the pole
    // of omega * dUT1 = 3.3209e-5 rad, and by the pole's offset (0.39", ~13 m).
    let r = o.radius_km;
    let turn: f64 = 7.292_115_146_706_4e-5 * 0.455_406;
    let (mut worst, mut worst_turned): (f64, f64) = (0.0, 0.0);
    for (a, b) in gcrf.track.points.iter().zip(&itrf.track.points) {
        assert_eq!(a.t_s, b.t_s);
        let pa = reentry_fit::geodesy::spherical_to_ecef_km(a.lat_rad, a.lon_rad, a.alt_km, r);
        let pb = reentry_fit::geodesy::spherical_to_ecef_km(b.lat_rad, b.lon_rad, b.alt_km, r);
        let dist = |p: [f64; 3], q: [f64; 3]| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        };
        worst = worst.max(dist(pa, pb));
        // Orekit's point turned west by omega dUT1: with UT1 = UTC its Earth has
        // turned less, so its longitudes are larger by that angle.
        let (c, s) = (turn.cos(), turn.sin());
        let pt = [c * pb[0] + s * pb[1], -s * pb[0] + c * pb[1], pb[2]];
        worst_turned = worst_turned.max(dist(pa, pt));
    }
    eprintln!(
        "GCRF converted here vs Orekit's ITRF: at most {:.1} m apart; {:.1} m once Orekit's UT1 = UTC is turned back",
        worst * 1e3,
        worst_turned * 1e3
    );
    assert!(worst > 0.15 && worst < 0.3, "{worst} km");
    assert!(worst_turned < 0.02, "{worst_turned} km");
    let e = load(&peers("orekit/oem-OEMExample2.txt"), &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains(":11:") && e.contains("REF_FRAME = TOD"), "{e}");
}

/// The review's cases: a RADEC segment without REFERENCE_FRAME is placed at its own
/// segment, not the first; --t-end before a gap keeps one flight; a time cell with a
/// multi-byte character where the seconds are is refused, not a panic.
#[test]
fn refusals_are_placed_where_the_fault_is() {
    let dir = tempfile::tempdir().unwrap();
    let seg = |angle: &str, extra: &str| {
        format!("META_START\nTIME_SYSTEM = UTC\nPARTICIPANT_1 = Toulouse\nPARTICIPANT_2 = V\nMODE = SEQUENTIAL\nPATH = 2,1\nANGLE_TYPE = {angle}\n{extra}META_STOP\nDATA_START\nANGLE_1 = 2026-01-01T00:00:00 10\nANGLE_2 = 2026-01-01T00:00:00 20\nDATA_STOP\n")
    };
    let text = format!(
        "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2026-01-01T00:00:00\nORIGINATOR = T\n{}{}",
        seg("AZEL", ""),
        seg("RADEC", "")
    );
    let p = dir.path().join("two.tdm");
    std::fs::write(&p, &text).unwrap();
    let e = load(&p, &stations()).unwrap_err().to_string();
    let second = text.match_indices("META_START").nth(1).unwrap().0;
    let line = text[..second].lines().count() + 1;
    assert!(
        e.contains(&format!("two.tdm:{line}:")) && e.contains("REFERENCE_FRAME is missing"),
        "{e}"
    );
    // A two-day gap after t = 2 s, with --t-end 2: the rows kept are one flight.
    let csv = "t_s,lat_deg,lon_deg,alt_km\n0,10,20,100\n1,10,20.06,99\n2,10,20.12,98\n200000,10,20.2,97\n";
    let p = dir.path().join("gap.csv");
    std::fs::write(&p, csv).unwrap();
    assert!(load(&p, &LoadOptions::default()).is_err());
    let kept = load(
        &p,
        &LoadOptions {
            t_end_s: Some(2.0),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(kept.track.points.len(), 3);
    let p = dir.path().join("utc.csv");
    std::fs::write(
        &p,
        "time_utc,lat_deg,lon_deg,alt_km\n2016-12-31T23:59:6\u{e9},10,20,100\n",
    )
    .unwrap();
    assert!(load(&p, &LoadOptions::default()).is_err());
}

/// A message whose readable segment comes with one of weather data only, or of
/// frequencies only (the helper of a new user's campaign found both refused
/// whole): the other segment is read, the skipped one named in a note. A message of
/// weather data only is refused at its segment, and an ephemeris whose states
/// all lie outside their useable span says so.
#[test]
fn segments_of_data_not_read_are_skipped_with_a_note_beside_a_readable_one() {
    let dir = tempfile::tempdir().unwrap();
    let radar = std::fs::read_to_string(peers("beyond/tdm.kvn")).unwrap();
    let (header, body) = radar.split_at(radar.find("META_START").unwrap());
    let extra = |data: &str| {
        format!(
            "{header}META_START\nTIME_SYSTEM = UTC\nPARTICIPANT_1 = Toulouse\nPARTICIPANT_2 = 1998-067A\nMODE = SEQUENTIAL\nPATH = 1,2\nMETA_STOP\nDATA_START\n{data}\nDATA_STOP\n{body}"
        )
    };
    let alone = load(&peers("beyond/tdm.kvn"), &stations()).unwrap();
    for (name, data, words) in [
        (
            "weather.kvn",
            "TEMPERATURE = 2008-09-20T18:16:03.690790 290.0\nRHUMIDITY = 2008-09-20T18:16:03.690790 4600",
            "segment 1 (line 5) holds only RHUMIDITY, TEMPERATURE",
        ),
        (
            "frequency.kvn",
            "TRANSMIT_FREQ_1 = 2008-09-20T18:16:03.690790 2.2e9",
            "segment 1 holds no RANGE, ANGLE_1, ANGLE_2 or DOPPLER_INSTANTANEOUS, only TRANSMIT_FREQ_1",
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, extra(data)).unwrap();
        let l = load(&path, &stations()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(l.track.points.len(), alone.track.points.len(), "{name}");
        assert!(
            l.track.notes.iter().any(|n| n.contains(words) && n.contains("skipped")),
            "{name}: {:?}",
            l.track.notes
        );
        // Segment 2 is named as the file numbers it.
        assert!(l.track.notes.iter().any(|n| n.contains("segment 2 (Toulouse)")), "{name}");
    }
    // Weather only: refused at its segment.
    let path = dir.path().join("weather-only.kvn");
    std::fs::write(
        &path,
        format!("{header}META_START\nTIME_SYSTEM = UTC\nPARTICIPANT_1 = Toulouse\nMETA_STOP\nDATA_START\nTEMPERATURE = 2008-09-20T18:16:03.690790 290.0\nDATA_STOP\n"),
    )
    .unwrap();
    let e = load(&path, &stations()).unwrap_err().to_string();
    assert!(
        e.contains("weather-only.kvn:5:") && e.contains("holds only TEMPERATURE"),
        "{e}"
    );
    // Every state outside USEABLE_START_TIME..USEABLE_STOP_TIME.
    let oem = std::fs::read_to_string(peers("osc/oem-oem_g11.kvn"))
        .unwrap()
        .replace("MARS BARYCENTER", "EARTH");
    let path = dir.path().join("useless.kvn");
    std::fs::write(&path, oem).unwrap();
    let e = load(&path, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no states to read") && e.contains("outside USEABLE_START_TIME"),
        "{e}"
    );
}
