//! Fit diagnostics: observed and fitted altitude and ground track, normalized
//! residuals with the switch times and their ±1 sigma bands, and the L/D and
//! ballistic-coefficient schedule with error bars.

use super::{Figure, Panel, Series, Style};
use crate::fit::FitResult;
use crate::model::state::idx;
use crate::track::Track;
use crate::trajectory::Trajectory;

/// File names of the diagnostics.
pub const NAMES: [&str; 4] = [
    "fit-altitude-vs-time",
    "fit-ground-track",
    "fit-residuals",
    "fit-schedule",
];

/// The four diagnostic figures of a fit of `track` whose fitted flight is `traj`.
pub fn figures(track: &Track, res: &FitResult, traj: &Trajectory) -> Vec<Figure> {
    let samples = traj.sample(1.0);
    let obs = &track.points;
    let p = &res.params;
    let switch_lines: Vec<f64> = p.switches_s.clone();
    let switch_bands: Vec<[f64; 2]> = p
        .switches_s
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let s = res.sigma_of(p.col_switch(k));
            [t - s, t + s]
        })
        .collect();
    let marked = |series: Vec<Series>, y_label: &str| Panel {
        y_label: y_label.into(),
        series,
        vlines: switch_lines.clone(),
        vbands: switch_bands.clone(),
        hlines: Vec::new(),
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
    let ground = Figure {
        name: NAMES[1].into(),
        title: "Observed and fitted ground track".into(),
        x_label: "longitude (deg)".into(),
        panels: vec![Panel {
            y_label: "latitude (deg)".into(),
            series: vec![
                Series::markers(
                    "observed",
                    obs.iter()
                        .map(|o| (o.lon_rad.to_degrees(), o.lat_rad.to_degrees()))
                        .collect(),
                    0,
                ),
                Series::line(
                    "fitted",
                    samples
                        .iter()
                        .map(|s| {
                            (
                                s.state[idx::LON].to_degrees(),
                                s.state[idx::LAT].to_degrees(),
                            )
                        })
                        .collect(),
                    1,
                ),
            ],
            ..Panel::default()
        }],
    };
    let axis = |a: usize, name: &str| {
        let mut panel = marked(
            vec![Series::markers(
                "",
                obs.iter()
                    .zip(&res.normalized)
                    .map(|(o, z)| (o.t_s, z[a]))
                    .collect(),
                a,
            )],
            &format!("{name} residual / sigma"),
        );
        panel.hlines = vec![0.0];
        panel
    };
    let residuals = Figure {
        name: NAMES[2].into(),
        title: "Normalized residuals (observed - fitted); switch times with ±1 sigma".into(),
        x_label: "time (s)".into(),
        panels: vec![axis(0, "north"), axis(1, "east"), axis(2, "up")],
    };
    let t_end = res.run.t_end();
    let ms = res.vehicle.mass_per_area_kg_m2;
    let mut ld_steps = Vec::new();
    let mut beta_steps = Vec::new();
    let (mut ld_mid, mut ld_bars, mut beta_mid, mut beta_bars) = (vec![], vec![], vec![], vec![]);
    for (j, &[cl, cd]) in p.aero.iter().enumerate() {
        let a = if j == 0 { p.t0_s } else { p.switches_s[j - 1] };
        let b = p.switches_s.get(j).copied().unwrap_or(t_end);
        let cols = [p.col_cl(j), p.col_cd(j)];
        let (ld, beta) = (cl / cd, ms / cd);
        let s_ld = res.sigma_of_function(&cols, &[1.0 / cd, -cl / (cd * cd)]);
        let s_beta = res.sigma_of_function(&cols, &[0.0, -ms / (cd * cd)]);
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
    let schedule = Figure {
        name: NAMES[3].into(),
        title: "Fitted schedule: L/D and ballistic coefficient per segment (±1 sigma)".into(),
        x_label: "time (s)".into(),
        panels: vec![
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
        ],
    };
    vec![altitude, ground, residuals, schedule]
}
