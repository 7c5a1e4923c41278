//! The run log's messages (issue 11): every MCAP message the tool writes is a
//! serde type that implements [`Message`], and every channel is a [`Channel`]
//! naming its topic and, by its type parameter, its message. The writer (`runlog`
//! through `io::mcap_log`), the readers (`io::mcap_track`, `replay`) and the JSON
//! schemas a log carries all come from these definitions: a schema is derived with
//! schemars ([`schema`]), never typed by hand, and a reader decodes with the same
//! type the writer encoded. The messages of the track, the flight and the
//! residuals are defined here; a maneuver and an impact are the report's own
//! types (`fit::report::ManeuverReport`, `fit::impact::ImpactPrediction`), logged
//! on the channels of `runlog` (`/maneuvers`, `/impact`): one type per output, so a
//! new field of a maneuver is one field of one struct.
//!
//! The contract:
//! - [`foxglove`]'s types are exactly Foxglove's current `foxglove.LocationFix` and
//!   `foxglove.Log` (the JSON schemas of foxglove-sdk's `schemas/jsonschema/`): the
//!   same properties, types, required fields, enum constants and descriptions. What
//!   we log beyond them lives in `reentry.*` messages ([`State`] carries the speed
//!   and angles; the Earth-relative velocity goes into Foxglove's own optional
//!   `velocity`, east/north/up in m/s, which is Foxglove's definition of it).
//! - A `reentry.*` field that may have no value (a range rate not measured, an
//!   unbounded sigma, a ratio over zero) is written as `null`, and its schema says
//!   `["number", "null"]` (or `anyOf` with null for an object): an `Option`, or, in
//!   the report's types, an `f64` that is null when not finite and reads back as
//!   NaN ([`number_or_null`]). It must be present all the same: a message that
//!   leaves out any field is refused. The only exceptions are the fields a log of
//!   an earlier version did not write ([`Residual`]'s axes of the other kind of
//!   track, the impact's Monte-Carlo outline, a maneuver's intervals, profile and
//!   the L/D test of its detection): they are optional (`#[serde(default)]`) and
//!   their schemas say so.
//! - A message that does not read is a [`BadMessage`]: the channel, the message's
//!   index on it and its log time, and the field (its path, e.g.
//!   `linearized.ellipse_95.semi_major_km`).
//!
//! Old logs (written before these types): their `/track/observed` and `/track/radar`
//! read unchanged (a refit of an old log works), `/fit/trajectory`'s extra
//! `velocity_enu_m_s` is ignored, a residual's `edited` 0/1 reads as a bool.
//!
//! Why not the `foxglove` crate (foxglove-sdk 0.30.3), whose types are Foxglove's by
//! construction: its well-known schemas are protobuf only (it derives JSON schemas for
//! the user's own types, not for its own), so `foxglove.*` channels would be protobuf
//! and `reentry.*` JSON, and every reader would need both decoders, an old (JSON) log
//! a third path, and the schema test could not check the protobuf messages with the
//! same validator. The gain would be Rerun's own MCAP import showing
//! `/track/observed`, `/fit/trajectory` and `/log` (its Foxglove lenses read protobuf
//! only); `reentry-fit replay` already gives the full recording. Its build cost is no
//! obstacle: measured on this 2-core machine, a scratch crate with `foxglove = {
//! version = "0.30", default-features = false }` builds cold in 52-55 s (62 crates);
//! inside this crate's tree it adds 5 crates (foxglove 4.9 s, arc-swap, delegate,
//! smallbytes, urlencoding; about 8 s of one core), its prost and mcap being ours
//! already, and changes no feature of a shared crate.

use std::borrow::Cow;
use std::marker::PhantomData;

use schemars::generate::SchemaSettings;
use schemars::{JsonSchema, Schema, SchemaGenerator};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};

/// A message type of the run log: serde (JSON) and its derived JSON schema, under
/// the schema name the log gives it.
pub trait Message: Serialize + DeserializeOwned + JsonSchema {
    /// The MCAP schema name (`foxglove.LocationFix`, `reentry.State`); also the
    /// schema's `title`.
    const SCHEMA_NAME: &'static str;
}

/// The JSON schema of `M` as the log carries it: derived by schemars (draft 2020-12
/// keywords, subschemas inline as Foxglove writes them, no `$schema` and no
/// `format` annotations, as in Foxglove's files), titled [`Message::SCHEMA_NAME`].
pub fn schema<M: Message>() -> serde_json::Value {
    let settings = SchemaSettings::draft2020_12().with(|s| {
        s.meta_schema = None;
        s.inline_subschemas = true;
    });
    let mut value = settings
        .into_generator()
        .into_root_schema_for::<M>()
        .to_value();
    strip_formats(&mut value);
    if let Some(obj) = value.as_object_mut() {
        obj.insert("title".into(), M::SCHEMA_NAME.into());
    }
    value
}

/// Removes schemars' `format` annotations (`double`, `uint32`): Foxglove's schemas
/// have none, and in draft 2020-12 they validate nothing.
fn strip_formats(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            if m.get("format").is_some_and(|f| f.is_string()) {
                m.remove("format");
            }
            m.values_mut().for_each(strip_formats);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_formats),
        _ => {}
    }
}

/// The schema of a field that must be present but may be null: `Option<T>`'s
/// (`["number", "null"]` for a number), required in its object. Used as
/// `#[schemars(with = "Nullable<T>")]` together with
/// `#[serde(deserialize_with = "present")]` on an `Option<T>` field.
pub struct Nullable<T>(PhantomData<T>);

impl<T: JsonSchema> JsonSchema for Nullable<T> {
    fn inline_schema() -> bool {
        true
    }

    fn schema_name() -> Cow<'static, str> {
        <Option<T>>::schema_name()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        <Option<T>>::json_schema(generator)
    }
}

/// Reads a nullable field that must be present: serde reads a missing `Option`
/// field as `None`, but a missing field with `deserialize_with` as an error.
pub fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    Option::<T>::deserialize(d)
}

/// Reads a number that the writer wrote as null because it was not finite (JSON
/// has no NaN or infinity, and serde_json writes them as null: an unbounded sigma,
/// a ratio over zero) back as NaN. For an `f64` field of a type the report and the
/// log share, with `#[schemars(with = "Nullable<f64>")]`: required, and a number
/// or null.
pub fn number_or_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`number_or_null`] for a pair, with `#[schemars(with = "[Option<f64>; 2]")]`.
pub fn pair_or_null<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let [a, b] = <[Option<f64>; 2]>::deserialize(d)?;
    Ok([a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)])
}

/// `Some(x)` for a finite `x`, else `None` (written as JSON null).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A channel of the run log: its topic, and by its type the message on it.
#[derive(Debug)]
pub struct Channel<M> {
    topic: Cow<'static, str>,
    message: PhantomData<fn() -> M>,
}

impl<M: Message> Channel<M> {
    /// The channel on `topic`.
    pub const fn new(topic: &'static str) -> Self {
        Channel {
            topic: Cow::Borrowed(topic),
            message: PhantomData,
        }
    }

    /// The channel `{prefix}/{name}` (e.g. `/fit/state`).
    pub fn under(prefix: &str, name: &str) -> Self {
        Channel {
            topic: Cow::Owned(format!("{prefix}/{name}")),
            message: PhantomData,
        }
    }

    /// Its topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }
}

/// The observed track: one fix per point, log time = observation time (for a radar
/// track, the position its measurement implies).
pub const OBSERVED: Channel<foxglove::LocationFix> = Channel::new("/track/observed");
/// A radar track's measurements: one per point, at the log time of its fix on
/// [`OBSERVED`].
pub const RADAR: Channel<RadarMeasurement> = Channel::new("/track/radar");
/// The fit's residuals: one per observation.
pub const RESIDUALS: Channel<Residual> = Channel::new("/fit/residuals");
/// The fitted density factor along the fitted flight (with the density correction).
pub const ATMOSPHERE: Channel<AirFactor> = Channel::new("/fit/atmosphere");
/// The fitted aerodynamic factors along the fitted flight (with the Mach
/// correction).
pub const AERODYNAMICS: Channel<AeroFactor> = Channel::new("/fit/aerodynamics");
/// The fitted bank along the fitted flight (with the bank fitted).
pub const BANK: Channel<Bank> = Channel::new("/fit/bank");
/// The run's messages.
pub const LOG: Channel<foxglove::Log> = Channel::new("/log");

/// The prefixes of a flown trajectory's channels: a fit's, a simulation's, a synth
/// truth's (the order in which replay looks for one).
pub const TRAJECTORY_PREFIXES: [&str; 3] = ["/fit", "/sim", "/truth"];

/// `PREFIX/trajectory`: the flown trajectory as fixes with velocity.
pub fn trajectory(prefix: &str) -> Channel<foxglove::LocationFix> {
    Channel::under(prefix, "trajectory")
}

/// `PREFIX/state`: every trajectory column at each grid time.
pub fn state(prefix: &str) -> Channel<State> {
    Channel::under(prefix, "state")
}

/// A message that does not read as its channel's type.
#[derive(Clone, Debug, PartialEq)]
pub struct BadMessage {
    /// The channel's topic.
    pub topic: String,
    /// The message's index on the channel (0 for the first).
    pub index: usize,
    /// Its log time (s).
    pub log_time_s: f64,
    /// The field that failed (a path such as `linearized.ellipse_95`), empty for
    /// the message as a whole.
    pub field: String,
    /// What is wrong.
    pub what: String,
}

impl std::fmt::Display for BadMessage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} message {} (log time {} s): ",
            self.topic, self.index, self.log_time_s
        )?;
        if self.field.is_empty() {
            write!(f, "{}", self.what)
        } else {
            write!(f, "field `{}`: {}", self.field, self.what)
        }
    }
}

impl std::error::Error for BadMessage {}

/// Nanoseconds of `t_s` seconds, the MCAP log time (negative times clamp to zero:
/// `io::mcap_log::McapLog` shifts a log whose first time is negative, see
/// `io::mcap_log::LOG_TIME_ORIGIN`).
pub fn time_ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// Seconds of an MCAP log time (ns).
pub fn log_time_s(t_ns: u64) -> f64 {
    t_ns as f64 * 1e-9
}

/// Decodes message `index` of `channel` (JSON `data`, logged at `t_ns`).
pub fn decode<M: Message>(
    channel: &Channel<M>,
    index: usize,
    t_ns: u64,
    data: &[u8],
) -> Result<M, BadMessage> {
    let bad = |field: String, what: String| BadMessage {
        topic: channel.topic().to_string(),
        index,
        log_time_s: log_time_s(t_ns),
        field,
        what,
    };
    let mut de = serde_json::Deserializer::from_slice(data);
    let msg = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." { String::new() } else { path };
        bad(field, e.into_inner().to_string())
    })?;
    // Bytes after the message are an error too.
    de.end().map_err(|e| bad(String::new(), e.to_string()))?;
    Ok(msg)
}

/// Decodes every message of `channel` in `msgs` (log time ns, JSON) in order: (log
/// time s, message); the first that does not read is the error.
pub fn decode_all<M: Message>(
    channel: &Channel<M>,
    msgs: &[(u64, Vec<u8>)],
) -> Result<Vec<(f64, M)>, BadMessage> {
    msgs.iter()
        .enumerate()
        .map(|(i, (t, d))| Ok((log_time_s(*t), decode(channel, i, *t, d)?)))
        .collect()
}

/// Foxglove's well-known messages, field for field (foxglove-sdk
/// `schemas/jsonschema/LocationFix.json` and `Log.json`; the descriptions are
/// Foxglove's).
pub mod foxglove {
    use std::borrow::Cow;

    use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
    use serde::{Deserialize, Serialize};

    use super::Message;

    /// Timestamp of the message
    // Foxglove's `time`: seconds and nanoseconds, neither required (protobuf
    // defaults: absent is zero).
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
    #[schemars(title = "time", transform = without_defaults)]
    pub struct Time {
        /// Seconds.
        #[serde(default)]
        #[schemars(description = "")]
        pub sec: u32,
        /// Nanoseconds (0 to 999 999 999).
        #[serde(default)]
        #[schemars(range(max = 999_999_999), description = "")]
        pub nsec: u32,
    }

    /// Drops the `default` annotations schemars gives `#[serde(default)]` fields:
    /// Foxglove's `time` has none.
    fn without_defaults(schema: &mut Schema) {
        if let Some(props) = schema.get_mut("properties").and_then(|p| p.as_object_mut()) {
            for p in props.values_mut() {
                if let Some(p) = p.as_object_mut() {
                    p.remove("default");
                }
            }
        }
    }

    impl Time {
        /// The time `t_s` seconds after zero (negative times clamp to zero; past
        /// u32 seconds, the largest).
        pub fn from_seconds(t_s: f64) -> Self {
            let ns = super::time_ns(t_s);
            Time {
                sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
                nsec: (ns % 1_000_000_000) as u32,
            }
        }
    }

    /// A vector in 3D space that represents a direction only
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[schemars(title = "foxglove.Vector3")]
    pub struct Vector3 {
        /// x component
        pub x: f64,
        /// y component
        pub y: f64,
        /// z component
        pub z: f64,
    }

    /// A color in RGBA format
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[schemars(title = "foxglove.Color")]
    pub struct Color {
        /// Red value between 0 and 1
        pub r: f64,
        /// Green value between 0 and 1
        pub g: f64,
        /// Blue value between 0 and 1
        pub b: f64,
        /// Alpha value between 0 and 1
        pub a: f64,
    }

    /// A key with its associated value
    #[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
    #[schemars(title = "foxglove.KeyValuePair")]
    pub struct KeyValuePair {
        /// Key
        pub key: String,
        /// Value
        pub value: String,
    }

    /// The `oneOf` schema of a Foxglove enum: one `{title, const, description}` per
    /// value, from the same table the enum converts with.
    fn one_of<E: Copy>(title: &str, description: &str, table: &[(E, u8, &str, &str)]) -> Schema {
        let values: Vec<serde_json::Value> = table
            .iter()
            .map(|(_, v, name, desc)| serde_json::json!({"title": name, "const": v, "description": desc}))
            .collect();
        json_schema!({"title": title, "description": description, "oneOf": values})
    }

    macro_rules! foxglove_enum {
        ($(#[$doc:meta])* $name:ident, $title:literal, $description:literal,
         [$($(#[$vdoc:meta])* $variant:ident = $value:literal, $vname:literal, $vdesc:literal;)+]) => {
            $(#[$doc])*
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
            #[serde(into = "u8", try_from = "u8")]
            pub enum $name {
                $($(#[$vdoc])* $variant = $value,)+
            }

            impl $name {
                /// (value, its number, its Foxglove name, its description).
                pub const TABLE: &'static [($name, u8, &'static str, &'static str)] =
                    &[$(($name::$variant, $value, $vname, $vdesc),)+];
            }

            impl From<$name> for u8 {
                fn from(v: $name) -> u8 {
                    v as u8
                }
            }

            impl TryFrom<u8> for $name {
                type Error = String;
                fn try_from(n: u8) -> Result<Self, String> {
                    $name::TABLE
                        .iter()
                        .find(|row| row.1 == n)
                        .map(|row| row.0)
                        .ok_or_else(|| format!("{n} is not a {}", $title))
                }
            }

            impl JsonSchema for $name {
                fn inline_schema() -> bool {
                    true
                }
                fn schema_name() -> Cow<'static, str> {
                    $title.into()
                }
                fn json_schema(_: &mut SchemaGenerator) -> Schema {
                    one_of($title, $description, $name::TABLE)
                }
            }
        };
    }

    foxglove_enum!(
        /// Type of position covariance (`foxglove.PositionCovarianceType`).
        PositionCovarianceType,
        "foxglove.PositionCovarianceType",
        "Type of position covariance",
        [
            /// 0.
            Unknown = 0, "UNKNOWN", "Unknown position covariance type";
            /// 1.
            Approximated = 1, "APPROXIMATED", "Position covariance is approximated";
            /// 2.
            DiagonalKnown = 2, "DIAGONAL_KNOWN", "Position covariance is per-axis, so put it along the diagonal";
            /// 3.
            Known = 3, "KNOWN", "Position covariance of the fix is known";
        ]
    );

    foxglove_enum!(
        /// Log level (`foxglove.LogLevel`).
        LogLevel,
        "foxglove.LogLevel",
        "Log level",
        [
            /// 0.
            Unknown = 0, "UNKNOWN", "Unknown log level";
            /// 1.
            Debug = 1, "DEBUG", "Debug log level";
            /// 2.
            Info = 2, "INFO", "Info log level";
            /// 3.
            Warning = 3, "WARNING", "Warning log level";
            /// 4.
            Error = 4, "ERROR", "Error log level";
            /// 5.
            Fatal = 5, "FATAL", "Fatal log level";
        ]
    );

    /// A navigation satellite fix for any Global Navigation Satellite System
    // Here: a point of a track or a trajectory. Latitude and longitude are
    // geocentric on the model sphere (frame `sphere`), the altitude is above it.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    pub struct LocationFix {
        /// Timestamp of the message
        pub timestamp: Time,
        /// Frame for the sensor. Latitude and longitude readings are at the origin of the frame.
        pub frame_id: String,
        /// Latitude in degrees
        pub latitude: f64,
        /// Longitude in degrees
        pub longitude: f64,
        /// Altitude in meters
        pub altitude: f64,
        /// Position covariance (m^2) defined relative to a tangential plane through the reported position. The components are East, North, and Up (ENU), in row-major order.
        pub position_covariance: [f64; 9],
        /// If `position_covariance` is available, `position_covariance_type` must be set to indicate the type of covariance.
        pub position_covariance_type: PositionCovarianceType,
        /// Heading (yaw angle), in radians, measured clockwise from north
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[schemars(with = "f64")]
        pub heading: Option<f64>,
        /// Velocity in local East-North-Up (ENU) frame in m/s
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[schemars(with = "Vector3")]
        pub velocity: Option<Vector3>,
        /// Color used to visualize the location
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[schemars(with = "Color")]
        pub color: Option<Color>,
        /// Additional user-provided metadata associated with the location fix. Keys must be unique.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        pub metadata: Vec<KeyValuePair>,
    }

    impl Message for LocationFix {
        const SCHEMA_NAME: &'static str = "foxglove.LocationFix";
    }

    /// A log message
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    pub struct Log {
        /// Timestamp of log message
        pub timestamp: Time,
        /// Log level
        pub level: LogLevel,
        /// Log message
        pub message: String,
        /// Process or node name
        pub name: String,
        /// Filename
        pub file: String,
        /// Line number in the file
        pub line: u32,
    }

    impl Message for Log {
        const SCHEMA_NAME: &'static str = "foxglove.Log";
    }
}

/// Every trajectory column at one grid time (the columns of `fit.csv`, in its units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct State {
    /// Time (s).
    pub t_s: f64,
    /// Earth-relative speed (km/s).
    pub v_km_s: f64,
    /// Flight-path angle (rad).
    pub gamma_rad: f64,
    /// Heading, clockwise from north (deg).
    pub psi_deg: f64,
    /// Altitude above the model sphere (km).
    pub alt_km: f64,
    /// Downrange (km).
    pub s_km: f64,
    /// North displacement (km).
    pub n_km: f64,
    /// East displacement (km).
    pub e_km: f64,
    /// Geocentric latitude (deg).
    pub lat_deg: f64,
    /// Longitude (deg).
    pub lon_deg: f64,
    /// Dynamic pressure (Pa).
    pub q_pa: f64,
    /// Aerodynamic load (g).
    pub load_g: f64,
    /// Lift coefficient of the segment.
    pub cl: f64,
    /// Drag coefficient of the segment.
    pub cd: f64,
    /// Stagnation-point heat flux (W/m²).
    pub heat_w_m2: f64,
    /// Mach number.
    pub mach: f64,
    /// The bank flown (deg; `trajectory_csv`'s `bank_deg`). Logs written before
    /// the column existed read as 0.
    #[serde(default)]
    pub bank_deg: f64,
}

impl Message for State {
    const SCHEMA_NAME: &'static str = "reentry.State";
}

/// The fitted air where the fitted flight is at one grid time (`fit::air`): the
/// density factor rho/rho_model = exp(delta(h)) with its 1-sigma band, and the
/// prior's band.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AirFactor {
    /// Time (s).
    pub t_s: f64,
    /// Air altitude of the fitted flight (km, above the model's altitude datum).
    pub alt_km: f64,
    /// rho/rho_model.
    pub factor: f64,
    /// exp(delta − sigma), the fit's 1-sigma band's low end; null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub factor_lo_1sigma: Option<f64>,
    /// exp(delta + sigma); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub factor_hi_1sigma: Option<f64>,
    /// exp(−sigma_prior), the prior's band's low end.
    pub prior_lo_1sigma: f64,
    /// exp(+sigma_prior).
    pub prior_hi_1sigma: f64,
}

impl Message for AirFactor {
    const SCHEMA_NAME: &'static str = "reentry.AirFactor";
}

/// The fitted aerodynamics where the fitted flight is at one grid time
/// (`fit::aero`): its Mach number and the Mach correction's factors of L/D and
/// CD, the L/D factor's 1-sigma band.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AeroFactor {
    /// Time (s).
    pub t_s: f64,
    /// Mach number of the fitted flight.
    pub mach: f64,
    /// (L/D) / (L/D)_segment = exp(l).
    pub lift_to_drag_factor: f64,
    /// exp(l − sigma); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub lift_to_drag_lo_1sigma: Option<f64>,
    /// exp(l + sigma); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub lift_to_drag_hi_1sigma: Option<f64>,
    /// CD / CD_segment = exp(d).
    pub cd_factor: f64,
}

impl Message for AeroFactor {
    const SCHEMA_NAME: &'static str = "reentry.AeroFactor";
}

/// The fitted bank where the fitted flight is at one grid time (`--bank free`):
/// the segment's bank and |L/D| in force, the bank's 95 % band (±1.96 sigma).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Bank {
    /// Time (s).
    pub t_s: f64,
    /// The segment's bank (deg; docs/model.md, "Bank").
    pub bank_deg: f64,
    /// bank − 1.96 sigma (deg); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub bank_lo_95_deg: Option<f64>,
    /// bank + 1.96 sigma (deg); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub bank_hi_95_deg: Option<f64>,
    /// The segment's |L/D|.
    pub lift_to_drag: f64,
}

impl Message for Bank {
    const SCHEMA_NAME: &'static str = "reentry.Bank";
}

/// One radar measurement of a track point (WGS-84 site; degrees, km, km/s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RadarMeasurement {
    /// Site geodetic latitude (deg).
    pub site_lat_deg: f64,
    /// Site longitude (deg).
    pub site_lon_deg: f64,
    /// Site height above the ellipsoid (km).
    pub site_alt_km: f64,
    /// Slant range (km); null for an angles-only (optical) observation.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub range_km: Option<f64>,
    /// Azimuth, clockwise from the site's geodetic north (deg).
    pub az_deg: f64,
    /// Elevation above the site's horizontal plane (deg).
    pub el_deg: f64,
    /// Range rate (km/s); null when the point has none.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub range_rate_km_s: Option<f64>,
    /// 1-sigma of the range (km); null when unbounded (the row is not fitted).
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub sigma_range_km: Option<f64>,
    /// 1-sigma of the azimuth (deg); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub sigma_az_deg: Option<f64>,
    /// 1-sigma of the elevation (deg); null when unbounded.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub sigma_el_deg: Option<f64>,
    /// 1-sigma of the range rate (km/s); null when unbounded or not measured.
    #[serde(deserialize_with = "present")]
    #[schemars(with = "Nullable<f64>")]
    pub sigma_range_rate_km_s: Option<f64>,
}

impl Message for RadarMeasurement {
    const SCHEMA_NAME: &'static str = "reentry.RadarMeasurement";
}

/// The residuals of one observation, observed − model: the position's (north,
/// east, up; for a radar point, of the position its measurement implies) and the
/// normalized ones (residual / sigma) of a position track (`north_norm`...) or of a
/// radar track's measurements (`range_norm`...). The normalized axes of the other
/// kind of track are left out, as is a radar point's unmeasured range rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Residual {
    /// Observation time (s).
    pub t_s: f64,
    /// North (km).
    pub north_km: f64,
    /// East (km).
    pub east_km: f64,
    /// Up (km).
    pub up_km: f64,
    /// North / sigma (position track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub north_norm: Option<f64>,
    /// East / sigma (position track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub east_norm: Option<f64>,
    /// Up / sigma (position track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up_norm: Option<f64>,
    /// Range / sigma (radar track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_norm: Option<f64>,
    /// Azimuth / sigma (radar track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub az_norm: Option<f64>,
    /// Elevation / sigma (radar track).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub el_norm: Option<f64>,
    /// Range rate / sigma (radar track, where range rate is measured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_rate_norm: Option<f64>,
    /// Whether the fit left the point out as an outlier.
    #[serde(deserialize_with = "bool_or_flag")]
    #[schemars(with = "bool")]
    pub edited: bool,
}

impl Message for Residual {
    const SCHEMA_NAME: &'static str = "reentry.Residual";
}

/// A bool, or (as logs of the previous version wrote `edited`) the number 0 or 1.
fn bool_or_flag<'de, D: Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Flag {
        Bool(bool),
        Number(f64),
    }
    match Flag::deserialize(d)? {
        Flag::Bool(b) => Ok(b),
        Flag::Number(x) if x == 0.0 || x == 1.0 => Ok(x == 1.0),
        Flag::Number(x) => Err(serde::de::Error::custom(format!(
            "{x} is not a flag (true/false, or 0/1)"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_nullable_field_is_an_error_naming_it() {
        let msg = br#"{"site_lat_deg":1,"site_lon_deg":2,"site_alt_km":0,"range_km":900,
            "az_deg":45,"el_deg":5,"sigma_range_km":0.03,"sigma_az_deg":0.02,
            "sigma_el_deg":0.02,"sigma_range_rate_km_s":null}"#;
        let e = decode(&RADAR, 4, 4_000_000_000, msg).unwrap_err();
        assert_eq!(e.index, 4);
        assert_eq!(e.log_time_s, 4.0);
        assert!(e.what.contains("range_rate_km_s"), "{e}");
        assert!(
            e.to_string()
                .starts_with("/track/radar message 4 (log time 4 s): "),
            "{e}"
        );
    }

    #[test]
    fn a_null_where_a_number_is_required_names_the_field_path() {
        let fix = foxglove::LocationFix {
            timestamp: foxglove::Time::from_seconds(1.5),
            frame_id: "sphere".into(),
            latitude: 1.0,
            longitude: 2.0,
            altitude: 3.0,
            position_covariance: [0.0; 9],
            position_covariance_type: foxglove::PositionCovarianceType::Unknown,
            heading: None,
            velocity: Some(foxglove::Vector3 {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            }),
            color: None,
            metadata: Vec::new(),
        };
        let mut v = serde_json::to_value(&fix).unwrap();
        v["velocity"]["y"] = serde_json::Value::Null;
        let e = decode(&OBSERVED, 0, 0, &serde_json::to_vec(&v).unwrap()).unwrap_err();
        assert_eq!(e.field, "velocity.y", "{e}");
        let back: foxglove::LocationFix =
            decode(&OBSERVED, 0, 0, &serde_json::to_vec(&fix).unwrap()).unwrap();
        assert_eq!(back, fix);
        assert_eq!(
            fix.timestamp,
            foxglove::Time {
                sec: 1,
                nsec: 500_000_000
            }
        );
    }

    #[test]
    fn nullable_fields_are_required_and_may_be_null_in_the_schema() {
        let s = schema::<RadarMeasurement>();
        assert_eq!(s["title"], "reentry.RadarMeasurement");
        let required: Vec<&str> = s["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        for f in [
            "range_km",
            "range_rate_km_s",
            "sigma_range_km",
            "sigma_range_rate_km_s",
        ] {
            assert!(required.contains(&f), "{f} not required: {s}");
        }
        assert_eq!(
            s["properties"]["range_rate_km_s"]["type"],
            serde_json::json!(["number", "null"])
        );
        // Null for an angles-only observation (issue 25).
        assert_eq!(
            s["properties"]["range_km"]["type"],
            serde_json::json!(["number", "null"])
        );
    }

    #[test]
    fn enums_convert_by_their_foxglove_numbers() {
        use foxglove::LogLevel;
        for (level, n, _, _) in LogLevel::TABLE {
            assert_eq!(serde_json::to_value(level).unwrap(), serde_json::json!(n));
            let back: LogLevel = serde_json::from_value(serde_json::json!(n)).unwrap();
            assert_eq!(back, *level);
        }
        assert!(serde_json::from_value::<LogLevel>(serde_json::json!(9)).is_err());
    }

    #[test]
    fn an_old_residual_flag_reads_as_a_bool() {
        let old = br#"{"t_s":1,"north_km":0,"east_km":0,"up_km":0,"north_norm":0.5,
            "east_norm":0,"up_norm":0,"edited":1.0}"#;
        let r = decode(&RESIDUALS, 0, 0, old).unwrap();
        assert!(r.edited && r.north_norm == Some(0.5) && r.range_norm.is_none());
        let bad = br#"{"t_s":1,"north_km":0,"east_km":0,"up_km":0,"edited":0.5}"#;
        assert_eq!(decode(&RESIDUALS, 0, 0, bad).unwrap_err().field, "edited");
    }
}
