//! Robust fitting (issue 6): 1 % gross outliers, 5 km off, do not change the
//! detected maneuvers; the fit names the points it edited out; a clean track loses
//! no point.

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reentry_fit::fit::{fit, FitOptions, FitResult};
use reentry_fit::scenario::Scenario;
use reentry_fit::track::Track;

use common::scenario;

fn track(s: &Scenario, seed: u64) -> Track {
    common::track(&s.fly().unwrap(), 1.0, 0.05, seed)
}

/// Moves 1 % of the points (chosen with `seed`) 5 km in a random direction; returns
/// their indices, sorted.
fn corrupt(t: &mut Track, seed: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let n = t.points.len();
    let mut picked: Vec<usize> = Vec::new();
    while picked.len() < n / 100 {
        let i = rng.random_range(0..n);
        if !picked.contains(&i) {
            picked.push(i);
        }
    }
    picked.sort_unstable();
    for &i in &picked {
        let p = &mut t.points[i];
        let u: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt().max(1e-3);
        let d = u.map(|x| 5.0 * x / norm);
        let r = 6378.0 + p.alt_km;
        p.lat_rad += d[0] / r;
        p.lon_rad += d[1] / (r * p.lat_rad.cos());
        p.alt_km += d[2];
    }
    picked
}

fn options(s: &Scenario) -> FitOptions {
    FitOptions {
        heading: s.propagator.heading_rate,
        ..FitOptions::default()
    }
}

fn edited(r: &FitResult) -> Vec<usize> {
    r.residuals.edited.iter().map(|e| e.index).collect()
}

#[test]
fn one_percent_gross_outliers_change_no_maneuver() {
    let s = scenario("thesis-marv");
    for seed in 1..=5 {
        let clean = track(&s, seed);
        let mut dirty = clean.clone();
        let planted = corrupt(&mut dirty, seed);
        let a = fit(&clean, &options(&s)).unwrap();
        let b = fit(&dirty, &options(&s)).unwrap();
        assert!(a.converged() && b.converged(), "seed {seed}");
        assert!(
            edited(&a).is_empty(),
            "seed {seed}: clean track edited {:?}",
            edited(&a)
        );
        // Every planted outlier is edited out, and nothing else.
        let got = edited(&b);
        let missed: Vec<_> = planted.iter().filter(|i| !got.contains(i)).collect();
        let extra: Vec<_> = got.iter().filter(|i| !planted.contains(i)).collect();
        assert!(missed.is_empty(), "seed {seed}: outliers kept {missed:?}");
        assert!(
            extra.is_empty(),
            "seed {seed}: good points edited {extra:?}"
        );
        // The same maneuvers, at the same times within their sigmas.
        assert_eq!(
            a.params.switches_s().len(),
            b.params.switches_s().len(),
            "seed {seed}: {:?} vs {:?}",
            a.params.switches_s(),
            b.params.switches_s()
        );
        for (k, (&ta, &tb)) in a
            .params
            .switches_s()
            .iter()
            .zip(b.params.switches_s())
            .enumerate()
        {
            let sig = a.sigma_of(a.params.col_switch(k));
            assert!(
                (ta - tb).abs() <= sig + 0.05,
                "seed {seed}: switch {k}: {ta} vs {tb} (sigma {sig})"
            );
        }
        for (j, (x, y)) in a
            .params
            .schedule
            .segments
            .iter()
            .zip(&b.params.schedule.segments)
            .enumerate()
        {
            let rel = x.lift_to_drag() / y.lift_to_drag() - 1.0;
            assert!(
                rel.abs() < 1e-3,
                "seed {seed}: segment {j} L/D differs by {rel}"
            );
        }
        // The fit's sigma is not inflated by the outliers either.
        assert!(
            (b.chi2_reduced() - 1.0).abs() < 0.1,
            "seed {seed}: {}",
            b.chi2_reduced()
        );
        eprintln!(
            "seed {seed}: {} planted, {} edited, switches {:?}",
            planted.len(),
            got.len(),
            b.params.switches_s()
        );
    }
}

/// Without editing, the same outliers would wreck the fit: the test above is not
/// passing because 5 km is harmless. (Estimated sigma, no file sigmas: the usual
/// case of a track without uncertainties.)
#[test]
fn outliers_are_what_the_editing_removes() {
    let s = scenario("thesis-constant");
    let mut t = track(&s, 11);
    for p in &mut t.points {
        p.sigma_h_km = None;
        p.sigma_v_km = None;
    }
    let planted = corrupt(&mut t, 11);
    let r = fit(&t, &options(&s)).unwrap();
    assert!(r.converged());
    assert_eq!(edited(&r), planted);
    assert!(
        r.params.switches_s().is_empty(),
        "{:?}",
        r.params.switches_s()
    );
    // Sigma estimated from the kept points: the true 0.05 km within 5 %, where the
    // same residuals with the 14 outliers (5 km off among 1413 points) kept would
    // make it about 0.29 km.
    let est = r.goodness.sigma_estimate_km.unwrap();
    assert!((est / 0.05 - 1.0).abs() < 0.05, "sigma estimate {est}");
    let all: f64 = r.residuals.km.iter().flatten().map(|v| v * v).sum();
    let with_outliers = (all / (3 * r.residuals.km.len() - r.free.len()) as f64).sqrt();
    eprintln!("sigma estimate {est} km; with the outliers kept {with_outliers} km");
    assert!(
        (0.27..0.31).contains(&with_outliers),
        "with the outliers {with_outliers} km"
    );
    for e in &r.residuals.edited {
        assert!(e.score > reentry_fit::fit::editing::THRESHOLD_SIGMA);
    }
}

/// Clean tracks over many seeds: no point edited, no maneuver (editing must not
/// create structure either).
#[test]
fn clean_tracks_lose_no_point() {
    let s = scenario("thesis-constant");
    let mut edits = 0;
    for seed in 100..110 {
        let r = fit(&track(&s, seed), &options(&s)).unwrap();
        edits += r.residuals.edited.len();
        assert!(r.params.switches_s().is_empty(), "seed {seed}");
    }
    assert_eq!(edits, 0, "{edits} clean points edited over 10 tracks");
}

/// An outlier among the last points of the first window (t = 148 s of a 150-s
/// window), where the neighbours lie on one side only, is edited there and then: it
/// must not seed a false switch that a later window drags to the true one (whose
/// detection statistic it would then carry).
#[test]
fn an_outlier_at_a_window_end_seeds_no_false_switch() {
    let s = scenario("thesis-marv");
    let mut t = track(&s, 1);
    // Four points moved ~5 km in the first window, the last 2 s before its end (as
    // a reviewer's corrupted fixture had them: degrees and km).
    for (i, dlat, dlon, dh) in [
        (76, 0.029838, 0.037918, -2.5),
        (98, -0.00143, 0.051059, 2.5),
        (118, 0.003091, -0.051292, 2.5),
        (148, -0.026036, -0.042305, -2.5),
    ] {
        let p = &mut t.points[i];
        p.lat_rad += f64::to_radians(dlat);
        p.lon_rad += f64::to_radians(dlon);
        p.alt_km += dh;
    }
    let r = fit(&t, &options(&s)).unwrap();
    assert!(edited(&r).contains(&148), "{:?}", edited(&r));
    assert_eq!(
        r.params.switches_s().len(),
        3,
        "{:?}",
        r.params.switches_s()
    );
    let first = r.detections[0].expect("detected, not given");
    assert!(
        (first.scan_t_s - 400.0).abs() < 10.0,
        "the first switch was found at {} s (window end {} s)",
        first.scan_t_s,
        first.window_end_s
    );
}
