//! What a fit would assume of a track, without fitting it (`reentry-fit check`):
//! its format, the datum and why, the heading-rate sign and why, where the sigmas
//! come from, the time span and rows, the sampling and its gaps, the measurements
//! and the radar sites. Reading takes milliseconds; a fit takes a second.

use std::fmt::Write;

use serde::Serialize;

use crate::fit::FitOptions;
use crate::model::HeadingRate;
use crate::track::{Format, Loaded};

/// A gap this many times the median sampling interval is reported.
const GAP_FACTOR: f64 = 3.0;

/// A gap in a track's times.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gap {
    /// The last time before it (s).
    pub after_t_s: f64,
    /// Its length (s).
    pub length_s: f64,
    /// Whether the fit counts it as a gap: longer than `fit_gap_threshold_s`, so
    /// the growing windows step over it and a maneuver inside it is noted.
    pub stepped_over: bool,
}

/// What a fit of a track would assume, and what the track holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackCheck {
    /// The track's source.
    pub track_file: String,
    /// What it was read as ("CSV", "MCAP", "CCSDS TDM", ...).
    pub format: String,
    /// The datum of its positions and of the fit's air and ground.
    pub datum: String,
    /// Why.
    pub datum_reason: String,
    /// The heading-rate sign the fit would fly ("correct" or "thesis").
    pub heading_rate: String,
    /// Why.
    pub heading_rate_reason: String,
    /// The base air the fit would fly and why, with the density correction's
    /// prior over it (`--atmosphere`: a dated track's default is the climatology).
    pub air: String,
    /// Where the measurement sigmas would come from.
    pub sigma_source: String,
    /// What was measured, in words.
    pub measurements: String,
    /// Observations.
    pub rows: usize,
    /// First and last time (s).
    pub span_s: [f64; 2],
    /// UTC of t = 0, when the track gives UTC times.
    pub epoch_utc: Option<String>,
    /// The median interval between observations (s).
    pub median_interval_s: f64,
    /// Intervals longer than 3 times the median, longest first (at most 10).
    pub gaps: Vec<Gap>,
    /// The interval past which the fit counts a gap (s):
    /// [`crate::track::gaps::gap_threshold_s`].
    pub fit_gap_threshold_s: f64,
    /// The radar sites: [lat_deg, lon_deg, alt_km] (WGS-84), in order of first use.
    pub sites: Vec<[f64; 3]>,
    /// What the reader noted.
    pub notes: Vec<String>,
}

/// The base air a fit of `track` with `opts` would fly, in words: the
/// climatology for a dated track by default, else the options' air; with the
/// density correction's prior over it, or "as it is" without the correction.
fn base_air(track: &crate::track::Track, opts: &FitOptions) -> String {
    use crate::fit::density_prior::{default_sigma_ln, SIGMA_LN_CLIMATOLOGY};
    let base = &opts.earth.atmosphere;
    let (name, default_sd, why) = match &opts.climatology {
        Some(c) if c.applies_to(track, base) => (
            c.label(track),
            SIGMA_LN_CLIMATOLOGY,
            if c.only_if_dated {
                " (--atmosphere auto: the track is dated)"
            } else {
                ""
            },
        ),
        Some(c) if !c.only_if_dated => {
            return "NRLMSISE-00 asked for, but the track has no date: the fit refuses it"
                .to_string()
        }
        Some(c) if c.replaces(base) => (
            base.describe(),
            default_sigma_ln(base),
            " (--atmosphere auto: the track has no date)",
        ),
        _ => (base.describe(), default_sigma_ln(base), ""),
    };
    let dc = &opts.density_correction;
    if !dc.enabled {
        return format!("{name}{why}, as it is (density correction off)");
    }
    let sd = dc.sigma_ln.unwrap_or(default_sd);
    format!("{name}{why}, density correction prior sd {sd} in ln rho")
}

impl TrackCheck {
    /// What a fit of `loaded` with `opts` would assume.
    pub fn new(loaded: &Loaded, opts: &FitOptions) -> Self {
        let t = &loaded.track;
        let name = |h: HeadingRate| match h {
            HeadingRate::Correct => "correct",
            HeadingRate::Thesis => "thesis",
        };
        let (heading, heading_reason) = match (t.heading_rate, opts.heading_from_track) {
            (Some(h), true) => (h, format!("the track's `# heading_rate: {}` line", name(h))),
            (Some(h), false) if h != opts.heading => (
                opts.heading,
                format!(
                    "given by --heading-rate; WARNING: the track's `# heading_rate: {}` line says the other sign",
                    name(h)
                ),
            ),
            (_, false) => (opts.heading, "given by --heading-rate".to_string()),
            (None, true) => (
                opts.heading,
                "the default: the track does not say".to_string(),
            ),
        };
        let sigma_source = if t.is_radar() {
            if t.sigmas_from_options {
                "the radar options and the file".to_string()
            } else {
                "the file (each measurement's sigma)".to_string()
            }
        } else if let Some(s) = opts.sigma_km {
            format!("--sigma-km {s}")
        } else if t.has_sigmas() {
            "the file (each point's sigma)".to_string()
        } else {
            "none given: a common sigma estimated from the residuals".to_string()
        };
        let times: Vec<f64> = t.points.iter().map(|p| p.t_s).collect();
        let median = if times.len() < 2 {
            f64::NAN
        } else {
            crate::track::types::median_spacing_s(&t.points)
        };
        let fit_gap_threshold_s = crate::track::gaps::gap_threshold_s(&times);
        let mut gaps: Vec<Gap> = times
            .windows(2)
            .filter(|w| w[1] - w[0] > GAP_FACTOR * median)
            .map(|w| Gap {
                after_t_s: w[0],
                length_s: w[1] - w[0],
                stepped_over: w[1] - w[0] > fit_gap_threshold_s,
            })
            .collect();
        gaps.sort_by(|a, b| b.length_s.total_cmp(&a.length_s));
        gaps.truncate(10);
        let mut sites: Vec<[f64; 3]> = Vec::new();
        for r in t.points.iter().filter_map(|p| p.radar) {
            // Degrees to nine decimals (a file's degrees come back as written).
            let deg = |x: f64| (x.to_degrees() * 1e9).round() / 1e9;
            let s = [deg(r.site.lat_rad), deg(r.site.lon_rad), r.site.alt_km];
            if !sites.contains(&s) {
                sites.push(s);
            }
        }
        let measurements =
            if t.is_radar() && t.points.iter().all(crate::track::angles::is_angles_only) {
                format!(
                    "azimuth and elevation (angles only) from {} site(s)",
                    sites.len()
                )
            } else if t.is_radar() {
                format!(
                    "radar range, azimuth, elevation{} from {} site(s)",
                    if t.has_range_rate() {
                        " and range rate"
                    } else {
                        ""
                    },
                    sites.len()
                )
            } else {
                "positions (latitude, longitude, altitude)".to_string()
            };
        let (t0, t1) = t.span_s();
        TrackCheck {
            track_file: t.source.display().to_string(),
            format: match loaded.format {
                Format::Columns => "in-memory table".to_string(),
                f => f.name().to_string(),
            },
            datum: loaded.datum.name().to_string(),
            datum_reason: loaded.datum_reason.clone(),
            heading_rate: name(heading).to_string(),
            heading_rate_reason: heading_reason,
            air: base_air(t, opts),
            sigma_source,
            measurements,
            rows: t.points.len(),
            span_s: [t0, t1],
            epoch_utc: t.epoch_utc.clone(),
            median_interval_s: median,
            gaps,
            fit_gap_threshold_s,
            sites,
            notes: t.notes.clone(),
        }
    }

    /// The check as the terminal shows it.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "reentry-fit check: {}: a {} track of {} points, {}",
            self.track_file, self.format, self.rows, self.measurements
        );
        let _ = writeln!(
            s,
            "  time: t = {} to {} s ({} s), every {} s (median){}",
            self.span_s[0],
            self.span_s[1],
            self.span_s[1] - self.span_s[0],
            self.median_interval_s,
            self.epoch_utc
                .as_ref()
                .map_or(String::new(), |e| format!("; t = 0 s is {e}"))
        );
        if self.gaps.is_empty() {
            let _ = writeln!(s, "  gaps: none longer than 3 times the median interval");
        } else {
            let list: Vec<String> = self
                .gaps
                .iter()
                .map(|g| {
                    let stepped = if g.stepped_over {
                        " (the fit steps over it)"
                    } else {
                        ""
                    };
                    format!("{} s after t = {} s{stepped}", g.length_s, g.after_t_s)
                })
                .collect();
            let _ = writeln!(
                s,
                "  gaps: {}; the fit steps over those longer than {} s",
                list.join(", "),
                self.fit_gap_threshold_s
            );
        }
        let _ = writeln!(s, "  datum: {} ({})", self.datum, self.datum_reason);
        let _ = writeln!(
            s,
            "  heading-rate sign: {} ({})",
            self.heading_rate, self.heading_rate_reason
        );
        let _ = writeln!(s, "  air: {}", self.air);
        let _ = writeln!(s, "  sigmas: {}", self.sigma_source);
        for site in &self.sites {
            let _ = writeln!(
                s,
                "  site: lat {} deg, lon {} deg, alt {} km (WGS-84)",
                site[0], site[1], site[2]
            );
        }
        for n in &self.notes {
            let _ = writeln!(s, "  note: {n}");
        }
        s
    }
}
