//! CLI glue of the CCSDS messages (docs/ccsds.md): the fit's CCSDS options (its
//! stations, and the `--oem`/`--rdm` outputs the library's
//! `reentry_fit::ccsds::fit_outputs` writes), and synth's `--tdm`/`--oem`.

use std::path::PathBuf;

use clap::Args;
use hifitime::Epoch;
use reentry_fit::ccsds::fit_outputs::encoding_for;
use reentry_fit::ccsds::oem::{self, EcefState, OemWriteOptions};
use reentry_fit::ccsds::sites::{self, NamedSite};
use reentry_fit::ccsds::tdm::{self, TdmWriteOptions};
use reentry_fit::ccsds::{self as msg};
use reentry_fit::error::Error;
use reentry_fit::geodesy::{self, Site};
use reentry_fit::io::write_atomically;
use reentry_fit::model::state::core_of;
use reentry_fit::track::Track;

/// The fit's CCSDS outputs (flattened into `FitArgs`: `batch` writes a report per
/// track and has none).
#[derive(Clone, Debug, Args)]
pub struct CcsdsFitArgs {
    /// Write the fitted trajectory as a CCSDS OEM (502.0-B-3, ITRF, UTC; 1-s grid,
    /// covariance at the first epoch); XML if the name ends in .xml.
    #[arg(long, value_name = "FILE.oem")]
    pub oem: Option<PathBuf>,
    /// Write the impact prediction as a CCSDS RDM (508.1-B-1; needs --predict-impact);
    /// XML if the name ends in .xml.
    #[arg(long, value_name = "FILE.rdm")]
    pub rdm: Option<PathBuf>,
    /// UTC of t_s = 0 for a track given in t_s only (for --oem and --rdm).
    #[arg(long, value_name = "UTC")]
    pub epoch: Option<String>,
    /// REF_FRAME of the --oem: ITRF (Earth-fixed, the default) or an inertial frame,
    /// converted with the IAU 2006/2000A model and the bundled IERS EOP.
    #[arg(long, value_enum, value_name = "FRAME", default_value = "itrf")]
    pub oem_frame: OemFrameArg,
    /// OBJECT_NAME of the OEM and RDM.
    #[arg(long, value_name = "NAME", default_value = "REENTRY VEHICLE")]
    pub object_name: String,
    /// OBJECT_ID of the OEM and INTERNATIONAL_DESIGNATOR of the RDM.
    #[arg(long, value_name = "ID", default_value = "UNKNOWN")]
    pub object_id: String,
    /// ORIGINATOR of the messages written.
    #[arg(long, value_name = "NAME", default_value = "REENTRY-FIT")]
    pub originator: String,
}

/// `--oem-frame`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OemFrameArg {
    /// International Terrestrial Reference Frame (Earth-fixed).
    Itrf,
    /// Mean equator and equinox of J2000.0.
    Eme2000,
    /// Geocentric Celestial Reference Frame.
    Gcrf,
    /// International Celestial Reference Frame (GCRF's axes).
    Icrf,
    /// True equator, mean equinox.
    Teme,
}

impl OemFrameArg {
    /// The library's frame (None: ITRF).
    pub fn inertial(self) -> Option<reentry_fit::earth_orientation::Inertial> {
        use reentry_fit::earth_orientation::Inertial;
        match self {
            OemFrameArg::Itrf => None,
            OemFrameArg::Eme2000 => Some(Inertial::Eme2000),
            OemFrameArg::Gcrf => Some(Inertial::Gcrf),
            OemFrameArg::Icrf => Some(Inertial::Icrf),
            OemFrameArg::Teme => Some(Inertial::Teme),
        }
    }
}

/// synth's CCSDS options (flattened into `SynthArgs`).
#[derive(Debug, Args)]
pub struct CcsdsSynthArgs {
    /// Also write the radar track as a CCSDS TDM (503.0-B-2, two-way, reception time
    /// tags with the true light time; needs --radar and --epoch); XML if .xml.
    #[arg(long, value_name = "FILE.tdm")]
    pub tdm: Option<PathBuf>,
    /// Also write the true flight, sampled like the track, as a CCSDS OEM (ITRF, UTC;
    /// needs --epoch); XML if .xml.
    #[arg(long = "oem", value_name = "FILE.oem")]
    pub truth_oem: Option<PathBuf>,
}

/// Splits the `--site` values into one plain `LAT,LON,ALT` site (for a CSV track)
/// and named `NAME=LAT,LON,ALT` stations (for a TDM).
pub fn split_sites(values: &[String]) -> Result<(Option<Site>, Vec<NamedSite>), Error> {
    let mut plain = None;
    let mut named = Vec::new();
    for v in values {
        match v.split_once('=') {
            Some((name, coords)) => {
                let name = name.trim();
                if name.is_empty() {
                    return Err(Error::Usage(format!("--site {v}: empty station name")));
                }
                if sites::find(&named, name).is_some() {
                    return Err(Error::Usage(format!("--site {name}: given twice")));
                }
                named.push(NamedSite {
                    name: name.to_string(),
                    site: super::parse_site("--site", coords)?,
                    sigma: [None; 4],
                });
            }
            None => {
                if plain.is_some() {
                    return Err(Error::Usage(
                        "--site LAT,LON,ALT is given twice: a CSV track has one site without columns (name stations NAME=LAT,LON,ALT for a TDM)".into(),
                    ));
                }
                plain = Some(super::parse_site("--site", v)?);
            }
        }
    }
    Ok((plain, named))
}

/// CREATION_DATE of the messages: `SOURCE_DATE_EPOCH` (Unix seconds) when set, so
/// that a run can be reproduced byte for byte, else the current time (UTC).
pub fn creation_date() -> Epoch {
    reentry_fit::ccsds::fit_outputs::creation_date(
        std::env::var("SOURCE_DATE_EPOCH").ok().as_deref(),
    )
}

/// Refuses synth's CCSDS options that cannot act, before anything is written.
pub fn check_synth_args(a: &CcsdsSynthArgs, radar: bool, epoch: bool) -> Result<(), Error> {
    if a.tdm.is_some() && !radar {
        return Err(Error::Usage(
            "--tdm writes radar measurements: give --radar too".into(),
        ));
    }
    if (a.tdm.is_some() || a.truth_oem.is_some()) && !epoch {
        return Err(Error::Usage(
            "--tdm and --oem need calendar times: give --epoch UTC".into(),
        ));
    }
    Ok(())
}

/// Writes synth's `--tdm` (the track, reception tags with the true light time) and
/// `--oem` (the true flight at the track's sample times).
pub fn write_synth_outputs(
    a: &CcsdsSynthArgs,
    track: &Track,
    traj: &reentry_fit::trajectory::Trajectory,
    comments: &[String],
) -> Result<(), Error> {
    if a.tdm.is_none() && a.truth_oem.is_none() {
        return Ok(());
    }
    let epoch0 = msg::epoch_from_track(track.epoch_utc.as_deref().expect("checked: --epoch"))
        .map_err(Error::Usage)?;
    let creation = creation_date();
    let r = traj.earth.radius_km;
    let x6 = |t: f64| core_of(&traj.state_at(t));
    if let Some(path) = &a.tdm {
        let stations = tdm::station_names(track);
        // The true down-leg light time of each measurement: range at the bounce / c.
        let light: Vec<f64> = track
            .points
            .iter()
            .map(|p| {
                let site = p.radar.expect("a radar track").site;
                geodesy::radar_predict(&site, &x6(p.t_s), r).range_km / msg::SPEED_OF_LIGHT_KM_S
            })
            .collect();
        let mut c = comments.to_vec();
        c.push(
            "sites: ".to_string()
                + &stations
                    .iter()
                    .map(|(n, s)| {
                        format!(
                            "{n} = {},{},{} (lat_deg, lon_deg, alt_km, WGS-84)",
                            s.lat_rad.to_degrees(),
                            s.lon_rad.to_degrees(),
                            s.alt_km
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("; "),
        );
        let o = TdmWriteOptions {
            vehicle: "VEHICLE".into(),
            originator: "REENTRY-FIT".into(),
            creation,
            comments: c,
            encoding: encoding_for(path),
        };
        write_atomically(path, |w| {
            tdm::write_tdm(track, &stations, Some(&light), &o, w)
        })?;
    }
    if let Some(path) = &a.truth_oem {
        let states: Vec<EcefState> = track
            .points
            .iter()
            .map(|p| {
                let (pp, vv) = oem::ecef_of_state(&x6(p.t_s), r);
                EcefState {
                    t_s: p.t_s,
                    p_km: pp,
                    v_km_s: vv,
                }
            })
            .collect();
        let o = OemWriteOptions {
            object_name: "REENTRY VEHICLE".into(),
            object_id: "UNKNOWN".into(),
            originator: "REENTRY-FIT".into(),
            creation,
            comments: vec!["true flight of a synthetic track, at its sample times".into()],
            encoding: encoding_for(path),
            frame: None,
        };
        write_atomically(path, |w| oem::write_oem(epoch0, &states, None, &o, w))?;
    }
    Ok(())
}
