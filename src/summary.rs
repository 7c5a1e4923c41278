//! What a flight amounted to: duration, range, and peak loads with when and where.

use crate::model::{state::idx, Derived};
use crate::trajectory::{EndReason, Trajectory};

/// A maximum of a derived quantity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// The maximum value.
    pub value: f64,
    /// When (s).
    pub t_s: f64,
    /// Altitude there (km).
    pub alt_km: f64,
}

/// Summary of one flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightSummary {
    /// End time minus start time (s).
    pub flight_time_s: f64,
    /// How it ended.
    pub end: EndReason,
    /// Along-track distance flown, s(end) − s(start) (km).
    pub range_km: f64,
    /// Great-circle distance from the start point to the end point (km).
    pub ground_range_km: f64,
    /// Peak dynamic pressure (Pa).
    pub peak_q_pa: Peak,
    /// Peak load factor (g).
    pub peak_load_g: Peak,
    /// Peak Sutton–Graves heating rate (W/m²).
    pub peak_heat_w_m2: Peak,
}

/// Great-circle distance (km) between two (lat, lon) points (rad) on a sphere of
/// radius `r_km` (haversine form, well conditioned at short range).
pub fn great_circle_km(r_km: f64, lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let s = ((lat2 - lat1) / 2.0).sin().powi(2)
        + lat1.cos() * lat2.cos() * ((lon2 - lon1) / 2.0).sin().powi(2);
    2.0 * r_km * s.sqrt().min(1.0).asin()
}

/// Summarizes `traj`. Peaks are found on the `step_s` grid and refined on the dense
/// output by golden-section search inside each schedule segment (a load factor can
/// peak at a switch, where CL and CD jump).
pub fn summarize(traj: &Trajectory, step_s: f64) -> FlightSummary {
    let times = traj.output_times(step_s);
    let (y0, y1) = (
        traj.state_at(traj.t_start_s()),
        traj.state_at(traj.t_end_s()),
    );
    let quantity = |f: fn(&Derived) -> f64| {
        let value = |t: f64, seg: usize| {
            let aero = &traj.schedule.segments[seg];
            f(&Derived::at(
                &traj.earth,
                &traj.vehicle,
                aero,
                &traj.state_at(t),
            ))
        };
        let seg_of = |t: f64| traj.schedule.segment_index(t);
        let (mut best_t, mut best_v, mut best_i) = (times[0], f64::NEG_INFINITY, 0);
        for (i, &t) in times.iter().enumerate() {
            let v = value(t, seg_of(t));
            if v > best_v {
                (best_t, best_v, best_i) = (t, v, i);
            }
        }
        // Refine on each piece of [t_{i-1}, t_{i+1}] between switch times.
        let lo = times[best_i.saturating_sub(1)];
        let hi = times[(best_i + 1).min(times.len() - 1)];
        let mut cuts = vec![lo];
        cuts.extend(
            traj.schedule
                .switch_times_s
                .iter()
                .copied()
                .filter(|&s| s > lo && s < hi),
        );
        cuts.push(hi);
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let seg = seg_of(a);
            let (t, v) = golden_max(|t| value(t, seg), a, b);
            if v > best_v {
                (best_t, best_v) = (t, v);
            }
        }
        Peak {
            value: best_v,
            t_s: best_t,
            alt_km: traj.state_at(best_t)[idx::H],
        }
    };
    FlightSummary {
        flight_time_s: traj.t_end_s() - traj.t_start_s(),
        end: traj.end,
        range_km: y1[idx::S] - y0[idx::S],
        ground_range_km: great_circle_km(
            traj.earth.radius_km,
            y0[idx::LAT],
            y0[idx::LON],
            y1[idx::LAT],
            y1[idx::LON],
        ),
        peak_q_pa: quantity(|d| d.q_pa),
        peak_load_g: quantity(|d| d.load_g),
        peak_heat_w_m2: quantity(|d| d.heat_w_m2),
    }
}

/// Maximum of `f` on `[a, b]` by golden-section search (to 1e-7 of the interval),
/// also checking both ends.
fn golden_max<F: Fn(f64) -> f64>(f: F, mut a: f64, mut b: f64) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_8;
    let (a0, b0) = (a, b);
    let tol = 1e-7 * (b - a).abs().max(1e-9);
    let mut c = b - R * (b - a);
    let mut d = a + R * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while (b - a).abs() > tol {
        if fc > fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - R * (b - a);
            fc = f(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + R * (b - a);
            fd = f(d);
        }
    }
    let mid = 0.5 * (a + b);
    [(mid, f(mid)), (a0, f(a0)), (b0, f(b0))].into_iter().fold(
        (mid, f64::NEG_INFINITY),
        |best, p| if p.1 > best.1 { p } else { best },
    )
}
