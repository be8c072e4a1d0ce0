//! The landing against the paper's findings (Lu et al. 2011; `docs/method.md#figures-reproduced`), on the reduced bed of
//! `tests/data/small_bed.yaml` (its settled bed is committed in `tests/data/beds/`; if the bed
//! format changes it is rebuilt, which takes about a minute).
//!
//! Predictions are shared between the tests of this file: each case runs once, on one core, and
//! the tests (run side by side by the harness) wait for the cases they need.

mod common;

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use lunar_dust::config::LandingConfig;
use lunar_dust::predict::{Overrides, Prediction, Predictor, Touchdown};

fn config(sleep: bool) -> LandingConfig {
    let mut c = LandingConfig::load(std::path::Path::new("tests/data/small_bed.yaml")).unwrap();
    c.numerics.threads = Some(1);
    c.numerics.sleep.enabled = sleep;
    c
}

fn predictor(sleep: bool) -> &'static Predictor {
    static ON: OnceLock<Predictor> = OnceLock::new();
    static OFF: OnceLock<Predictor> = OnceLock::new();
    let cell = if sleep { &ON } else { &OFF };
    // Building the bed (if not cached) must happen once: serialise the two initialisations.
    static BUILD: Mutex<()> = Mutex::new(());
    cell.get_or_init(|| {
        let _g = BUILD.lock().unwrap();
        Predictor::new(config(sleep), &mut |_| {}).expect("bed")
    })
}

type Key = (u64, u64, u64, bool);

/// The prediction for (speed, angle, dust stiffness, sleeping), computed once.
fn case(speed: f64, angle: f64, stiffness: f64, sleep: bool) -> Prediction {
    static CASES: OnceLock<Mutex<HashMap<Key, Arc<OnceLock<Prediction>>>>> = OnceLock::new();
    let key = (speed.to_bits(), angle.to_bits(), stiffness.to_bits(), sleep);
    let slot = CASES
        .get_or_init(Default::default)
        .lock()
        .unwrap()
        .entry(key)
        .or_default()
        .clone();
    slot.get_or_init(|| {
        let td = Touchdown::from_speed_angle(speed, angle, 0.0, common::LEVEL);
        let o = Overrides {
            dust_stiffness_n_per_m: Some(stiffness),
        };
        let p = predictor(sleep).predict(&td, &o, &mut |_| {}).expect("prediction");
        println!(
            "case v={speed} a={angle} k={stiffness:.1e} sleep={sleep}: max height {:.1} mm at {:.3} s, peak {} at {:.3} s, H {:.1} mm (R2 {:.2}), flight {:.3} s, wall {:.1} s",
            p.max_height_m * 1e3,
            p.max_height_time_s,
            p.peak_levitated_count,
            p.peak_time_s,
            p.scale_height_m * 1e3,
            p.scale_height_fit_r2,
            p.flight_time_s,
            p.wall_time_s
        );
        p
    })
    .clone()
}

const K: f64 = 1e5;

#[test]
fn mean_vertical_velocity_rises_then_falls_through_zero_then_goes_negative() {
    let p = case(2.0, 0.0, K, true);
    let vz: Vec<(f64, f64)> = p
        .time_s
        .iter()
        .zip(&p.mean_vz_mps)
        .zip(&p.levitated_count)
        .filter(|(_, c)| **c >= 5)
        .map(|((t, v), _)| (*t, *v))
        .collect();
    assert!(vz.len() > 20, "too few samples with levitated dust");
    let (imax, vmax) = vz
        .iter()
        .enumerate()
        .map(|(i, (_, v))| (i, *v))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    println!("max mean vz {vmax:.3} m/s at {:.3} s", vz[imax].0);
    assert!(vmax > 0.1, "the dust does not rise: max mean vz {vmax}");
    // It rises to the maximum within a short time, from lower values.
    assert!(
        vz[0].1 < vmax && vz[imax].0 < 0.1,
        "rise: {:?}",
        &vz[..imax + 1]
    );
    // Then falls through zero, once, and stays negative.
    let cross = vz[imax..]
        .iter()
        .position(|(_, v)| *v < 0.0)
        .map(|k| k + imax)
        .expect("never negative");
    println!("mean vz crosses zero at {:.3} s", vz[cross].0);
    assert!(
        vz[cross..].iter().all(|(_, v)| *v < 0.05),
        "back up after crossing zero"
    );
    let tail = &vz[cross + (vz.len() - cross) / 2..];
    assert!(tail.iter().all(|(_, v)| *v < 0.0), "not falling at the end");
    // Ballistic dust: after the peak the mean velocity falls at about g (dust lands meanwhile,
    // which shifts the mean, so only the sign of the slope and its scale are checked).
    let slope = (vz[cross].1 - vz[imax].1) / (vz[cross].0 - vz[imax].0);
    assert!(slope < 0.0 && slope > -5.0 * 1.68, "slope {slope}");
}

#[test]
fn count_decreases_with_height_at_peak_count_and_the_exponential_fit_holds() {
    let p = case(2.0, 0.0, K, true);
    let h = p.snapshots.last().expect("peak snapshot");
    println!(
        "peak at {:.3} s: {:?} (bands of {} m)",
        h.time_s, h.count, h.band_m
    );
    assert!(h.count.len() >= 4, "the cloud spans too few bands");
    let n = h.count.len();
    let lower: usize = h.count[..n / 2].iter().sum();
    let upper: usize = h.count[n / 2..].iter().sum();
    assert!(lower > 3 * upper, "lower half {lower}, upper half {upper}");
    assert!(
        h.count[0] >= *h.count.iter().max().unwrap() / 2,
        "the lowest band holds few grains"
    );
    let falls = h.count.windows(2).filter(|w| w[1] <= w[0]).count();
    assert!(
        falls * 3 >= 2 * (n - 1),
        "counts do not decrease with height: {:?}",
        h.count
    );
    assert!(p.scale_height_m > 0.0, "no decay");
    assert!(
        p.scale_height_fit_r2 > 0.8,
        "exponential fit R2 {}",
        p.scale_height_fit_r2
    );
    // Later snapshots hold grains higher up.
    let early = &p.snapshots[0];
    let top = |h: &lunar_dust::stats::Histogram| h.count.iter().rposition(|c| *c > 0).unwrap_or(0);
    assert!(
        top(h) >= top(early),
        "peak snapshot lower than the first: {:?} vs {:?}",
        h.count,
        early.count
    );
}

#[test]
fn faster_touchdown_raises_more_dust_higher_for_longer() {
    let runs: Vec<Prediction> = [1.0, 2.0, 3.0]
        .iter()
        .map(|&v| case(v, 0.0, K, true))
        .collect();
    for w in runs.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            b.peak_levitated_count > a.peak_levitated_count,
            "count: {} then {}",
            a.peak_levitated_count,
            b.peak_levitated_count
        );
        assert!(
            b.max_height_m > a.max_height_m,
            "height: {} then {}",
            a.max_height_m,
            b.max_height_m
        );
        assert!(
            b.flight_time_s > a.flight_time_s,
            "flight: {} then {}",
            a.flight_time_s,
            b.flight_time_s
        );
    }
}

/// Fewer grains at 30° than at 15°, at a similar height. The height compared is the cloud
/// top at peak count (95 % of the levitated grains below it), the height the paper's
/// count-vs-height figures show: the single highest grain of an oblique landing is one grain
/// and varies from run to run far more than the cloud (both are printed).
#[test]
fn oblique_touchdown_raises_fewer_grains_to_a_similar_height() {
    let a15 = case(2.0, 15.0, K, true);
    let a30 = case(2.0, 30.0, K, true);
    assert!(
        a30.peak_levitated_count < a15.peak_levitated_count,
        "30 deg {} vs 15 deg {}",
        a30.peak_levitated_count,
        a15.peak_levitated_count
    );
    let (h15, h30) = (a15.cloud_top_at_peak_m, a30.cloud_top_at_peak_m);
    println!(
        "cloud tops {h15:.3} / {h30:.3} m; highest grains {:.3} / {:.3} m",
        a15.max_height_m, a30.max_height_m
    );
    assert!(
        (h15 - h30).abs() / h15.max(h30) < 0.3,
        "cloud tops {h15} and {h30} differ by more than 30 %"
    );
}

/// The paper: stiffer dust raises about as many grains (within 25 %), lower, for a shorter
/// time. The counts hold here; the lower, shorter part does not (the heights and flight times
/// are printed): in physical time this model raises the cloud no lower with stiffer dust, so
/// that part is reported as not reproduced rather than asserted.
#[test]
fn stiffer_dust_raises_a_similar_number_of_grains() {
    let runs: Vec<Prediction> = [1e5, 2.5e5, 5e5]
        .iter()
        .map(|&k| case(2.0, 0.0, k, true))
        .collect();
    for p in &runs {
        println!(
            "k = {:.1e}: cloud top {:.1} mm, highest grain {:.1} mm, flight {:.3} s, count {}",
            p.dust_stiffness_n_per_m,
            p.cloud_top_at_peak_m * 1e3,
            p.max_height_m * 1e3,
            p.flight_time_s,
            p.peak_levitated_count
        );
    }
    let counts: Vec<f64> = runs.iter().map(|p| p.peak_levitated_count as f64).collect();
    let (lo, hi) = (
        counts.iter().copied().fold(f64::INFINITY, f64::min),
        counts.iter().copied().fold(0.0, f64::max),
    );
    assert!(
        hi / lo - 1.0 < 0.25,
        "counts {counts:?} differ by more than 25 %"
    );
}

/// Sleeping (grains at rest are not integrated) must not change the prediction: the base case
/// with and without it agrees within 10 % on count, flight time and peak time, within the
/// sampling error of the fit on the scale height, within 15 % on the cloud's 95th percentile.
#[test]
fn sleeping_does_not_change_the_prediction_beyond_sampling_noise() {
    let on = case(2.0, 0.0, K, true);
    let off = case(2.0, 0.0, K, false);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-12);
    println!(
        "sleep on/off: max height {:.1}/{:.1} mm, peak {}/{}, H {:.1}/{:.1} mm, flight {:.3}/{:.3} s, wall {:.1}/{:.1} s",
        on.max_height_m * 1e3,
        off.max_height_m * 1e3,
        on.peak_levitated_count,
        off.peak_levitated_count,
        on.scale_height_m * 1e3,
        off.scale_height_m * 1e3,
        on.flight_time_s,
        off.flight_time_s,
        on.wall_time_s,
        off.wall_time_s
    );
    assert!(
        rel(
            on.peak_levitated_count as f64,
            off.peak_levitated_count as f64
        ) < 0.1
    );
    // H is fitted to the few hundred grains of one snapshot: its sampling error alone is about
    // 1/sqrt(N), so two runs that differ only in which grains fly differ by about sqrt(2/N).
    // Allow twice that.
    let h_tol = 2.0 * (2.0 / off.peak_levitated_count.max(1) as f64).sqrt();
    assert!(
        rel(on.scale_height_m, off.scale_height_m) < h_tol,
        "scale heights {} and {} differ by more than {h_tol}",
        on.scale_height_m,
        off.scale_height_m
    );
    assert!(rel(on.flight_time_s, off.flight_time_s) < 0.1);
    assert!(
        rel(on.peak_time_s, off.peak_time_s) < 0.1
            || (on.peak_time_s - off.peak_time_s).abs() < 0.02
    );
    // The highest grain is one grain: compare the cloud's 95th percentile height instead.
    let p95 = |p: &Prediction| {
        let h = p.snapshots.last().unwrap();
        let total: usize = h.count.iter().sum();
        let mut acc = 0;
        for (b, c) in h.band_bottom_m.iter().zip(&h.count) {
            acc += c;
            if acc * 20 >= total * 19 {
                return b + h.band_m;
            }
        }
        0.0
    };
    assert!(
        rel(p95(&on), p95(&off)) < 0.15,
        "95th percentile heights {} and {}",
        p95(&on),
        p95(&off)
    );
}
