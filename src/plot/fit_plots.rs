//! Fit diagnostics: observed and fitted altitude and ground track, normalized
//! residuals with the switch times and their 95 % intervals as bands (the profile
//! likelihood's, `fit::profile`), and the L/D and
//! ballistic-coefficient schedule with error bars.

use super::{Figure, Panel, Series, Style};
use crate::fit::impact::{ImpactPrediction, ImpactSpread};
use crate::fit::FitResult;
use crate::model::state::idx;
use crate::track::Track;
use crate::trajectory::Trajectory;

/// File names of the diagnostics (`fit-atmosphere` only with the density
/// correction, `fit-aerodynamics` only with the Mach correction, `fit-impact` only
/// with an impact prediction).
pub const NAMES: [&str; 7] = [
    "fit-altitude-vs-time",
    "fit-ground-track",
    "fit-residuals",
    "fit-schedule",
    "fit-impact",
    "fit-atmosphere",
    "fit-aerodynamics",
];

/// The legend's entry of the maneuvers' lines and bands.
pub const MANEUVER_LABEL: &str = "maneuver (numbered), its 95 % interval";

/// "39.4953 N, 67.6506 W": a latitude and a longitude (deg) with their hemispheres.
pub fn lat_lon_text(lat_deg: f64, lon_deg: f64) -> String {
    format!(
        "{:.4} {}, {:.4} {}",
        lat_deg.abs(),
        if lat_deg < 0.0 { "S" } else { "N" },
        lon_deg.abs(),
        if lon_deg < 0.0 { "W" } else { "E" }
    )
}

/// The diagnostic figures of a fit of `track` whose fitted flight is `traj`: four,
/// and a fifth, the impact ellipses in local north/east km, with a prediction.
pub fn figures(
    track: &Track,
    res: &FitResult,
    traj: &Trajectory,
    impact: Option<&ImpactPrediction>,
) -> Vec<Figure> {
    let samples = traj.sample(1.0);
    let obs = &track.points;
    let p = &res.params;
    let switch_lines: Vec<f64> = p.switches_s().to_vec();
    // Each switch's 95 % interval: the profile likelihood's (asymmetric, possibly
    // reaching a neighbour or the track's end), else the curvature's ±1.96 sigma.
    let switch_bands: Vec<[f64; 2]> = p
        .switches_s()
        .iter()
        .enumerate()
        .map(
            |(k, &t)| match res.switch_profiles.get(k).copied().flatten() {
                Some(q) => q.interval_95_s,
                None => {
                    let s = 1.96 * res.sigma_of(p.col_switch(k));
                    [t - s, t + s]
                }
            },
        )
        .collect();
    let marked = |series: Vec<Series>, y_label: &str| Panel {
        y_label: y_label.into(),
        series,
        vlines: switch_lines.clone(),
        vlines_label: MANEUVER_LABEL.into(),
        vbands: switch_bands.clone(),
        ..Panel::default()
    };
    let altitude = Figure {
        name: NAMES[0].into(),
        title: "Observed and fitted altitude".into(),
        x_label: "time (s)".into(),
        panels: vec![marked(
            vec![
                Series::markers(
                    "observed",
                    obs.iter().map(|o| (o.t_s, o.alt_km)).collect(),
                    0,
                ),
                Series::line(
                    "fitted",
                    samples.iter().map(|s| (s.t_s, s.state[idx::H])).collect(),
                    1,
                ),
            ],
            "altitude (km)",
        )],
    };
    let ground = ground_figure(track, res, &samples);
    let is_edited = res.residuals.edited_mask();
    let axis = |a: usize, name: &str| {
        let pick = |edited: bool| -> Vec<(f64, f64)> {
            obs.iter()
                .zip(&res.residuals.normalized)
                .zip(&is_edited)
                .filter(|(_, &e)| e == edited)
                .map(|((o, z), _)| (o.t_s, z[a]))
                .collect()
        };
        let mut series = vec![Series::markers(
            if res.residuals.edited.is_empty() {
                ""
            } else {
                "kept"
            },
            pick(false),
            a,
        )];
        if !res.residuals.edited.is_empty() {
            series.push(Series::markers("edited out", pick(true), 3));
        }
        let mut panel = marked(series, &format!("{name} / sigma"));
        panel.hlines = vec![0.0];
        panel
    };
    let axes = if track.is_radar() {
        ["range", "azimuth", "elevation"]
    } else {
        ["north", "east", "up"]
    };
    let residuals = Figure {
        name: NAMES[2].into(),
        title: "Normalized residuals (observed - fitted) and the maneuvers".into(),
        x_label: "time (s)".into(),
        panels: {
            let mut p = vec![axis(0, axes[0]), axis(1, axes[1]), axis(2, axes[2])];
            if track.has_range_rate() {
                p.push(axis(3, "range rate"));
            }
            p
        },
    };
    let schedule = schedule_figure(res, &marked);
    let mut out = vec![altitude, ground, residuals, schedule];
    out.extend(atmosphere_figure(res));
    out.extend(aerodynamics_figure(res));
    if let Some(imp) = impact {
        if let Some(panel) = out[1].panels.first_mut() {
            panel.series.push(Series::marks(
                "predicted impact",
                vec![(imp.lon_deg, imp.lat_deg)],
                Vec::new(),
                3,
            ));
        }
        out.push(impact_figure(imp));
    }
    out
}

/// The ground track: observed and fitted, its start and end, and where each
/// maneuver happened (numbered as in the other figures); longitude drawn at its
/// true scale against latitude (cos of the mean latitude).
fn ground_figure(track: &Track, res: &FitResult, samples: &[crate::trajectory::Sample]) -> Figure {
    let obs = &track.points;
    let deg = |lat: f64, lon: f64| (lon.to_degrees(), lat.to_degrees());
    let fitted: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| deg(s.state[idx::LAT], s.state[idx::LON]))
        .collect();
    let at = |t: f64| -> (f64, f64) {
        let mut x = [0.0; crate::model::state::CORE_DIM];
        let mut hint = 0;
        res.run.eval_state(t, &mut hint, &mut x);
        deg(x[idx::LAT], x[idx::LON])
    };
    let mut series = vec![
        Series::markers(
            "observed",
            obs.iter().map(|o| deg(o.lat_rad, o.lon_rad)).collect(),
            0,
        ),
        Series::line("fitted", fitted, 1),
    ];
    if let (Some(first), Some(last)) = (obs.first(), obs.last()) {
        let start = "start".to_string();
        let end = "end".to_string();
        series.push(Series::marks(
            "start",
            vec![deg(first.lat_rad, first.lon_rad)],
            vec![start],
            2,
        ));
        series.push(Series::marks(
            "end of the track",
            vec![deg(last.lat_rad, last.lon_rad)],
            vec![end],
            5,
        ));
    }
    let switches = res.params.switches_s();
    if !switches.is_empty() {
        series.push(Series::marks(
            "maneuvers, numbered in time",
            switches.iter().map(|&t| at(t)).collect(),
            (1..=switches.len()).map(|k| k.to_string()).collect(),
            4,
        ));
    }
    let mean_lat = obs.iter().map(|o| o.lat_rad).sum::<f64>() / obs.len().max(1) as f64;
    Figure {
        name: NAMES[1].into(),
        title: "Observed and fitted ground track".into(),
        x_label: "longitude (deg)".into(),
        panels: vec![Panel {
            y_label: "latitude (deg)".into(),
            series,
            aspect: Some(mean_lat.cos().max(0.05)),
            ..Panel::default()
        }],
    }
}

/// The fitted schedule: L/D and the ballistic coefficient per segment as steps with
/// ±1-sigma error bars, in panels `marked` with the switch times and their bands.
fn schedule_figure(res: &FitResult, marked: &dyn Fn(Vec<Series>, &str) -> Panel) -> Figure {
    let p = &res.params;
    let t_end = res.run.t_end();
    let ms = res.propagator.vehicle.mass_per_area_kg_m2;
    let mut ld_steps = Vec::new();
    let mut beta_steps = Vec::new();
    let (mut ld_mid, mut ld_bars, mut beta_mid, mut beta_bars) = (vec![], vec![], vec![], vec![]);
    for j in 0..p.n_segments() {
        let (cl, cd) = (p.aero(j).cl, p.aero(j).cd);
        let (a, b) = p.segment_span_s(j, t_end);
        let (ld, beta) = (cl / cd, ms / cd);
        let sig = res.segment_sigmas(j);
        let (s_ld, s_beta) = (sig.lift_to_drag, sig.ballistic_coefficient_kg_m2);
        ld_steps.extend([(a, ld), (b, ld)]);
        beta_steps.extend([(a, beta), (b, beta)]);
        let mid = 0.5 * (a + b);
        ld_mid.push((mid, ld));
        ld_bars.push((ld - s_ld, ld + s_ld));
        beta_mid.push((mid, beta));
        beta_bars.push((beta - s_beta, beta + s_beta));
    }
    let bars = |points: Vec<(f64, f64)>, b: Vec<(f64, f64)>| Series {
        label: "±1 sigma".into(),
        points,
        style: Style::ErrorBars(b),
        color: 1,
    };
    let mut panels = vec![
        marked(
            vec![Series::line("L/D", ld_steps, 0), bars(ld_mid, ld_bars)],
            "L/D",
        ),
        marked(
            vec![
                Series::line("beta", beta_steps, 2),
                bars(beta_mid, beta_bars),
            ],
            "ballistic coefficient (kg/m2)",
        ),
    ];
    let title = if p.lateral {
        panels.push(bank_panel(res, marked));
        "Fitted schedule: L/D, ballistic coefficient (±1 sigma) and bank (95 %) per segment"
    } else {
        "Fitted schedule: L/D and ballistic coefficient per segment (±1 sigma)"
    };
    Figure {
        name: NAMES[3].into(),
        title: title.into(),
        x_label: "time (s)".into(),
        panels,
    }
}

/// The fitted bank (deg) against time, a step per segment (or the rolls flown
/// between them) with its 95 % interval (±1.96 sigma) as error bars: the schedule
/// figure's third panel when the bank is fitted.
fn bank_panel(res: &FitResult, marked: &dyn Fn(Vec<Series>, &str) -> Panel) -> Panel {
    let p = &res.params;
    let t_end = res.run.t_end();
    let steps = p
        .bank_corners(t_end)
        .into_iter()
        .map(|(t, b)| (t, b.to_degrees()))
        .collect();
    let (mut mid, mut bars) = (vec![], vec![]);
    for j in 0..p.n_segments() {
        let (a, b) = p.segment_span_s(j, t_end);
        let bank = p.aero(j).bank_rad.to_degrees();
        let s95 = 1.96 * res.segment_sigmas(j).bank_deg;
        mid.push((0.5 * (a + b), bank));
        bars.push((bank - s95, bank + s95));
    }
    marked(
        vec![
            Series::line("bank", steps, 3),
            Series {
                label: "95 %".into(),
                points: mid,
                style: Style::ErrorBars(bars),
                color: 1,
            },
        ],
        "bank (deg, positive right)",
    )
}

/// The fitted density factor rho/rho_model against altitude over the flown
/// altitudes, with its 1-sigma band (error bars) and the prior's 1-sigma band
/// (`fit::air`); None without the density correction.
fn atmosphere_figure(res: &FitResult) -> Option<Figure> {
    let rep = crate::fit::air::AtmosphereReport::of(res);
    if rep.profile.is_empty() {
        return None;
    }
    let pr = &rep.profile;
    let line = |f: fn(&crate::fit::air::AirFactor) -> f64| -> Vec<(f64, f64)> {
        pr.iter().map(|a| (a.alt_km, f(a))).collect()
    };
    Some(Figure {
        name: NAMES[5].into(),
        title: format!("Fitted air: rho / rho_model ({})", rep.base_model),
        x_label: "air altitude (km)".into(),
        panels: vec![Panel {
            y_label: "rho / rho_model".into(),
            series: vec![
                Series::line("fitted", line(|a| a.factor), 0),
                Series {
                    label: "±1 sigma".into(),
                    points: line(|a| a.factor),
                    style: Style::ErrorBars(
                        pr.iter()
                            .map(|a| match a.band_1sigma {
                                [lo, hi] if lo.is_finite() && hi.is_finite() => (lo, hi),
                                // Unbounded (a driver the data do not determine).
                                _ => (a.factor, a.factor),
                            })
                            .collect(),
                    ),
                    color: 0,
                },
                Series::line("prior ±1 sigma", line(|a| (-a.prior_sigma_ln).exp()), 3),
                Series::line("", line(|a| a.prior_sigma_ln.exp()), 3),
            ],
            hlines: vec![1.0],
            ..Panel::default()
        }],
    })
}

/// The Mach correction's fitted factors of L/D and of CD against Mach over the
/// flown Mach numbers, with their 1-sigma bands (error bars) and the prior's
/// (`fit::aero`); None without the correction.
fn aerodynamics_figure(res: &FitResult) -> Option<Figure> {
    use crate::fit::aero::{AerodynamicsReport, MachFactor};
    let rep = AerodynamicsReport::of(res);
    if rep.profile.is_empty() {
        return None;
    }
    let pr = &rep.profile;
    let panel = |label: &str, value: fn(&MachFactor) -> f64, sigma: fn(&MachFactor) -> f64| {
        let line = |f: &dyn Fn(&MachFactor) -> f64| -> Vec<(f64, f64)> {
            pr.iter().map(|m| (m.mach, f(m))).collect()
        };
        let band = pr
            .iter()
            .map(|m| {
                let (v, s) = (value(m).ln(), sigma(m));
                if s.is_finite() {
                    ((v - s).exp(), (v + s).exp())
                } else {
                    (value(m), value(m))
                }
            })
            .collect();
        Panel {
            y_label: label.into(),
            series: vec![
                Series::line("fitted", line(&|m| value(m)), 0),
                Series {
                    label: "±1 sigma".into(),
                    points: line(&|m| value(m)),
                    style: Style::ErrorBars(band),
                    color: 0,
                },
                Series::line("prior ±1 sigma", line(&|m| (-m.prior_sigma_ln).exp()), 3),
                Series::line("", line(&|m| m.prior_sigma_ln.exp()), 3),
            ],
            hlines: vec![1.0],
            vlines: rep.anchor_mach.into_iter().collect(),
            ..Panel::default()
        }
    };
    Some(Figure {
        name: NAMES[6].into(),
        title: format!(
            "Fitted aerodynamics against Mach (factors 1 at Mach {:.1})",
            rep.anchor_mach.unwrap_or(f64::NAN)
        ),
        x_label: "Mach number".into(),
        panels: vec![
            panel(
                "L/D / (L/D)_segment",
                |m| m.lift_to_drag_factor,
                |m| m.sigma_ln_lift_to_drag,
            ),
            panel("CD / CD_segment", |m| m.cd_factor, |m| m.sigma_ln_cd),
        ],
    })
}

/// The 95 % impact ellipses (linearized and Monte-Carlo) in local east/north km
/// around the nominal impact point.
fn impact_figure(imp: &ImpactPrediction) -> Figure {
    // (east, north) around the spread's mean, closed.
    let ring = |s: &ImpactSpread| -> Vec<(f64, f64)> {
        let mut pts: Vec<(f64, f64)> = s
            .ellipse_95
            .outline_km(72)
            .into_iter()
            .map(|(n, e)| (s.mean_east_km + e, s.mean_north_km + n))
            .collect();
        if let Some(&first) = pts.first() {
            pts.push(first);
        }
        pts
    };
    let mut series = vec![
        Series::line("95 % ellipse, linearized", ring(&imp.linearized), 0),
        Series::marks("nominal impact", vec![(0.0, 0.0)], Vec::new(), 3),
    ];
    if let Some(mc) = &imp.monte_carlo {
        series.push(Series::line("95 % ellipse, Monte-Carlo", ring(mc), 1));
        series.push(Series::marks(
            "Monte-Carlo mean",
            vec![(mc.mean_east_km, mc.mean_north_km)],
            Vec::new(),
            2,
        ));
    }
    Figure {
        name: NAMES[4].into(),
        title: format!(
            "Impact at t = {:.1} s, {} (no further maneuver): 95 % ellipses",
            imp.t_s,
            lat_lon_text(imp.lat_deg, imp.lon_deg)
        ),
        x_label: "east of the nominal impact (km)".into(),
        panels: vec![Panel {
            y_label: "north (km)".into(),
            series,
            aspect: Some(1.0),
            ..Panel::default()
        }],
    }
}
