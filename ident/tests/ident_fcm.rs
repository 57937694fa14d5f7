//! Fuzzy C-means: recovery of known centres on separable synthetic clusters, partition invariants, determinism,
//! and the Gaussian widths derived from the clusters.

use ident::fcm::{fuzzy_c_means, gaussians_from_clusters, FcmConfig};
use ident::IdentError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Standard normal sample by Box-Muller (keeps the test free of a distribution crate).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn blobs(centres: &[[f64; 2]], per: usize, spread: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts = Vec::new();
    for c in centres {
        for _ in 0..per {
            pts.push(vec![c[0] + spread * normal(&mut rng), c[1] + spread * normal(&mut rng)]);
        }
    }
    pts
}

#[test]
fn recovers_centres_of_separable_clusters() {
    let truth = [[0.0, 0.0], [5.0, 1.0], [1.0, 6.0], [7.0, 7.0]];
    let pts = blobs(&truth, 60, 0.3, 7);
    let res = fuzzy_c_means(&pts, &FcmConfig::default()).unwrap();
    assert!(res.converged, "did not converge in {} iterations", res.iterations);
    for t in &truth {
        let nearest =
            res.centres.iter().map(|c| ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2)).sqrt()).fold(f64::MAX, f64::min);
        // Sampling error of a 60-point mean is 0.3/sqrt(60) = 0.04 per axis; FCM's pull towards other clusters is
        // of order (0.3/5)^4 here.
        assert!(nearest < 0.12, "true centre {t:?}: nearest found {nearest}");
    }
    // Each true centre claimed by a different cluster.
    let mut claimed: Vec<usize> = truth
        .iter()
        .map(|t| {
            (0..4)
                .min_by(|&a, &b| {
                    let da = (res.centres[a][0] - t[0]).powi(2) + (res.centres[a][1] - t[1]).powi(2);
                    let db = (res.centres[b][0] - t[0]).powi(2) + (res.centres[b][1] - t[1]).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap()
        })
        .collect();
    claimed.sort();
    claimed.dedup();
    assert_eq!(claimed.len(), 4);
}

#[test]
fn memberships_form_a_fuzzy_partition_and_centres_are_weighted_means() {
    let pts = blobs(&[[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]], 40, 0.8, 11);
    let cfg = FcmConfig { clusters: 3, ..FcmConfig::default() };
    let res = fuzzy_c_means(&pts, &cfg).unwrap();
    for j in 0..pts.len() {
        let s: f64 = (0..3).map(|i| res.memberships[i][j]).sum();
        assert!((s - 1.0).abs() < 1e-12, "column {j} sums to {s}");
        assert!((0..3).all(|i| (0.0..=1.0).contains(&res.memberships[i][j])));
    }
    // At convergence the centres are the u^2-weighted means of the data (fixed point of the FCM update).
    for i in 0..3 {
        let w: Vec<f64> = res.memberships[i].iter().map(|u| u * u).collect();
        let ws: f64 = w.iter().sum();
        for d in 0..2 {
            let mean = pts.iter().zip(&w).map(|(p, w)| w * p[d]).sum::<f64>() / ws;
            assert!((mean - res.centres[i][d]).abs() < 1e-6, "cluster {i} dim {d}: {mean} vs {}", res.centres[i][d]);
        }
    }
    // Moving any centre raises the objective (local minimum in the centres for the fixed partition and beyond).
    let j0 = res.objective;
    let j_of = |centres: &[Vec<f64>]| -> f64 {
        pts.iter()
            .map(|p| {
                let d2: Vec<f64> = centres.iter().map(|c| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).collect();
                // The objective minimised over the memberships: (sum_i d_i^-2)^-1 for m = 2.
                1.0 / d2.iter().map(|d| 1.0 / d).sum::<f64>()
            })
            .sum()
    };
    assert!((j_of(&res.centres) - j0).abs() < 1e-9 * j0);
    for i in 0..3 {
        for d in 0..2 {
            let mut c = res.centres.clone();
            c[i][d] += 0.05;
            assert!(j_of(&c) > j0);
        }
    }
}

#[test]
fn deterministic() {
    let pts = blobs(&[[0.0, 0.0], [2.0, 2.0], [4.0, 0.0], [6.0, 2.0]], 30, 0.5, 3);
    let a = fuzzy_c_means(&pts, &FcmConfig::default()).unwrap();
    let b = fuzzy_c_means(&pts, &FcmConfig::default()).unwrap();
    assert_eq!(a, b);
}

#[test]
fn gaussian_widths_match_cluster_spread() {
    // Two far-apart 1-D clusters with standard deviations 0.1 and 0.3.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut pts = Vec::new();
    for _ in 0..2000 {
        pts.push(vec![0.1 * normal(&mut rng)]);
        pts.push(vec![20.0 + 0.3 * normal(&mut rng)]);
    }
    let cfg = FcmConfig { clusters: 2, ..FcmConfig::default() };
    let res = fuzzy_c_means(&pts, &cfg).unwrap();
    let mut g = gaussians_from_clusters(&pts, &res, cfg.fuzzifier, 0, 1e-6).unwrap();
    g.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(g[0].0.abs() < 0.01 && (g[1].0 - 20.0).abs() < 0.03, "{g:?}");
    assert!((g[0].1 / 0.1 - 1.0).abs() < 0.05 && (g[1].1 / 0.3 - 1.0).abs() < 0.05, "{g:?}");
}

#[test]
fn bad_input_names_the_field() {
    let pts = vec![vec![0.0], vec![1.0]];
    let e = fuzzy_c_means(&pts, &FcmConfig { fuzzifier: 1.0, ..FcmConfig::default() }).unwrap_err();
    assert!(matches!(e, IdentError::OutOfRange { field: "fcm.fuzzifier", .. }), "{e}");
    let e = fuzzy_c_means(&pts, &FcmConfig::default()).unwrap_err();
    assert!(matches!(e, IdentError::TooFewSamples { field: "fcm.points", len: 2, min: 4 }), "{e}");
    let e =
        fuzzy_c_means(&[vec![0.0], vec![f64::NAN]], &FcmConfig { clusters: 1, ..FcmConfig::default() }).unwrap_err();
    assert!(e.to_string().contains("fcm.points"), "{e}");
}
