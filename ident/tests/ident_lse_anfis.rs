//! The least-squares consequent step against an independent normal-equation solve, the premise gradient against
//! finite differences, and ANFIS on a TS system it can represent exactly.

use ident::anfis::{premise_gradient, rmse, train, AnfisConfig, StopReason};
use ident::lse::fit_consequents;
use ident::ts::{Rule, TsSystem};
use ident::IdentError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn known_system() -> TsSystem {
    let r = |center, sigma, slope, offset| Rule { center, sigma, slope, offset };
    TsSystem {
        rules: vec![
            r(0.05, 0.12, -0.5, 0.1),
            r(0.3, 0.1, 2.0, -0.4),
            r(0.55, 0.09, -3.0, 1.5),
            r(0.75, 0.08, 6.0, -4.0),
        ],
    }
}

/// Normal equations (A^T A) theta = A^T y assembled by explicit sums from the TS definition (un-normalised Gaussians
/// divided by their sum, independent of the library's log-shifted firing) and solved by Gaussian elimination with
/// partial pivoting.
fn normal_equation_solve(ts: &TsSystem, xs: &[f64], ys: &[f64]) -> Vec<f64> {
    let n = 2 * ts.rules.len();
    let mut ata = vec![vec![0.0; n]; n];
    let mut aty = vec![0.0; n];
    for (&x, &y) in xs.iter().zip(ys) {
        let w: Vec<f64> = ts.rules.iter().map(|r| (-(x - r.center).powi(2) / (2.0 * r.sigma.powi(2))).exp()).collect();
        let s: f64 = w.iter().sum();
        let row: Vec<f64> = w.iter().flat_map(|wi| [wi / s * x, wi / s]).collect();
        for i in 0..n {
            aty[i] += row[i] * y;
            for j in 0..n {
                ata[i][j] += row[i] * row[j];
            }
        }
    }
    for col in 0..n {
        let piv = (col..n).max_by(|&a, &b| ata[a][col].abs().total_cmp(&ata[b][col].abs())).unwrap();
        ata.swap(col, piv);
        aty.swap(col, piv);
        for r in col + 1..n {
            let f = ata[r][col] / ata[col][col];
            let pivot_row = ata[col].clone();
            for (a, p) in ata[r].iter_mut().zip(&pivot_row).skip(col) {
                *a -= f * p;
            }
            aty[r] -= f * aty[col];
        }
    }
    let mut theta = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| ata[r][c] * theta[c]).sum();
        theta[r] = (aty[r] - s) / ata[r][r];
    }
    theta
}

fn samples(n: usize, seed: u64, f: impl Fn(f64) -> f64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..0.8)).collect();
    let ys = xs.iter().map(|&x| f(x)).collect();
    (xs, ys)
}

#[test]
fn lse_matches_direct_normal_equation_solve() {
    let mut ts = TsSystem::from_premises(&[(0.0, 0.2), (0.25, 0.15), (0.5, 0.15), (0.8, 0.2)]).unwrap();
    let (xs, ys) = samples(300, 1, |x| (3.0 * x).sin() + x * x * x);
    let rss = fit_consequents(&mut ts, &xs, &ys).unwrap();
    let direct = normal_equation_solve(&ts, &xs, &ys);
    for (i, r) in ts.rules.iter().enumerate() {
        assert!(
            (r.slope - direct[2 * i]).abs() < 1e-7 * (1.0 + direct[2 * i].abs()),
            "slope {i}: {} vs {}",
            r.slope,
            direct[2 * i]
        );
        assert!((r.offset - direct[2 * i + 1]).abs() < 1e-7 * (1.0 + direct[2 * i + 1].abs()), "offset {i}");
    }
    // The returned residual sum of squares is that of the fitted model.
    let sse: f64 = xs.iter().zip(&ys).map(|(&x, &y)| (ts.eval(x) - y).powi(2)).sum();
    assert!((rss - sse).abs() < 1e-10 * sse.max(1e-30), "{rss} vs {sse}");
    // Optimality: the residual is orthogonal to every regressor column (sum_j r_j wbar_i x_j = sum_j r_j wbar_i = 0).
    for i in 0..4 {
        let (mut g_slope, mut g_offset) = (0.0, 0.0);
        let mut firing = vec![0.0; 4];
        for (&x, &y) in xs.iter().zip(&ys) {
            let res = ts.eval_with(x, &mut firing) - y;
            g_slope += res * firing[i] * x;
            g_offset += res * firing[i];
        }
        assert!(g_slope.abs() < 1e-10 && g_offset.abs() < 1e-10, "rule {i}: {g_slope} {g_offset}");
    }
}

#[test]
fn lse_recovers_exact_consequents_with_true_premises() {
    let truth = known_system();
    let (xs, ys) = samples(200, 2, |x| truth.eval(x));
    let mut ts = truth.clone();
    ts.rules.iter_mut().for_each(|r| (r.slope, r.offset) = (0.0, 0.0));
    let rss = fit_consequents(&mut ts, &xs, &ys).unwrap();
    assert!(rss < 1e-20, "rss {rss}");
    for (a, b) in ts.rules.iter().zip(&truth.rules) {
        assert!((a.slope - b.slope).abs() < 1e-8 && (a.offset - b.offset).abs() < 1e-8, "{a:?} vs {b:?}");
    }
}

#[test]
fn lse_input_errors_name_the_field() {
    let mut ts = known_system();
    let e = fit_consequents(&mut ts, &[0.1; 10], &[0.0; 9]).unwrap_err();
    assert!(matches!(e, IdentError::LengthMismatch { field: "lse.ys", len: 9, expected: 10 }), "{e}");
    let e = fit_consequents(&mut ts, &[0.1; 5], &[0.0; 5]).unwrap_err();
    assert!(matches!(e, IdentError::TooFewSamples { field: "lse.xs", len: 5, min: 8 }), "{e}");
}

#[test]
fn premise_gradient_matches_finite_differences() {
    let truth = known_system();
    let (xs, ys) = samples(150, 3, |x| truth.eval(x) + 0.3 * x * x);
    let mut ts = truth.clone();
    ts.rules[1].center += 0.03;
    ts.rules[2].sigma *= 1.3;
    let e = |ts: &TsSystem| 0.5 * xs.iter().zip(&ys).map(|(&x, &y)| (ts.eval(x) - y).powi(2)).sum::<f64>();
    let g = premise_gradient(&ts, &xs, &ys);
    let h = 1e-6;
    for i in 0..4 {
        for (k, is_sigma) in [(2 * i, false), (2 * i + 1, true)] {
            let (mut p, mut m) = (ts.clone(), ts.clone());
            if is_sigma {
                p.rules[i].sigma += h;
                m.rules[i].sigma -= h;
            } else {
                p.rules[i].center += h;
                m.rules[i].center -= h;
            }
            let fd = (e(&p) - e(&m)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-6 * (1.0 + fd.abs()), "param {k}: analytic {} vs fd {fd}", g[k]);
        }
    }
}

#[test]
fn anfis_fits_a_representable_ts_system_to_near_zero_error() {
    let truth = known_system();
    let (xs, ys) = samples(400, 4, |x| truth.eval(x));
    let (vx, vy) = samples(100, 5, |x| truth.eval(x));
    // Premises displaced from the truth: centres shifted by 0.02, widths 10 % too large.
    let start: Vec<(f64, f64)> = truth
        .rules
        .iter()
        .enumerate()
        .map(|(i, r)| (r.center + if i % 2 == 0 { 0.02 } else { -0.02 }, r.sigma * 1.1))
        .collect();
    let init = TsSystem::from_premises(&start).unwrap();
    let range = ys.iter().cloned().fold(f64::MIN, f64::max) - ys.iter().cloned().fold(f64::MAX, f64::min);
    let mut init_fit = init.clone();
    fit_consequents(&mut init_fit, &xs, &ys).unwrap();
    let before = rmse(&init_fit, &xs, &ys) / range;
    let cfg = AnfisConfig { max_epochs: 5_000, patience: 5_000, ..AnfisConfig::default() };
    let res = train(&init, &xs, &ys, &vx, &vy, &cfg).unwrap();
    let after = rmse(&res.model, &xs, &ys) / range;
    // Gradient descent with Jang's step rule has a slow linear tail in this narrow valley: the error falls by two to
    // three decades in a few thousand epochs (and keeps falling). "~0" here means far below the 0.5 % the damper
    // identification must reach and more than 100 times below the start, with the true premises recovered.
    assert!(before > 5e-3, "the start must be a real perturbation: {before}");
    assert!(
        after < 5e-5 && after < before / 100.0,
        "relative training RMSE {after} (from {before}), stop {:?}",
        res.stop
    );
    assert!(res.best_validation_rmse / range < 5e-5);
    // The identified premises are the true ones (the TS representation is unique up to rule order here).
    for (a, b) in res.model.rules.iter().zip(&truth.rules) {
        assert!((a.center - b.center).abs() < 5e-3 && (a.sigma - b.sigma).abs() < 5e-3, "{a:?} vs {b:?}");
    }
}

#[test]
fn returned_model_is_the_minimum_validation_epoch_and_step_adapts() {
    let (xs, ys) = samples(300, 6, |x| (1.0 - x * x).powi(-2) * x * x);
    let (vx, vy) = samples(100, 7, |x| (1.0 - x * x).powi(-2) * x * x);
    let init = TsSystem::from_premises(&[(0.1, 0.1), (0.3, 0.1), (0.5, 0.1), (0.7, 0.1)]).unwrap();
    let cfg = AnfisConfig { max_epochs: 3_000, patience: 200, ..AnfisConfig::default() };
    let res = train(&init, &xs, &ys, &vx, &vy, &cfg).unwrap();
    let min_val = res.history.iter().map(|h| h.validation_rmse).fold(f64::MAX, f64::min);
    assert_eq!(res.best_validation_rmse, min_val);
    assert_eq!(res.history[res.best_epoch].validation_rmse, min_val);
    assert!((rmse(&res.model, &vx, &vy) - min_val).abs() < 1e-15);
    // Monotone progress early on grows the step by 10 % per four reductions.
    assert!(res.history.iter().any(|h| h.step > cfg.initial_step * 1.05));
    assert!(res.history.last().unwrap().train_rmse < res.history[0].train_rmse);
    if res.stop == StopReason::ValidationStalled {
        assert!(res.history.len() - 1 - res.best_epoch >= cfg.patience);
    }
}

#[test]
fn anfis_config_errors_name_the_field() {
    let ts = known_system();
    let x = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.75, 0.2, 0.1];
    let bad = AnfisConfig { step_decrease: 1.5, ..AnfisConfig::default() };
    let e = train(&ts, &x, &x, &x, &x, &bad).unwrap_err();
    assert!(matches!(e, IdentError::OutOfRange { field: "anfis.step_decrease", .. }), "{e}");
    let e = train(&ts, &x, &x, &x[..3], &x[..2], &AnfisConfig::default()).unwrap_err();
    assert!(matches!(e, IdentError::LengthMismatch { field: "anfis.validation_y", .. }), "{e}");
}
