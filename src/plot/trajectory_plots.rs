//! The twelve plots of the thesis's menu, from trajectory CSV tables, optionally
//! comparing several (the thesis's non-maneuvering vs maneuvering comparison).

use super::{Figure, Panel, Series};
use crate::io::trajectory_csv::TrajectoryTable;

/// File names of the twelve plots, in menu order.
pub const NAMES: [&str; 12] = [
    "velocity-vs-time",
    "altitude-vs-time",
    "flight-path-angle-vs-time",
    "altitude-and-flight-path-angle-vs-time",
    "velocity-vs-flight-path-angle",
    "altitude-vs-ground-distance",
    "altitude-vs-velocity",
    "ground-distance-vs-time",
    "latitude-vs-longitude",
    "north-distance-vs-time",
    "east-distance-vs-time",
    "dynamic-pressure-vs-time",
];

struct Col {
    key: &'static str,
    label: &'static str,
    scale: f64,
}

const T: Col = Col {
    key: "t_s",
    label: "time (s)",
    scale: 1.0,
};
const V: Col = Col {
    key: "v_km_s",
    label: "velocity (km/s)",
    scale: 1.0,
};
const GAMMA: Col = Col {
    key: "gamma_rad",
    label: "flight-path angle (deg)",
    scale: 180.0 / std::f64::consts::PI,
};
const H: Col = Col {
    key: "alt_km",
    label: "altitude (km)",
    scale: 1.0,
};
const S: Col = Col {
    key: "s_km",
    label: "ground distance (km)",
    scale: 1.0,
};
const N: Col = Col {
    key: "n_km",
    label: "north distance (km)",
    scale: 1.0,
};
const E: Col = Col {
    key: "e_km",
    label: "east distance (km)",
    scale: 1.0,
};
const LAT: Col = Col {
    key: "lat_deg",
    label: "latitude (deg)",
    scale: 1.0,
};
const LON: Col = Col {
    key: "lon_deg",
    label: "longitude (deg)",
    scale: 1.0,
};
const Q: Col = Col {
    key: "q_pa",
    label: "dynamic pressure (Pa)",
    scale: 1.0,
};

fn series(t: &TrajectoryTable, x: &Col, y: &Col, label: &str, color: usize) -> Series {
    let xs = t.column(x.key).unwrap_or_default();
    let ys = t.column(y.key).unwrap_or_default();
    Series::line(
        label,
        xs.iter()
            .zip(&ys)
            .map(|(a, b)| (a * x.scale, b * y.scale))
            .collect(),
        color,
    )
}

fn label_of(t: &TrajectoryTable) -> String {
    t.source
        .file_stem()
        .map_or("trajectory".into(), |s| s.to_string_lossy().into_owned())
}

/// The twelve figures for `tables` (one line each, labelled by file name).
pub fn figures(tables: &[TrajectoryTable]) -> Vec<Figure> {
    let labels: Vec<String> = tables.iter().map(label_of).collect();
    let panel = |x: &Col, y: &Col| Panel {
        y_label: y.label.into(),
        series: tables
            .iter()
            .zip(&labels)
            .enumerate()
            .map(|(i, (t, l))| series(t, x, y, l, i))
            .collect(),
        ..Panel::default()
    };
    let fig = |name: &str, title: &str, x: &Col, panels: Vec<Panel>| Figure {
        name: name.into(),
        title: title.into(),
        x_label: x.label.into(),
        panels,
    };
    vec![
        fig(NAMES[0], "Velocity vs time", &T, vec![panel(&T, &V)]),
        fig(NAMES[1], "Altitude vs time", &T, vec![panel(&T, &H)]),
        fig(
            NAMES[2],
            "Flight-path angle vs time",
            &T,
            vec![panel(&T, &GAMMA)],
        ),
        fig(
            NAMES[3],
            "Altitude and flight-path angle vs time",
            &T,
            vec![panel(&T, &H), panel(&T, &GAMMA)],
        ),
        fig(
            NAMES[4],
            "Velocity vs flight-path angle",
            &GAMMA,
            vec![panel(&GAMMA, &V)],
        ),
        fig(
            NAMES[5],
            "Altitude vs ground distance",
            &S,
            vec![panel(&S, &H)],
        ),
        fig(NAMES[6], "Altitude vs velocity", &V, vec![panel(&V, &H)]),
        fig(NAMES[7], "Ground distance vs time", &T, vec![panel(&T, &S)]),
        fig(
            NAMES[8],
            "Latitude vs longitude",
            &LON,
            vec![panel(&LON, &LAT)],
        ),
        fig(NAMES[9], "North distance vs time", &T, vec![panel(&T, &N)]),
        fig(NAMES[10], "East distance vs time", &T, vec![panel(&T, &E)]),
        fig(
            NAMES[11],
            "Dynamic pressure vs time",
            &T,
            vec![panel(&T, &Q)],
        ),
    ]
}
