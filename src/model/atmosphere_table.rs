//! A tabulated atmosphere (docs/model.md, "Table atmospheres"): density (and
//! optionally temperature) at given altitudes, for example an NRLMSIS 2.0 profile.
//!
//! ln(rho) is interpolated by a natural cubic spline in altitude (C², so the density
//! slope the variational equations need is continuous), and continued outside the
//! table as a straight line in ln(rho) with the spline's end slope: above the top, an
//! exponential with the last scale height; below the bottom likewise. Temperature,
//! when given, is interpolated linearly (clamped at the ends); it sets the speed of
//! sound, sqrt(gamma R T / M0), for the Mach number.
//!

use super::spline::NaturalSpline;

/// Ratio of specific heats of air, gamma (US76 eq. 50).
pub const GAMMA_AIR: f64 = 1.4;
/// Specific gas constant of air at sea-level composition, R* / M0 (J/(kg K)), from
/// US76's R* = 8314.32 J/(kmol K) and M0 = 28.9644 kg/kmol.
pub const R_AIR_J_KG_K: f64 = 8314.32 / 28.9644;

/// Fewest rows a table may have.
pub const MIN_ROWS: usize = 4;

/// A bad table: which row (0-based among the data rows) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct TableError {
    /// Data row (0-based) the problem is on.
    pub row: usize,
    /// Which column (`alt_km`, `density_kg_m3`, `temperature_k`), if one.
    pub column: Option<&'static str>,
    /// What is wrong.
    pub message: String,
}

/// Where a table's numbers come from: what its prior may assume of it
/// (`fit::density_prior::default_sigma_ln`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TableOrigin {
    /// A file the user gave (a standard, a model run, a sounding).
    #[default]
    File,
    /// A climatology at the track's date and place (`crate::climatology`).
    Climatology,
}

/// A tabulated atmosphere, ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct AtmosphereTable {
    /// Where it came from (a file name and its first comment line), for reports.
    pub label: String,
    /// What made its numbers.
    pub origin: TableOrigin,
    /// ln(rho) against altitude (km).
    ln_rho: NaturalSpline,
    temperature_k: Option<Vec<f64>>,
}

impl AtmosphereTable {
    /// Builds the table from its columns, checking them: at least [`MIN_ROWS`] rows,
    /// altitudes finite and strictly increasing, densities and temperatures finite
    /// and positive.
    pub fn new(
        label: String,
        alt_km: Vec<f64>,
        density_kg_m3: Vec<f64>,
        temperature_k: Option<Vec<f64>>,
    ) -> Result<Self, TableError> {
        let n = alt_km.len();
        if n < MIN_ROWS {
            return Err(TableError {
                row: n.saturating_sub(1),
                column: None,
                message: format!("a table atmosphere needs at least {MIN_ROWS} rows (it has {n})"),
            });
        }
        for i in 0..n {
            if !alt_km[i].is_finite() {
                return Err(bad(i, "alt_km", "is not a finite number"));
            }
            if i > 0 && alt_km[i] <= alt_km[i - 1] {
                return Err(bad(
                    i,
                    "alt_km",
                    &format!(
                        "altitudes must increase strictly ({} after {})",
                        alt_km[i],
                        alt_km[i - 1]
                    ),
                ));
            }
            if !(density_kg_m3[i].is_finite() && density_kg_m3[i] > 0.0) {
                return Err(bad(i, "density_kg_m3", "must be a positive number"));
            }
            if let Some(t) = &temperature_k {
                if !(t[i].is_finite() && t[i] > 0.0) {
                    return Err(bad(i, "temperature_k", "must be a positive number"));
                }
            }
        }
        let ln_rho: Vec<f64> = density_kg_m3.iter().map(|r| r.ln()).collect();
        Ok(AtmosphereTable {
            label,
            origin: TableOrigin::File,
            ln_rho: NaturalSpline::new(alt_km, ln_rho),
            temperature_k,
        })
    }

    /// The same table, made by `origin`.
    pub fn with_origin(self, origin: TableOrigin) -> Self {
        AtmosphereTable { origin, ..self }
    }

    /// Lowest and highest tabulated altitudes (km).
    pub fn span_km(&self) -> (f64, f64) {
        self.ln_rho.span()
    }

    /// Whether the table gives temperatures.
    pub fn has_temperature(&self) -> bool {
        self.temperature_k.is_some()
    }

    /// ln(rho) (rho in kg/m³) and its altitude derivative (1/km) at `alt_km`.
    #[inline]
    pub fn ln_density_and_slope(&self, alt_km: f64) -> (f64, f64) {
        self.ln_rho.eval_extended(alt_km)
    }

    /// Density (kg/m³) at `alt_km`.
    #[inline]
    pub fn density_kg_m3(&self, alt_km: f64) -> f64 {
        self.ln_density_and_slope(alt_km).0.exp()
    }

    /// Temperature (K) at `alt_km`, linear between rows and clamped at the ends;
    /// None when the table gives none.
    pub fn temperature_k(&self, alt_km: f64) -> Option<f64> {
        let t = self.temperature_k.as_ref()?;
        let (lo, hi) = self.span_km();
        let h = alt_km.clamp(lo, hi);
        let i = self.ln_rho.interval(h);
        let x = self.ln_rho.knots();
        let w = (h - x[i]) / (x[i + 1] - x[i]);
        Some(t[i] + w * (t[i + 1] - t[i]))
    }

    /// Speed of sound (m/s) at `alt_km` from the table's temperature,
    /// sqrt(gamma R T / M0); None when the table gives no temperature.
    pub fn speed_of_sound_m_s(&self, alt_km: f64) -> Option<f64> {
        self.temperature_k(alt_km)
            .map(|t| (GAMMA_AIR * R_AIR_J_KG_K * t).sqrt())
    }
}

fn bad(row: usize, column: &'static str, what: &str) -> TableError {
    TableError {
        row,
        column: Some(column),
        message: format!("{column} {what}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exponential_table(h_step: f64) -> AtmosphereTable {
        let alt: Vec<f64> = (0..=40).map(|i| i as f64 * h_step).collect();
        let rho: Vec<f64> = alt.iter().map(|h| 1.2 * (-h / 7.0_f64).exp()).collect();
        AtmosphereTable::new("test".into(), alt, rho, None).unwrap()
    }

    /// An exponential atmosphere tabulated is reproduced exactly (ln rho is linear,
    /// which a natural cubic spline interpolates without error), and so is its
    /// slope, inside and outside the table.
    #[test]
    fn a_tabulated_exponential_is_exact() {
        let t = exponential_table(2.5);
        for h in [-3.0, 0.0, 1.3, 49.99, 50.0, 77.7, 100.0, 140.0] {
            let (ln_rho, slope) = t.ln_density_and_slope(h);
            assert!((ln_rho - (1.2f64.ln() - h / 7.0)).abs() < 1e-12, "{h}");
            assert!((slope + 1.0 / 7.0).abs() < 1e-12, "{h}");
        }
    }

    /// The slope is the derivative of the value (differences), and both are
    /// continuous at the knots, on a curved profile.
    #[test]
    fn slope_is_the_derivative_and_continuous() {
        let alt: Vec<f64> = (0..30)
            .map(|i| 3.0 * i as f64 + 0.1 * (i * i) as f64)
            .collect();
        let rho: Vec<f64> = alt
            .iter()
            .map(|h| (-(h / 7.0) - 0.002 * h * h + 0.3 * (h / 9.0).sin()).exp())
            .collect();
        let t = AtmosphereTable::new("curved".into(), alt.clone(), rho, None).unwrap();
        for (k, &h) in alt.iter().enumerate().take(alt.len() - 1).skip(1) {
            let (a, sa) = t.ln_density_and_slope(h - 1e-9);
            let (b, sb) = t.ln_density_and_slope(h + 1e-9);
            assert!((a - b).abs() < 1e-8 && (sa - sb).abs() < 1e-6, "knot {k}");
        }
        for i in 0..200 {
            let h = 0.5 + i as f64 * 0.77;
            let step = 1e-5;
            let fd = (t.ln_density_and_slope(h + step).0 - t.ln_density_and_slope(h - step).0)
                / (2.0 * step);
            let (_, s) = t.ln_density_and_slope(h);
            assert!((fd - s).abs() < 1e-6, "h {h}: {fd} vs {s}");
        }
    }

    #[test]
    fn bad_tables_are_refused_naming_the_row() {
        let e = AtmosphereTable::new("x".into(), vec![0.0, 1.0, 1.0, 2.0], vec![1.0; 4], None)
            .unwrap_err();
        assert_eq!((e.row, e.column), (2, Some("alt_km")));
        let e = AtmosphereTable::new(
            "x".into(),
            vec![0.0, 1.0, 2.0, 3.0],
            vec![1.0, 0.5, 0.0, 0.1],
            None,
        )
        .unwrap_err();
        assert_eq!((e.row, e.column), (2, Some("density_kg_m3")));
        assert!(AtmosphereTable::new("x".into(), vec![0.0, 1.0, 2.0], vec![1.0; 3], None).is_err());
        let e = AtmosphereTable::new(
            "x".into(),
            vec![0.0, 1.0, 2.0, 3.0],
            vec![1.0; 4],
            Some(vec![280.0, -1.0, 270.0, 260.0]),
        )
        .unwrap_err();
        assert_eq!((e.row, e.column), (1, Some("temperature_k")));
    }

    #[test]
    fn speed_of_sound_from_the_temperature() {
        let t = AtmosphereTable::new(
            "x".into(),
            vec![0.0, 1.0, 2.0, 3.0],
            vec![1.2, 1.1, 1.0, 0.9],
            Some(vec![288.15, 281.65, 275.15, 268.65]),
        )
        .unwrap();
        // US76 at sea level: 340.294 m/s.
        assert!((t.speed_of_sound_m_s(0.0).unwrap() - 340.294).abs() < 1e-3);
        assert!((t.temperature_k(1.5).unwrap() - 278.4).abs() < 1e-9);
    }
}
