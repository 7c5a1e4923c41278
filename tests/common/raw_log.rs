//! MCAP logs written as another recorder would (the mcap crate's writer, JSON
//! messages): shared by the run-log tests (tests/run_log.rs) and the replay's
//! (replay/tests/replay.rs, which includes this file by path).
#![allow(dead_code)]

use std::path::Path;

/// Writes an MCAP log as another recorder would: `channels` of (topic, schema name,
/// JSON schema), and messages (channel index, log time s, JSON).
pub fn write_raw_log(
    path: &Path,
    channels: &[(&str, &str, String)],
    msgs: &[(usize, f64, serde_json::Value)],
) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(path).unwrap(),
    ))
    .unwrap();
    let ids: Vec<u16> = channels
        .iter()
        .map(|(topic, name, schema)| {
            let sid = w.add_schema(name, "jsonschema", schema.as_bytes()).unwrap();
            w.add_channel(sid, topic, "json", &Default::default())
                .unwrap()
        })
        .collect();
    for (seq, (c, t_s, v)) in msgs.iter().enumerate() {
        let t = (t_s * 1e9).round() as u64;
        let header = mcap::records::MessageHeader {
            channel_id: ids[*c],
            sequence: seq as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &serde_json::to_vec(v).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
}

/// Three observed fixes (at 0, 1, 2 s) and their radar measurements, as JSON.
pub fn radar_log_messages() -> Vec<(usize, f64, serde_json::Value)> {
    use reentry_fit::messages::RadarMeasurement;
    use reentry_fit::track::Observation;
    let mut msgs = Vec::new();
    for i in 0..3 {
        let o = Observation {
            t_s: i as f64,
            lat_rad: 0.4,
            lon_rad: -2.4,
            alt_km: 100.0 - i as f64,
            sigma_h_km: None,
            sigma_v_km: None,
            line: i + 1,
            radar: None,
        };
        let fix = reentry_fit::runlog::observed_fix(&o);
        msgs.push((0, o.t_s, serde_json::to_value(fix).unwrap()));
        let m = RadarMeasurement {
            site_lat_deg: 25.0,
            site_lon_deg: -150.0,
            site_alt_km: 0.0,
            range_km: Some(900.0 + i as f64),
            az_deg: 45.0,
            el_deg: 5.0,
            range_rate_km_s: Some(0.1),
            sigma_range_km: Some(0.03),
            sigma_az_deg: Some(0.02),
            sigma_el_deg: Some(0.02),
            sigma_range_rate_km_s: None,
        };
        msgs.push((1, o.t_s, serde_json::to_value(m).unwrap()));
    }
    msgs
}

/// A log of the previous version at `path`: hand-typed schemas;
/// `velocity_enu_m_s` on the trajectory's fixes; residuals with `edited` as 0/1 and
/// only their track's axes; three fixes at 0, 1, 2 s.
pub fn previous_version_log(path: &Path) {
    let mut msgs = Vec::new();
    for (i, (_, t, mut fix)) in radar_log_messages()
        .into_iter()
        .filter(|(c, _, _)| *c == 0)
        .enumerate()
    {
        msgs.push((0, t, fix.clone()));
        fix.as_object_mut().unwrap().insert(
            "velocity_enu_m_s".into(),
            serde_json::json!([1.0, 2.0, 3.0]),
        );
        msgs.push((1, t, fix));
        msgs.push((
            2,
            t,
            serde_json::json!({"t_s": t, "north_km": 0.1, "east_km": 0.0, "up_km": 0.0,
                "north_norm": 1.0, "east_norm": 0.0, "up_norm": 0.0, "edited": (i == 1) as u8 as f64}),
        ));
    }
    let old_schema = |name: &str| format!(r#"{{"title": "{name}", "type": "object"}}"#);
    let channels = [
        (
            "/track/observed",
            "foxglove.LocationFix",
            old_schema("foxglove.LocationFix"),
        ),
        (
            "/fit/trajectory",
            "foxglove.LocationFix",
            old_schema("foxglove.LocationFix"),
        ),
        (
            "/fit/residuals",
            "reentry.Residual",
            old_schema("reentry.Residual"),
        ),
    ];
    write_raw_log(path, &channels, &msgs);
}
