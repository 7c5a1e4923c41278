//! The five figures of the first-order Vinh relations, one curve per L/D, against
//! speed.

use super::{Figure, Panel, Series};
use crate::model::vinh::VinhPoint;

/// File names.
pub const NAMES: [&str; 5] = [
    "vinh-altitude-vs-velocity",
    "vinh-flight-path-angle-vs-velocity",
    "vinh-range-vs-velocity",
    "vinh-time-vs-velocity",
    "vinh-deceleration-vs-velocity",
];

/// The five figures of `table` (points of several L/D, as `VinhParams::table` gives).
pub fn figures(table: &[VinhPoint]) -> Vec<Figure> {
    let mut ratios: Vec<f64> = Vec::new();
    for p in table {
        if !ratios.contains(&p.lift_to_drag) {
            ratios.push(p.lift_to_drag);
        }
    }
    let fig = |name: &str, title: &str, y_label: &str, f: fn(&VinhPoint) -> f64| Figure {
        name: name.into(),
        title: title.into(),
        x_label: "velocity (km/s)".into(),
        panels: vec![Panel {
            y_label: y_label.into(),
            series: ratios
                .iter()
                .enumerate()
                .map(|(i, &e)| {
                    Series::line(
                        &format!("L/D = {e}"),
                        table
                            .iter()
                            .filter(|p| p.lift_to_drag == e)
                            .map(|p| (p.v_km_s, f(p)))
                            .collect(),
                        i,
                    )
                })
                .collect(),
            ..Panel::default()
        }],
    };
    vec![
        fig(
            NAMES[0],
            "Equilibrium glide: altitude vs velocity (Vinh, first order)",
            "altitude (km)",
            |p| p.alt_km,
        ),
        fig(
            NAMES[1],
            "Equilibrium glide: flight-path angle vs velocity",
            "flight-path angle (deg)",
            |p| p.gamma_deg,
        ),
        fig(
            NAMES[2],
            "Equilibrium glide: range to go vs velocity",
            "range to go (km)",
            |p| p.range_km,
        ),
        fig(
            NAMES[3],
            "Equilibrium glide: time to go vs velocity",
            "time to go (s)",
            |p| p.time_s,
        ),
        fig(
            NAMES[4],
            "Equilibrium glide: deceleration vs velocity",
            "deceleration (g0)",
            |p| p.decel_g,
        ),
    ]
}
