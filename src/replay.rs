//! Replay of an MCAP run log into a Rerun recording (issue 4): timeline
//! `flight_time` (s); a map (observed GeoPoints, fitted GeoLineStrings); a 3-D view
//! in a local east/north/up frame in metres at the first observed point (not
//! Earth-centred: the viewer's 32-bit floats would lose metres at 6e6 m); time
//! series of altitude, speed, flight-path angle, dynamic pressure and residuals; the
//! maneuvers as TextLog entries and marked points; and a blueprint laying it out.

use std::collections::BTreeMap;

use rerun::blueprint::{
    Blueprint, Horizontal, MapView, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
};
use rerun::{RecordingStream, TimeColumn};
use serde_json::Value;

use crate::io::mcap_track::Damage;

/// The timeline of every entity.
pub const TIMELINE: &str = "flight_time";

/// What was converted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayStats {
    /// Messages read, by topic.
    pub messages: BTreeMap<String, usize>,
    /// Where reading stopped, if the log is damaged.
    pub damage: Option<Damage>,
}

/// The layout: map and 3-D view side by side over the time series and the log.
pub fn blueprint() -> Blueprint {
    Blueprint::new(Vertical::new([
        Horizontal::new([
            MapView::new("Ground track").with_origin("/map").into(),
            Spatial3DView::new("Local east/north/up (m)")
                .with_origin("/world")
                .into(),
        ])
        .into(),
        Horizontal::new([
            TimeSeriesView::new("Flight")
                .with_origin("/plots/flight")
                .into(),
            TimeSeriesView::new("Residuals / sigma")
                .with_origin("/plots/residuals")
                .into(),
            TextLogView::new("Maneuvers and log")
                .with_origin("/log")
                .into(),
        ])
        .into(),
    ]))
    .with_auto_views(false)
}

fn parse(msgs: &[(u64, Vec<u8>)]) -> Vec<(f64, Value)> {
    msgs.iter()
        .filter_map(|(t, d)| {
            serde_json::from_slice(d)
                .ok()
                .map(|v| (*t as f64 * 1e-9, v))
        })
        .collect()
}

fn num(v: &Value, k: &str) -> f64 {
    v.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN)
}

/// Local east/north/up (m) of (lat, lon [deg], alt [m]) about an origin, on the
/// sphere of radius `re_m`.
pub struct Enu {
    origin: [f64; 3],
    rot: [[f64; 3]; 3],
    re_m: f64,
}

impl Enu {
    /// The frame at (lat0, lon0 [deg], alt0 [m]).
    pub fn new(lat0: f64, lon0: f64, alt0: f64, re_m: f64) -> Self {
        let (sp, cp) = lat0.to_radians().sin_cos();
        let (sl, cl) = lon0.to_radians().sin_cos();
        let mut e = Enu {
            origin: [0.0; 3],
            rot: [
                [-sl, cl, 0.0],
                [-sp * cl, -sp * sl, cp],
                [cp * cl, cp * sl, sp],
            ],
            re_m,
        };
        e.origin = e.ecef(lat0, lon0, alt0);
        e
    }

    fn ecef(&self, lat: f64, lon: f64, alt: f64) -> [f64; 3] {
        let r = self.re_m + alt;
        let (sp, cp) = lat.to_radians().sin_cos();
        let (sl, cl) = lon.to_radians().sin_cos();
        [r * cp * cl, r * cp * sl, r * sp]
    }

    /// East, north, up (m).
    pub fn of(&self, lat: f64, lon: f64, alt: f64) -> [f32; 3] {
        let p = self.ecef(lat, lon, alt);
        let d = [
            p[0] - self.origin[0],
            p[1] - self.origin[1],
            p[2] - self.origin[2],
        ];
        std::array::from_fn(|i| {
            (self.rot[i][0] * d[0] + self.rot[i][1] * d[1] + self.rot[i][2] * d[2]) as f32
        })
    }
}

fn scalar_series(
    rec: &RecordingStream,
    path: &str,
    points: &[(f64, f64)],
) -> Result<(), rerun::RecordingStreamError> {
    if points.is_empty() {
        return Ok(());
    }
    let times = TimeColumn::new_duration_secs(TIMELINE, points.iter().map(|p| p.0));
    rec.send_columns(
        path,
        [times],
        rerun::Scalars::new(points.iter().map(|p| p.1)).columns_of_unit_batches()?,
    )
}

/// Logs the readable part of `topics` (as `io::mcap_track::read_all` gives) into
/// `rec`. The state topic may be `/fit/state`, `/sim/state` or `/truth/state`.
pub fn replay(
    rec: &RecordingStream,
    topics: &BTreeMap<String, Vec<(u64, Vec<u8>)>>,
) -> Result<(), rerun::RecordingStreamError> {
    let get = |t: &str| topics.get(t).map(|m| parse(m)).unwrap_or_default();
    let observed = get(crate::runlog::OBSERVED);
    let (state_prefix, states) = ["/fit", "/sim", "/truth"]
        .iter()
        .map(|p| (*p, get(&format!("{p}/state"))))
        .find(|(_, s)| !s.is_empty())
        .unwrap_or(("/fit", Vec::new()));
    let residuals = get(crate::runlog::RESIDUALS);
    let maneuvers = get(crate::runlog::MANEUVERS);
    let logs = get(crate::runlog::LOG);
    let re_m = crate::model::constants::EARTH_RADIUS_KM * 1e3;
    let origin = observed
        .first()
        .map(|(_, v)| (num(v, "latitude"), num(v, "longitude"), num(v, "altitude")))
        .or_else(|| {
            states
                .first()
                .map(|(_, v)| (num(v, "lat_deg"), num(v, "lon_deg"), num(v, "alt_km") * 1e3))
        });
    let Some((lat0, lon0, alt0)) = origin else {
        return Ok(());
    };
    let enu = Enu::new(lat0, lon0, alt0, re_m);

    if !observed.is_empty() {
        let times = || TimeColumn::new_duration_secs(TIMELINE, observed.iter().map(|p| p.0));
        let latlon: Vec<(f64, f64)> = observed
            .iter()
            .map(|(_, v)| (num(v, "latitude"), num(v, "longitude")))
            .collect();
        let n = latlon.len();
        rec.send_columns(
            "map/observed",
            [times()],
            rerun::GeoPoints::from_lat_lon(latlon)
                .with_radii(vec![rerun::Radius::new_ui_points(2.0); n])
                .columns_of_unit_batches()?,
        )?;
        let xyz: Vec<[f32; 3]> = observed
            .iter()
            .map(|(_, v)| enu.of(num(v, "latitude"), num(v, "longitude"), num(v, "altitude")))
            .collect();
        rec.send_columns(
            "world/observed",
            [times()],
            rerun::Points3D::new(xyz).columns_of_unit_batches()?,
        )?;
    }
    if !states.is_empty() {
        let latlon: Vec<(f64, f64)> = states
            .iter()
            .map(|(_, v)| (num(v, "lat_deg"), num(v, "lon_deg")))
            .collect();
        let xyz: Vec<[f32; 3]> = states
            .iter()
            .map(|(_, v)| enu.of(num(v, "lat_deg"), num(v, "lon_deg"), num(v, "alt_km") * 1e3))
            .collect();
        let name = &state_prefix[1..];
        rec.log_static(
            format!("map/{name}"),
            &rerun::GeoLineStrings::from_lat_lon([latlon]).with_colors([0xFF8800FF]),
        )?;
        rec.log_static(
            format!("world/{name}"),
            &rerun::LineStrips3D::new([xyz]).with_colors([0xFF8800FF]),
        )?;
        let series = |k: &str, f: f64| -> Vec<(f64, f64)> {
            states.iter().map(|(t, v)| (*t, num(v, k) * f)).collect()
        };
        scalar_series(rec, "plots/flight/altitude_km", &series("alt_km", 1.0))?;
        scalar_series(rec, "plots/flight/speed_km_s", &series("v_km_s", 1.0))?;
        scalar_series(
            rec,
            "plots/flight/flight_path_angle_deg",
            &series("gamma_rad", 180.0 / std::f64::consts::PI),
        )?;
        scalar_series(
            rec,
            "plots/flight/dynamic_pressure_kpa",
            &series("q_pa", 1e-3),
        )?;
    }
    // North/east/up for a position track; range/az/el (and range rate) for radar.
    for axis in ["north", "east", "up", "range", "az", "el", "range_rate"] {
        let key = format!("{axis}_norm");
        if !residuals.iter().any(|(_, v)| v.get(&key).is_some()) {
            continue;
        }
        let pts: Vec<(f64, f64)> = residuals.iter().map(|(t, v)| (*t, num(v, &key))).collect();
        scalar_series(rec, &format!("plots/residuals/{axis}"), &pts)?;
    }
    for (t, m) in &maneuvers {
        rec.set_duration_secs(TIMELINE, *t);
        let text = format!(
            "maneuver at t = {:.3} ± {:.3} s, h = {:.2} km: L/D {:.4} -> {:.4}",
            num(m, "t_s"),
            num(m, "sigma_s"),
            num(m, "alt_km"),
            num(m, "lift_to_drag_before"),
            num(m, "lift_to_drag_after")
        );
        rec.log(
            "log/maneuvers",
            &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::WARN),
        )?;
        // Mark it on the fitted path: the state nearest in time.
        if let Some((_, v)) = states
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        {
            let (lat, lon, alt) = (num(v, "lat_deg"), num(v, "lon_deg"), num(v, "alt_km") * 1e3);
            rec.log(
                "map/maneuvers",
                &rerun::GeoPoints::from_lat_lon([(lat, lon)])
                    .with_radii([rerun::Radius::new_ui_points(8.0)])
                    .with_colors([0xFF0000FF]),
            )?;
            rec.log(
                "world/maneuvers",
                &rerun::Points3D::new([enu.of(lat, lon, alt)])
                    .with_radii([rerun::Radius::new_ui_points(8.0)])
                    .with_colors([0xFF0000FF]),
            )?;
        }
    }
    // The predicted impact: its point and 95 % ellipses on the map, and a log line.
    for (t, imp) in &get(crate::runlog::IMPACT) {
        rec.set_duration_secs(TIMELINE, *t);
        let (lat, lon) = (num(imp, "lat_deg"), num(imp, "lon_deg"));
        rec.log(
            "map/impact/nominal",
            &rerun::GeoPoints::from_lat_lon([(lat, lon)])
                .with_radii([rerun::Radius::new_ui_points(8.0)])
                .with_colors([0x00AAFFFF]),
        )?;
        for (key, color) in [
            ("ellipse_95_linearized_outline", 0x00AAFFFF_u32),
            ("ellipse_95_monte_carlo_outline", 0xAA00FFFF_u32),
        ] {
            let ring: Vec<(f64, f64)> = imp
                .get(key)
                .and_then(|v| v.as_array())
                .map(|a| {
                    a.iter()
                        .filter_map(|p| Some((p.get(0)?.as_f64()?, p.get(1)?.as_f64()?)))
                        .collect()
                })
                .unwrap_or_default();
            if ring.len() > 2 {
                let mut closed = ring.clone();
                closed.push(ring[0]);
                rec.log(
                    format!("map/impact/{}", key.trim_end_matches("_outline")),
                    &rerun::GeoLineStrings::from_lat_lon([closed]).with_colors([color]),
                )?;
            }
        }
        let lin = imp.get("linearized");
        let text = format!(
            "predicted impact (no further maneuver): t = {:.2} s, lat {:.5}, lon {:.5} deg; 95 % ellipse {:.3} x {:.3} km",
            num(imp, "t_s"),
            lat,
            lon,
            lin.and_then(|l| l.get("ellipse_95")).map_or(f64::NAN, |e| num(e, "semi_major_km")),
            lin.and_then(|l| l.get("ellipse_95")).map_or(f64::NAN, |e| num(e, "semi_minor_km")),
        );
        rec.log(
            "log/impact",
            &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::INFO),
        )?;
    }
    for (t, l) in &logs {
        rec.set_duration_secs(TIMELINE, *t);
        let level = match l.get("level").and_then(|x| x.as_u64()) {
            Some(3) => rerun::TextLogLevel::WARN,
            Some(4) | Some(5) => rerun::TextLogLevel::ERROR,
            _ => rerun::TextLogLevel::INFO,
        };
        let msg = l.get("message").and_then(|x| x.as_str()).unwrap_or("");
        rec.log("log/run", &rerun::TextLog::new(msg).with_level(level))?;
    }
    Ok(())
}
