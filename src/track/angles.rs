//! Angles-only tracks (optical sensors, cameras: azimuth and elevation without range):
//! the positions they imply, for the first guess, the air's span and the plots.
//!
//! One site's line of sight leaves the distance along it free, so a position needs two
//! sites: each angles-only observation is paired with the observation of another site
//! nearest it in time (within [`PAIR_WINDOW_S`] and at least [`MIN_PARALLAX_DEG`]
//! apart in direction), and its position is the point of its own line of sight
//! nearest the other's (the closest approach of two lines; at one instant exact up
//! to the noise, a tenth of a second apart off by the vehicle's motion, ~0.7 km, a
//! first guess only). Observations without a partner take the position of the
//! nearest triangulated ones, interpolated in time. The fit itself uses the angles:
//! an angles-only observation's `range_km` is NaN (its marker: the readers set it,
//! and the log writes null), its range row has no weight (sigma infinite) and a zero
//! residual.

use crate::geodesy;
use crate::track::types::Observation;

/// Most time between two observations paired for a position (s).
pub const PAIR_WINDOW_S: f64 = 2.0;

/// Least angle between two lines of sight paired for a position (deg): below it the
/// crossing point is ill-determined along the lines.
pub const MIN_PARALLAX_DEG: f64 = 2.0;

/// Parallax (deg) above which the nearest partner in time is taken.
pub const GOOD_PARALLAX_DEG: f64 = 10.0;

/// Least number of triangulated positions an angles-only track needs.
pub const MIN_TRIANGULATED: usize = 5;

/// True for an angles-only observation (no range measured: `range_km` NaN, set by
/// the readers; a range given with an unbounded sigma is not one).
pub fn is_angles_only(o: &Observation) -> bool {
    o.radar.is_some_and(|r| r.range_km.is_nan())
}

/// Unit vector of the line of sight of an observation, and its site's ECEF point.
fn line_of_sight(o: &Observation) -> ([f64; 3], [f64; 3]) {
    let r = o.radar.expect("a radar observation");
    let s = geodesy::radar_to_ecef_km(&r.site, 0.0, r.az_rad, r.el_rad);
    let p = geodesy::radar_to_ecef_km(&r.site, 1.0, r.az_rad, r.el_rad);
    (s, [p[0] - s[0], p[1] - s[1], p[2] - s[2]])
}

/// The model position's miss from an angles-only observation's line of sight
/// (km; north, east, up at the point, observed − model): the part of the position
/// that the angles measure. `p_km` is the model's ECEF position at `(lat, lon)`.
pub fn miss_from_line_of_sight(
    o: &Observation,
    p_km: [f64; 3],
    lat_rad: f64,
    lon_rad: f64,
) -> [f64; 3] {
    let (s, u) = line_of_sight(o);
    let d = [p_km[0] - s[0], p_km[1] - s[1], p_km[2] - s[2]];
    let along = dot(d, u);
    // From the model point to the nearest point of the line.
    let miss = [0, 1, 2].map(|c| -(d[c] - along * u[c]));
    let [e, n, up] = geodesy::enu_rows(lat_rad, lon_rad);
    [dot(n, miss), dot(e, miss), dot(up, miss)]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The distance along line a (from `sa`, unit `ua`) of its point nearest line b, if
/// the lines are at least [`MIN_PARALLAX_DEG`] apart and the point is ahead of both.
fn crossing(sa: [f64; 3], ua: [f64; 3], sb: [f64; 3], ub: [f64; 3]) -> Option<f64> {
    let c = dot(ua, ub);
    let denom = 1.0 - c * c;
    if denom < MIN_PARALLAX_DEG.to_radians().sin().powi(2) {
        return None;
    }
    let w = [sa[0] - sb[0], sa[1] - sb[1], sa[2] - sb[2]];
    let (d, e) = (dot(ua, w), dot(ub, w));
    let la = (c * e - d) / denom;
    let lb = (e - c * d) / denom;
    (la > 0.0 && lb > 0.0).then_some(la)
}

/// [`triangulate`] for a reader: the error at the line of the first angles-only
/// observation.
pub fn locate(points: &mut [Observation], radius_km: f64) -> Result<usize, (usize, String)> {
    triangulate(points, radius_km).map_err(|m| {
        let first = points
            .iter()
            .find(|p| is_angles_only(p))
            .map_or(0, |p| p.line);
        (first, m)
    })
}

/// Fills the positions (on the sphere of `radius_km`) and ranges of the angles-only
/// observations of `points` (time-ordered); returns how many were triangulated, or
/// why the track is not observable.
pub fn triangulate(points: &mut [Observation], radius_km: f64) -> Result<usize, String> {
    let idx: Vec<usize> = (0..points.len())
        .filter(|&i| is_angles_only(&points[i]))
        .collect();
    if idx.is_empty() {
        return Ok(0);
    }
    let sites: Vec<[f64; 3]> = idx.iter().map(|&i| line_of_sight(&points[i]).0).collect();
    if sites.iter().all(|s| *s == sites[0]) {
        return Err("an angles-only track (azimuth and elevation without range) from one site leaves the distance along its line of sight unobservable: give the angles of two or more sites, seeing the vehicle at nearly the same times, or ranges".into());
    }
    let mut found: Vec<Option<f64>> = vec![None; idx.len()];
    for (k, &i) in idx.iter().enumerate() {
        let (sa, ua) = line_of_sight(&points[i]);
        let t = points[i].t_s;
        // The other sites' observations nearest in time, nearest first.
        let mut partners: Vec<usize> = (0..idx.len())
            .filter(|&m| sites[m] != sa && (points[idx[m]].t_s - t).abs() <= PAIR_WINDOW_S)
            .collect();
        partners.sort_by(|&a, &b| {
            (points[idx[a]].t_s - t)
                .abs()
                .total_cmp(&(points[idx[b]].t_s - t).abs())
        });
        // The nearest in time among the well-crossing lines (at least
        // GOOD_PARALLAX_DEG apart), else the widest crossing of the window: a
        // narrow crossing turns the vehicle's motion between the two into a large
        // error along the lines. A crossing outside the track's altitudes is none.
        let good = GOOD_PARALLAX_DEG.to_radians().cos();
        let located = |m: usize| {
            let (sb, ub) = line_of_sight(&points[idx[m]]);
            let l = crossing(sa, ua, sb, ub)?;
            let p = [0, 1, 2].map(|c| sa[c] + l * ua[c]);
            let (_, _, alt) = geodesy::ecef_to_spherical(p, radius_km);
            ((-100.0..=10_000.0).contains(&alt)).then_some((l, dot(ua, ub).abs()))
        };
        let crossings: Vec<(f64, f64)> = partners.iter().filter_map(|&m| located(m)).collect();
        found[k] = crossings
            .iter()
            .find(|(_, c)| *c <= good)
            .or_else(|| crossings.iter().min_by(|a, b| a.1.total_cmp(&b.1)))
            .map(|&(l, _)| l);
    }
    let n = found.iter().filter(|f| f.is_some()).count();
    if n < MIN_TRIANGULATED {
        return Err(format!(
            "an angles-only track needs lines of sight of two sites crossing at nearly the same times (within {PAIR_WINDOW_S} s, at least {MIN_PARALLAX_DEG} deg apart): {n} of {} observations have one (at least {MIN_TRIANGULATED} are needed)",
            idx.len()
        ));
    }
    // Triangulated positions, then the others from their nearest triangulated
    // neighbours in time (linear between them, held beyond the ends).
    let mut known: Vec<(f64, [f64; 3])> = Vec::with_capacity(n);
    for (k, &i) in idx.iter().enumerate() {
        if let Some(l) = found[k] {
            let (s, u) = line_of_sight(&points[i]);
            known.push((
                points[i].t_s,
                [s[0] + l * u[0], s[1] + l * u[1], s[2] + l * u[2]],
            ));
        }
    }
    for &i in &idx {
        let t = points[i].t_s;
        let j = known.partition_point(|(tk, _)| *tk < t);
        let p = match (j.checked_sub(1).map(|a| known[a]), known.get(j).copied()) {
            (Some((t0, p0)), Some((t1, p1))) if t1 > t0 => {
                let f = (t - t0) / (t1 - t0);
                [0, 1, 2].map(|c| p0[c] + f * (p1[c] - p0[c]))
            }
            (Some((_, p0)), _) => p0,
            (None, Some((_, p1))) => p1,
            (None, None) => unreachable!("n >= MIN_TRIANGULATED"),
        };
        let (lat, lon, alt) = geodesy::ecef_to_spherical(p, radius_km);
        let o = &mut points[i];
        o.lat_rad = lat;
        o.lon_rad = lon;
        o.alt_km = alt;
    }
    Ok(n)
}
