//! The ensemble's streamed statistics against two-pass statistics computed
//! here from the sampled paths (sample_paths = paths, so every value that
//! entered a moment is in the paths table).
//!
//! Quantiles: the documented bound (stats/quantiles.rs) is
//! |est - x_(k)| <= accuracy |x_(k) - c|, k = floor(q (n - 1)), with c the
//! per-cell reference: the median of the first 64 paths at that (t, variable);
//! a value the first 64 paths repeat exactly is an atom and comes out exact.

use crate::common;
use common::*;
use std::collections::HashMap;
use stochpore_core::Scene;
use stochpore_core::ensemble::{Tables, quantile_column};
use stochpore_core::scene::{Collapsed, Loading, Noise, Spatial, Times};

const PATHS: u64 = 300;
const LEAF: usize = 64;
const QUANTILES: [f64; 7] = [0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99];

/// iso-bench with no yield and no load: a noise-driven, nearly linear
/// (Ornstein-Uhlenbeck-like in v) case; a spreads by ~1% of a0 in 1 ns.
fn noise_only(accuracy: f64) -> Scene {
    let mut s = builtin("iso-bench");
    s.material.y = Some(0.0);
    s.loading = Loading::Step { p: 0.0 }.into();
    s.noise = Noise::Constant {
        sigma0: 1.0e3,
        spatial: Spatial::Uniform,
    }
    .into();
    s.output.t_end = 1.0e-9;
    s.output.times = Times::Count(21);
    s.output.variables = ALL_VARS.to_vec();
    s.output.quantiles = QUANTILES.to_vec();
    s.output.quantile_accuracy = accuracy;
    s.output.sample_paths = PATHS;
    s
}

/// Sampled values per (t bits, variable), in path order.
fn samples(t: &Tables) -> HashMap<(u64, String), Vec<(u64, f64)>> {
    let mut m: HashMap<(u64, String), Vec<(u64, f64)>> = HashMap::new();
    let (ids, ts, vars, vals) = (
        u64s(&t.paths, "path"),
        f64s(&t.paths, "t"),
        strs(&t.paths, "variable"),
        f64s(&t.paths, "value"),
    );
    for i in 0..ids.len() {
        m.entry((ts[i].to_bits(), vars[i].clone()))
            .or_default()
            .push((ids[i], vals[i]));
    }
    for v in m.values_mut() {
        assert!(v.windows(2).all(|w| w[0].0 < w[1].0), "paths out of order");
    }
    m
}

struct TwoPass {
    n: usize,
    mean: f64,
    std: f64,
    skew: f64,
    kurt: f64,
    min: f64,
    max: f64,
}

fn two_pass(xs: &[f64]) -> TwoPass {
    let n = xs.len() as f64;
    // Shifted by the first value (exact for nearby values, Sterbenz), so that
    // a constant sample has exactly its value as mean and zero spread.
    let x0 = xs[0];
    let mean = x0 + xs.iter().map(|x| x - x0).sum::<f64>() / n;
    let c = |k: i32| xs.iter().map(|x| (x - mean).powi(k)).sum::<f64>();
    let (m2, m3, m4) = (c(2), c(3), c(4));
    let (skew, kurt) = if m2 > 0.0 {
        (n.sqrt() * m3 / m2.powf(1.5), n * m4 / (m2 * m2) - 3.0)
    } else {
        (f64::NAN, f64::NAN)
    };
    TwoPass {
        n: xs.len(),
        mean,
        std: (m2 / (n - 1.0)).sqrt(),
        skew,
        kurt,
        min: xs.iter().copied().fold(f64::INFINITY, f64::min),
        max: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    }
}

fn close(what: &str, got: f64, want: f64, scale: f64) {
    if want.is_nan() {
        assert!(got.is_nan(), "{what}: {got:e}, two-pass gives NaN");
        return;
    }
    assert!(
        (got - want).abs() <= 1e-9 * scale,
        "{what}: {got:e} vs two-pass {want:e} (scale {scale:e})"
    );
}

/// Compare every row of the moments table with the samples; returns how many
/// quantile cells had a non-zero bound (so the check was not vacuous).
fn check_against_samples(t: &Tables, accuracy: f64, quantiles: &[f64]) -> usize {
    let by_cell = samples(t);
    let m = &t.moments;
    let (ts, vars, ns) = (f64s(m, "t"), strs(m, "variable"), u64s(m, "n"));
    let col = |c: &str| f64s(m, c);
    let (mean, std, sem, skew, kurt, lo, hi) = (
        col("mean"),
        col("std"),
        col("sem"),
        col("skew"),
        col("kurt"),
        col("min"),
        col("max"),
    );
    let mut nontrivial = 0;
    for i in 0..m.rows() {
        let what = format!("t = {:e}, {}", ts[i], vars[i]);
        let cell = &by_cell[&(ts[i].to_bits(), vars[i].clone())];
        let xs: Vec<f64> = cell.iter().map(|s| s.1).collect();
        let r = two_pass(&xs);
        assert_eq!(ns[i] as usize, r.n, "{what}: n");
        close(
            &format!("{what} mean"),
            mean[i],
            r.mean,
            r.mean.abs() + r.std,
        );
        close(&format!("{what} std"), std[i], r.std, r.std);
        close(
            &format!("{what} sem"),
            sem[i],
            r.std / (r.n as f64).sqrt(),
            r.std,
        );
        close(
            &format!("{what} skew"),
            skew[i],
            r.skew,
            r.skew.abs().max(1.0),
        );
        close(
            &format!("{what} kurt"),
            kurt[i],
            r.kurt,
            r.kurt.abs().max(1.0),
        );
        assert_eq!(lo[i].to_bits(), r.min.to_bits(), "{what}: min");
        assert_eq!(hi[i].to_bits(), r.max.to_bits(), "{what}: max");

        // Reference: the median of the first leaf of paths (0..64) at this cell.
        let first: Vec<f64> = cell
            .iter()
            .filter(|s| s.0 < LEAF as u64)
            .map(|s| s.1)
            .collect();
        // (An empty first leaf, all dropped, has reference 0.)
        let mut first_sorted = first.clone();
        first_sorted.sort_by(f64::total_cmp);
        let c = if first.is_empty() {
            0.0
        } else {
            first_sorted[first_sorted.len() / 2]
        };
        let repeated = |x: f64| first.iter().filter(|&&y| y == x).count() >= 2;
        let mut sorted = xs.clone();
        sorted.sort_by(f64::total_cmp);
        for &q in quantiles {
            let est = col(&quantile_column(q))[i];
            let k = (q * (r.n - 1) as f64).floor() as usize;
            let exact = sorted[k];
            // Slack for the reference's own rounding (the engine's streamed
            // mean vs this sum) and for adding it back: a few ulps.
            let slack = 8.0 * f64::EPSILON * (c.abs() + exact.abs());
            if repeated(exact) {
                assert_eq!(
                    est.to_bits(),
                    exact.to_bits(),
                    "{what} q = {q}: atom {exact:e} not exact"
                );
                continue;
            }
            let bound = accuracy * (exact - c).abs();
            if bound > slack {
                nontrivial += 1;
            }
            assert!(
                (est - exact).abs() <= bound + slack,
                "{what} q = {q}: {est:e} vs x_({k}) = {exact:e}: error {:e} > bound {bound:e} \
                 (reference {c:e})",
                (est - exact).abs()
            );
            assert!(
                r.min <= est && est <= r.max,
                "{what} q = {q}: {est:e} outside [min, max]"
            );
        }
    }
    nontrivial
}

#[test]
fn noise_only_moments_and_quantiles_match_the_samples() {
    for accuracy in [0.005, 0.05] {
        let scene = noise_only(accuracy);
        let pl = plan(&scene, Some(PATHS), Some(11), Some(128));
        assert_eq!(pl.sample_paths, PATHS);
        let t = run(&pl, 2);
        assert_eq!(t.paths.rows() as u64, PATHS * t.moments.rows() as u64);
        // Non-trivial statistics: no path collapses, the radius spreads.
        assert!(u64s(&t.events, "count").iter().all(|&c| c == 0));
        let spread = series(&t.moments, "std", "a");
        assert!(
            *spread.last().unwrap() > 1e-3 * 1e-6,
            "a spreads by {spread:?}"
        );
        let nontrivial = check_against_samples(&t, accuracy, &QUANTILES);
        // Quantile checks with a non-zero bound: all t > 0 cells of the
        // five state variables (P is constant).
        assert!(
            nontrivial >= 5 * 20 * QUANTILES.len() * 9 / 10,
            "{nontrivial}"
        );
    }
}

#[test]
fn dropped_and_frozen_collapses_match_the_samples() {
    // iso-bench: about 3/4 of the paths collapse by 1.5 ns. Frozen paths stay
    // in the statistics at a_min; dropped ones leave them (and the samples).
    for collapsed in [Collapsed::Freeze, Collapsed::Drop] {
        let mut s = builtin("iso-bench");
        s.output.sample_paths = PATHS;
        s.output.times = Times::Count(16);
        s.output.collapsed = collapsed;
        let pl = plan(&s, Some(PATHS), None, None);
        let t = run(&pl, 2);
        let counts = u64s(&t.events, "count");
        assert!(*counts.last().unwrap() > PATHS / 2, "{counts:?}");
        let n = series(&t.moments, "mean", "a").len();
        let ns: Vec<u64> = rows_of(&t.moments, "a")
            .into_iter()
            .map(|i| u64s(&t.moments, "n")[i])
            .collect();
        for k in 0..n {
            let expect = match collapsed {
                Collapsed::Freeze => PATHS,
                Collapsed::Drop => PATHS - counts[k],
            };
            assert_eq!(ns[k], expect, "{collapsed:?} output {k}");
        }
        let quantiles = pl.quantiles.clone();
        check_against_samples(&t, pl.quantile_accuracy, &quantiles);
    }
}
