//! Tests of the linear analyses against closed forms and physical balances.

use super::*;
use crate::fe::{BeamElement, BearingElement, DiscElement};
use crate::spec::rpm_to_rad_s;

fn default_rotor(mu: Option<f64>) -> LinearRotor {
    LinearRotor::new(&RotorSpec::default(), mu).unwrap()
}

/// Thick pinned-pinned spinning shaft (penalty supports) with rotary inertia and gyroscopics.
fn spinning_pinned_beam(c_mid_ns_m: f64) -> (LinearRotor, f64, f64, f64) {
    let (d, l, n, rho, e) = (0.05, 0.3, 40usize, 7800.0, 2.0e11);
    let els: Vec<BeamElement> = (1..=n)
        .map(|node| BeamElement {
            node,
            length_m: l / n as f64,
            diameter_m: d,
            density_kg_m3: rho,
            youngs_modulus_pa: e,
            rotary_inertia: true,
            gyroscopic: true,
            shear: None,
        })
        .collect();
    let pen = 1.0e14;
    let b = |node| BearingElement { node, kx_n_m: pen, ky_n_m: pen, cx_ns_m: 0.0, cy_ns_m: 0.0 };
    let model = FeModel::from_elements(els, Vec::<DiscElement>::new(), vec![b(1), b(n + 1)]).unwrap();
    let rotor = LinearRotor::from_model(model, n / 2 + 1, c_mid_ns_m, n / 2 + 1, (n / 2 + 1, 0.0, 0.0)).unwrap();
    let a = std::f64::consts::PI * d * d / 4.0;
    let i = std::f64::consts::PI * d.powi(4) / 64.0;
    (rotor, rho * a, rho * i, e * i)
}

#[test]
fn spinning_rayleigh_beam_forward_and_backward_match_closed_form() {
    // (rho A + rho I k^2) w^2 -/+ 2 rho I k^2 Omega w - EI k^4 = 0 (forward: minus)
    let (rotor, ra, ri, ei) = spinning_pinned_beam(0.0);
    let omega = rpm_to_rad_s(30_000.0);
    let res = rotor.damped_modes(omega, 4).unwrap();
    let k = std::f64::consts::PI / 0.3;
    let (m, g, s) = (ra + ri * k * k, ri * k * k * omega, ei * k.powi(4));
    let wf = (g + (g * g + m * s).sqrt()) / m;
    let wb = (-g + (g * g + m * s).sqrt()) / m;
    let (b, f) = (&res.modes[0], &res.modes[1]);
    assert_eq!(b.whirl, Whirl::Backward);
    assert_eq!(f.whirl, Whirl::Forward);
    assert!(b.kappa < -0.999 && f.kappa > 0.999);
    let tw = 2.0 * std::f64::consts::PI;
    assert!((b.freq_hz * tw - wb).abs() < 2e-5 * wb, "backward {} vs {}", b.freq_hz * tw, wb);
    assert!((f.freq_hz * tw - wf).abs() < 2e-5 * wf, "forward {} vs {}", f.freq_hz * tw, wf);
    // the split is far above the discretisation error, so the test sees the gyroscopic matrix
    assert!((wf - wb) / wb > 1e-2);
    assert!(b.damping_ratio.abs() < 1e-9 && f.damping_ratio.abs() < 1e-9);
}

#[test]
fn light_point_damper_matches_first_order_perturbation() {
    // zeta_k = c phi_k(node)^2 / (2 w_k) for a mass-normalised undamped mode (non-degenerate planes: x and y
    // modes are degenerate but the damper is isotropic, so each plane's mode gets the same damping)
    let c = 5.0;
    let (rotor, ..) = spinning_pinned_beam(c);
    let res = rotor.damped_modes(0.0, 2).unwrap();
    let mid = dof(21, Dof::Ux);
    let phi_mid = rotor.phi.column(0)[mid].powi(2) + rotor.phi.column(0)[dof(21, Dof::Uy)].powi(2);
    let w = rotor.omega_rad_s[0];
    let want = c * phi_mid / (2.0 * w);
    for m in &res.modes {
        assert!((m.damping_ratio - want).abs() < 1e-3 * want, "{} vs {want}", m.damping_ratio);
    }
}

#[test]
fn default_rotor_frequencies_whirl_and_passivity() {
    let rotor = default_rotor(None);
    let rest = rotor.damped_modes_rpm(0.0, 12).unwrap();
    assert_eq!(rest.modes.len(), 12);
    assert!(rest.modes.windows(2).all(|w| w[0].freq_hz <= w[1].freq_hz));
    assert!(rest.modes.iter().all(|m| m.whirl == Whirl::Planar), "no gyroscopic coupling at rest");
    // first bending pair near the 1290 rpm critical of the rotor notes
    assert!((20.5..22.0).contains(&rest.modes[0].freq_hz), "{}", rest.modes[0].freq_hz);
    let run = rotor.damped_modes_rpm(1000.0, 12).unwrap();
    let (b, f) = (&run.modes[0], &run.modes[1]);
    assert_eq!((b.whirl, f.whirl), (Whirl::Backward, Whirl::Forward));
    let split = (f.freq_hz - b.freq_hz) / b.freq_hz;
    assert!((0.002..0.004).contains(&split), "gyroscopic split {split}");
    // the disc (node 48) region whirls most in the first pair; the whirl is read near midspan
    assert!((35..=50).contains(&b.ref_node));
    // passive rotor without internal damping: no mode may be unstable, at any speed
    for rpm in [0.0, 1000.0, 6000.0] {
        let r = rotor.damped_modes_rpm(rpm, 24).unwrap();
        for m in &r.modes {
            assert!(m.damping_ratio > -1e-9, "{rpm} rpm mode {}: {}", m.index, m.damping_ratio);
            assert!(m.residual < 1e-8, "{rpm} rpm mode {}: residual {}", m.index, m.residual);
        }
    }
}

#[test]
fn damped_modes_without_damping_equal_undamped_frequencies() {
    let spec = RotorSpec::from_toml_overrides("[bearings]\ncx_ns_m = 0.0\ncy_ns_m = 0.0\n").unwrap();
    let rotor = LinearRotor::new(&spec, None).unwrap();
    let r = rotor.damped_modes(0.0, 10).unwrap();
    for (m, w) in r.modes.iter().zip(rotor.omega_rad_s.iter()) {
        let f = w / (2.0 * std::f64::consts::PI);
        // the dense symmetric eigen-solve of the transformed K (condition ~1e9) limits the agreement
        assert!((m.freq_hz - f).abs() < 1e-7 * f, "{} vs {f}", m.freq_hz);
        assert!(m.damping_ratio.abs() < 1e-10);
    }
}

#[test]
fn critical_speeds_are_roots_of_the_1x_condition() {
    let rotor = default_rotor(None);
    let c = rotor.critical_speeds(2000.0, 5).unwrap();
    assert_eq!(c.critical_speeds_rpm.len(), 2, "{c:?}");
    let first = c.first_forward().unwrap();
    assert!((1250.0..1330.0).contains(&first.rpm), "{}", first.rpm);
    assert_eq!(c.critical_speeds_rpm[0].whirl, Whirl::Backward);
    for cs in &c.critical_speeds_rpm {
        assert!((cs.freq_hz * 60.0 - cs.rpm).abs() < 1e-6 * cs.rpm);
        let m = rotor.damped_modes_rpm(cs.rpm, 2).unwrap();
        let f = m.modes[cs.mode - 1].freq_hz;
        assert!((f * 60.0 - cs.rpm).abs() < 1e-6 * cs.rpm, "mode {} at {} rpm: {} Hz", cs.mode, cs.rpm, f);
        assert_eq!(m.modes[cs.mode - 1].whirl, cs.whirl);
    }
    // a finer grid finds the same roots
    let fine = rotor.critical_speeds(2000.0, 9).unwrap();
    for (a, b) in c.critical_speeds_rpm.iter().zip(&fine.critical_speeds_rpm) {
        assert!((a.rpm - b.rpm).abs() < 1e-6 * a.rpm);
    }
}

#[test]
fn unbalance_response_matches_dense_solve_and_power_balance() {
    let spec = RotorSpec::default();
    let model = FeModel::assemble(&spec).unwrap();
    let w = rpm_to_rad_s(1000.0);
    let q = unbalance_response(&model, &spec, w).unwrap();
    let d = model.dense();
    let i = C64::new(0.0, 1.0);
    let z = d.k.map(|v| C64::new(v, 0.0)) - d.m.map(|v| C64::new(v * w * w, 0.0))
        + (d.c.map(|v| C64::new(v, 0.0)) + d.g.map(|v| C64::new(v * w, 0.0))) * (i * w);
    let f = unbalance::unbalance_force(model.ndof, 48, 1e-4, 0.0, w);
    assert!((&z * &q - &f).norm() < 1e-9 * f.norm());
    // mean power of the unbalance force = mean dissipation in C (G is skew and does no work)
    let v = &q * (i * w);
    let p_in = 0.5 * f.dotc(&v).re;
    let cv = d.c.map(|x| C64::new(x, 0.0)) * &v;
    let p_out = 0.5 * v.dotc(&cv).re;
    assert!(p_in > 0.0 && (p_in - p_out).abs() < 1e-6 * p_in, "{p_in} vs {p_out}");
    // below the first critical the disc orbit is forward and in phase with the unbalance
    let disc = unbalance::NodeOrbit::from_response(&q, 48);
    assert!(disc.forward && disc.x.re > 0.0);
    assert!(disc.minor_m > 0.9 * disc.major_m, "nearly circular: {disc:?}");
}

#[test]
fn unbalance_peak_sits_at_the_forward_critical_and_the_damper_lowers_it() {
    let rotor = default_rotor(None);
    let crit = rotor.critical_speeds(2000.0, 5).unwrap().first_forward().unwrap().rpm;
    let speeds: Vec<f64> = (0..=400).map(|k| crit - 2.0 + 0.01 * k as f64).collect();
    let sweep = rotor.unbalance_sweep(&speeds).unwrap();
    let kmax = (0..speeds.len()).max_by(|&a, &b| sweep.disc[a].major_m.total_cmp(&sweep.disc[b].major_m)).unwrap();
    assert!((speeds[kmax] - crit).abs() < 0.05, "peak at {} rpm, critical {crit}", speeds[kmax]);
    let damped = default_rotor(Some(0.061));
    assert!((damped.damper_c_ns_m - 17.857516359758787).abs() < 1e-9);
    let q0 = rotor.unbalance_response(rpm_to_rad_s(crit)).unwrap();
    let q1 = damped.unbalance_response(rpm_to_rad_s(crit)).unwrap();
    let (a0, a1) = (unbalance::NodeOrbit::from_response(&q0, 48), unbalance::NodeOrbit::from_response(&q1, 48));
    assert!(a1.major_m < 0.1 * a0.major_m, "{} vs {}", a1.major_m, a0.major_m);
    let m = damped.damped_modes_rpm(1000.0, 2).unwrap();
    assert!(m.modes[0].damping_ratio > 1e-3);
}

#[test]
fn results_write_their_files_and_reject_bad_arguments() {
    let rotor = default_rotor(None);
    let dir = std::env::temp_dir().join(format!("host-sim-analysis-{}", std::process::id()));
    rotor.damped_modes_rpm(1000.0, 6).unwrap().write_all(&dir).unwrap();
    let camp = rotor.campbell(&campbell::speed_grid_rpm(2000.0, 3), 4).unwrap();
    camp.write_all(&dir).unwrap();
    rotor.unbalance_sweep(&[500.0, 1000.0]).unwrap().write_all(&dir).unwrap();
    rotor.write_deflected_shape(&dir, "test", 1000.0, "1000 rpm").unwrap();
    let files = ["modes.json", "modes.csv", "mode_shapes.png", "mode_shapes.csv", "rotor_geometry.png", "campbell.csv"];
    let more = ["campbell.png", "campbell.json", "unbalance.png", "unbalance_bode.png", "unbalance_polar.png"];
    let more = more.into_iter().chain(["transmitted_force.png", "transmitted_force.csv"]);
    for f in files.into_iter().chain(more).chain(["deflected_shape_test.png", "deflected_shape_test.csv"]) {
        assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 100, "{f}");
    }
    let csv = std::fs::read_to_string(dir.join("campbell.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 4);
    assert_eq!(csv.lines().next(), Some("speed_rpm,mode,freq_hz,damping_ratio,whirl,kappa,curve"));
    // every sorted mode lies on a tracked curve here (no curve leaves the window below 2000 rpm)
    assert!(csv.lines().skip(1).all(|l| l.rsplit(',').next().is_some_and(|c| c.parse::<usize>().is_ok())));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("campbell.json")).unwrap()).unwrap();
    assert_eq!(json["curves"].as_array().map(Vec::len), Some(4));
    assert!(matches!(rotor.campbell(&[0.0, 100.0], 0), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.campbell(&[0.0, 100.0], rotor.ndof() + 1), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.damped_modes_rpm(-1.0, 4), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.damped_modes_rpm(f64::NAN, 4), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.damped_modes_rpm(100.0, 0), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.campbell(&[100.0, 50.0], 4), Err(LinearError::Argument { .. })));
    assert!(matches!(rotor.critical_speeds(0.0, 5), Err(LinearError::Argument { .. })));
    assert!(matches!(LinearRotor::new(&RotorSpec::default(), Some(-1.0)), Err(LinearError::Argument { .. })));
    assert!(rotor.unbalance_response(-3.0).is_err());
}

/// Total score of an assignment.
fn assignment_score(score: &[Vec<f64>], p: &[usize]) -> f64 {
    p.iter().enumerate().map(|(i, &j)| score[i][j]).sum()
}

/// Best total score over all permutations (exhaustive, the independent truth for small matrices).
fn best_score_exhaustive(score: &[Vec<f64>]) -> f64 {
    fn go(score: &[Vec<f64>], row: usize, used: &mut Vec<bool>, acc: f64, best: &mut f64) {
        if row == score.len() {
            *best = best.max(acc);
            return;
        }
        for j in 0..score.len() {
            if !used[j] {
                used[j] = true;
                go(score, row + 1, used, acc + score[row][j], best);
                used[j] = false;
            }
        }
    }
    let mut best = f64::NEG_INFINITY;
    go(score, 0, &mut vec![false; score.len()], 0.0, &mut best);
    best
}

/// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, top bits).
fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn assignment_is_optimal_where_greedy_is_not() {
    // greedy (best entry first, or row by row) takes (0,0) = 0.9, leaving (1,1) = 0.1: total 2.0; the optimum
    // pairs row 0 with column 1 and row 1 with column 0: 0.8 + 0.85 + 1 = 2.65
    let trap = vec![vec![0.9, 0.8, 0.0], vec![0.85, 0.1, 0.0], vec![0.0, 0.0, 1.0]];
    assert_eq!(campbell::max_score_assignment(&trap), vec![1, 0, 2]);
    // a known permutation hidden in noise: the strong entries (> 0.9) must be found exactly, n = 30
    let mut st = 7u64;
    let n = 30;
    let mut perm: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        perm.swap(i, (lcg(&mut st) * (i + 1) as f64) as usize);
    }
    let score: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if perm[i] == j { 0.9 + 0.1 * lcg(&mut st) } else { 0.45 * lcg(&mut st) }).collect())
        .collect();
    assert_eq!(campbell::max_score_assignment(&score), perm);
    // random dense matrices: the total equals the exhaustive optimum and the result is a permutation
    for n in 1..=7 {
        for _ in 0..20 {
            let score: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| lcg(&mut st)).collect()).collect();
            let p = campbell::max_score_assignment(&score);
            let mut seen = p.clone();
            seen.sort_unstable();
            assert_eq!(seen, (0..n).collect::<Vec<_>>());
            let best = best_score_exhaustive(&score);
            assert!((assignment_score(&score, &p) - best).abs() < 1e-12, "n = {n}: {p:?}");
        }
    }
    assert!(campbell::max_score_assignment(&[]).is_empty());
    // a NaN score counts as 0 and cannot derail the search
    assert_eq!(campbell::max_score_assignment(&[vec![f64::NAN, 0.5], vec![0.7, 0.2]]), vec![1, 0]);
}

#[test]
fn mac_is_one_for_a_rescaled_shape_and_zero_between_opposite_whirls() {
    let i = C64::new(0.0, 1.0);
    let one = C64::new(1.0, 0.0);
    let a = DVector::from_vec(vec![one, i, 0.3 * one, -0.2 * i]);
    assert!((modal::mac(&a, &(&a * C64::new(-2.0, 3.0))) - 1.0).abs() < 1e-15);
    // forward (u_x, u_y) = (1, i) and backward (1, -i) circular orbits
    let fwd = DVector::from_vec(vec![one, i]);
    let bwd = DVector::from_vec(vec![one, -i]);
    assert!(modal::mac(&fwd, &bwd) < 1e-30);
    // a planar orbit is half forward, half backward
    let planar = DVector::from_vec(vec![one, C64::new(0.0, 0.0)]);
    assert!((modal::mac(&planar, &fwd) - 0.5).abs() < 1e-15 && (modal::mac(&planar, &bwd) - 0.5).abs() < 1e-15);
    assert_eq!(modal::mac(&fwd, &DVector::zeros(2)), 0.0);
    assert_eq!(modal::mac(&fwd, &a), 0.0, "length mismatch");
}

/// Position of the speed `rpm` in a grid.
fn grid_index(speeds_rpm: &[f64], rpm: f64) -> usize {
    speeds_rpm.iter().position(|&s| (s - rpm).abs() < 1e-9).unwrap()
}

#[test]
fn tracked_campbell_curves_follow_one_mode_each_on_the_default_rotor() {
    let rotor = default_rotor(None);
    let speeds = campbell::speed_grid_rpm(10_000.0, 41);
    let n = 12;
    let camp = rotor.campbell(&speeds, n).unwrap();
    assert_eq!(camp.curves.len(), n);
    // (1) at every speed the tracked curves are the sorted modes, permuted (fresh solves at some speeds)
    for (k, &rpm) in speeds.iter().enumerate() {
        let mut tracked: Vec<f64> = camp.curves.iter().map(|c| c.points[k].freq_hz).collect();
        tracked.sort_by(f64::total_cmp);
        let sorted: Vec<f64> = camp.points[k].iter().map(|p| p.freq_hz).collect();
        assert_eq!(tracked, sorted, "{rpm} rpm");
        let mut pos: Vec<usize> = camp.curves.iter().map(|c| c.mode[k]).collect();
        pos.sort_unstable();
        assert_eq!(pos, (1..=n).collect::<Vec<_>>(), "{rpm} rpm");
    }
    for rpm in [0.0, 5000.0, 10_000.0] {
        let k = grid_index(&speeds, rpm);
        let fresh = rotor.damped_modes_rpm(rpm, n).unwrap();
        for c in &camp.curves {
            let f = fresh.modes[c.mode[k] - 1].freq_hz;
            assert!((c.points[k].freq_hz - f).abs() < 1e-9 * f, "curve {} at {rpm} rpm", c.curve);
        }
    }
    // (2) one whirl per curve at speed; each pair splits into a backward curve below a forward one
    for c in &camp.curves {
        for (k, p) in c.points.iter().enumerate().skip(1) {
            assert_eq!(p.whirl, c.whirl, "curve {} at {} rpm", c.curve, speeds[k]);
        }
        let want = if c.curve % 2 == 1 { Whirl::Backward } else { Whirl::Forward };
        assert_eq!(c.whirl, want, "curve {}", c.curve);
    }
    // (3) consecutive shapes of a curve agree (from rest: the orbit-size profiles); a fresh pair of solves
    // reproduces the recorded MAC of one step
    for c in &camp.curves {
        assert!(c.min_link_mac() > 0.9, "curve {}: {:?}", c.curve, c.link_mac);
    }
    let (ka, kb) = (grid_index(&speeds, 5000.0), grid_index(&speeds, 5250.0));
    let (ma, mb) = (rotor.damped_modes_rpm(5000.0, n).unwrap(), rotor.damped_modes_rpm(5250.0, n).unwrap());
    for c in &camp.curves {
        let m = modal::mac(&ma.modes[c.mode[ka] - 1].shape, &mb.modes[c.mode[kb] - 1].shape);
        assert!((m - c.link_mac[ka]).abs() < 1e-9, "curve {}: {m} vs {}", c.curve, c.link_mac[ka]);
    }
    // the critical speeds still come from the sorted curves: the same roots as the critical-speed search
    let crit = rotor.critical_speeds(10_000.0, 41).unwrap();
    assert_eq!(camp.critical.critical_speeds_rpm.len(), crit.critical_speeds_rpm.len());
    for (a, b) in camp.critical.critical_speeds_rpm.iter().zip(&crit.critical_speeds_rpm) {
        assert!((a.rpm - b.rpm).abs() < 1e-6 * b.rpm && a.whirl == b.whirl, "{a:?} vs {b:?}");
    }
}

#[test]
fn tracked_curves_keep_their_whirl_where_a_forward_and_a_backward_mode_cross() {
    // isotropic bearings (forward and backward whirl decouple exactly, so they cross instead of veering) and a
    // large thin disc near the left bearing: the forward mode of the third pair rises through the backward mode
    // of the fourth pair (248 Hz, hardly gyroscopic) near 5100 rpm
    let spec = RotorSpec::from_toml_overrides(
        "[bearings]\nky_n_m = 5.0e7\n[disc]\nnode = 10\nouter_diameter_m = 0.3\nthickness_m = 0.005\n",
    )
    .unwrap();
    let rotor = LinearRotor::new(&spec, None).unwrap();
    // the crossing from independent solves: the 6th and 7th lowest modes swap whirl between 4000 and 6000 rpm
    let whirls = |rpm: f64| {
        let m = rotor.damped_modes_rpm(rpm, 8).unwrap();
        (m.modes[5].whirl, m.modes[6].whirl, m.modes[6].freq_hz - m.modes[5].freq_hz)
    };
    let (w6, w7, gap_before) = whirls(4000.0);
    assert_eq!((w6, w7), (Whirl::Forward, Whirl::Backward));
    let (w6, w7, gap_after) = whirls(6000.0);
    assert_eq!((w6, w7), (Whirl::Backward, Whirl::Forward));
    // a crossing, not a near-miss: the gap closes and reopens
    assert!(gap_before > 0.3 && gap_after > 0.1, "{gap_before} {gap_after}");
    let speeds = campbell::speed_grid_rpm(8000.0, 33);
    let camp = rotor.campbell(&speeds, 10).unwrap();
    let (k4, k6) = (grid_index(&speeds, 4000.0), grid_index(&speeds, 6000.0));
    // the sorted curves change whirl there ...
    assert_eq!((camp.points[k4][5].whirl, camp.points[k6][5].whirl), (Whirl::Forward, Whirl::Backward));
    // ... the tracked ones do not: the forward curve goes from 6th to 7th place, the backward one the other way
    let fwd = camp.curves.iter().find(|c| (c.mode[k4], c.mode[k6]) == (6, 7)).expect("forward curve 6 -> 7");
    let bwd = camp.curves.iter().find(|c| (c.mode[k4], c.mode[k6]) == (7, 6)).expect("backward curve 7 -> 6");
    assert_eq!((fwd.whirl, bwd.whirl), (Whirl::Forward, Whirl::Backward));
    for c in &camp.curves {
        assert!(c.points.iter().skip(1).all(|p| p.whirl == c.whirl), "curve {} changes whirl", c.curve);
    }
    // across the crossing the opposite whirls are orthogonal, so each link is sharp
    for (rpm, (f, b)) in speeds[k4..k6].iter().zip(fwd.link_mac[k4..k6].iter().zip(&bwd.link_mac[k4..k6])) {
        assert!(*f > 0.99 && *b > 0.99, "{rpm} rpm: {f} {b}");
    }
}

#[test]
fn signed_shapes_show_the_node_of_the_second_bending_pair() {
    let rotor = default_rotor(None);
    let spec = RotorSpec::default();
    let nodes = spec.bearings.nodes();
    let (b1, b2) = (nodes[0], nodes[1]);
    let m = rotor.damped_modes_rpm(1000.0, 4).unwrap();
    // first pair: one bow between the bearings; second pair: a node between them (S shape)
    for k in 0..2 {
        assert_eq!(m.modes[k].sign_changes(b1, b2, 1e-6), 0, "mode {}", k + 1);
    }
    for k in 2..4 {
        assert_eq!(m.modes[k].sign_changes(b1, b2, 1e-6), 1, "mode {}", k + 1);
    }
    // the signed shape is 1 at the reference node and bounded by the orbit size elsewhere
    let s = m.modes[2].signed_shape();
    let major = m.modes[2].major_axis_by_node();
    assert!((s[m.modes[2].ref_node - 1] - 1.0).abs() < 1e-12);
    assert!(s.iter().zip(&major).all(|(v, a)| v.abs() <= a + 1e-12));
}

#[test]
fn campbell_labels_are_the_critical_speeds_and_the_half_power_af_matches_the_damping() {
    let rotor = default_rotor(Some(0.061));
    let camp = rotor.campbell(&campbell::speed_grid_rpm(3000.0, 31), 6).unwrap();
    let crit = rotor.critical_speeds(3000.0, 21).unwrap();
    let labels = camp.critical_labels();
    assert_eq!(labels.len(), crit.critical_speeds_rpm.len());
    for ((rpm, _, text), c) in labels.iter().zip(&crit.critical_speeds_rpm) {
        assert!((rpm - c.rpm).abs() < 1e-3 * c.rpm, "{rpm} vs {}", c.rpm);
        assert!(text.starts_with(&format!("{:.0} rpm", c.rpm)), "{text}");
    }
    // half-power amplification factor of the disc response at the first forward critical: 1 / (2 zeta) of
    // the mode for a well-separated lightly damped mode
    let first = crit.first_forward().unwrap();
    let speeds: Vec<f64> = (0..=2000).map(|k| first.rpm * (0.8 + 0.4 * k as f64 / 2000.0)).collect();
    let sweep = rotor.unbalance_sweep(&speeds).unwrap();
    let amp: Vec<f64> = sweep.disc.iter().map(|o| o.major_m).collect();
    let hp = super::api684::half_power(&speeds, &amp, 0.9 * first.rpm, 1.1 * first.rpm).unwrap();
    let expect = 1.0 / (2.0 * first.damping_ratio);
    assert!(
        (hp.amplification_factor / expect - 1.0).abs() < 0.15,
        "AF {} vs 1/(2 zeta) {expect}",
        hp.amplification_factor
    );
    assert!((hp.peak_rpm / first.rpm - 1.0).abs() < 0.01, "{} vs {}", hp.peak_rpm, first.rpm);
}

#[test]
fn transmitted_force_is_the_unbalance_force_at_low_speed_and_peaks_at_the_critical() {
    let rotor = default_rotor(Some(0.061));
    let (_, mr, _) = rotor.unbalance;
    let sweep = rotor.unbalance_sweep(&[6.0, 1285.0, 3000.0]).unwrap();
    // quasi-static: ground carries the applied force, times 1 / (1 - r^2) of the first mode (r = 0.1 Hz / 21.4 Hz,
    // 2e-5 here; 2.2e-3 at 60 rpm)
    let w = rpm_to_rad_s(6.0);
    let f = sweep.force[0];
    assert!((f.total_n / (mr * w * w) - 1.0).abs() < 1e-4, "{} vs {}", f.total_n, mr * w * w);
    // the bearings share it; the damper's velocity force is small at low speed
    assert!(f.bearing_max_n < f.total_n && f.damper_n < 1e-2 * f.total_n);
    // at the critical the force exceeds the applied one (amplified), far above it the rotor self-centres
    let w1 = rpm_to_rad_s(1285.0);
    assert!(sweep.force[1].total_n > 3.0 * mr * w1 * w1, "{:?}", sweep.force[1]);
    let w2 = rpm_to_rad_s(3000.0);
    assert!(sweep.force[2].total_n < 1.5 * mr * w2 * w2, "{:?}", sweep.force[2]);
}

/// The receptance is the inverse of the dense dynamic stiffness `K - w^2 M + i w (C + spin G)`; it is reciprocal
/// within a plane, and across the planes (coupled only by the gyroscopics) antisymmetric: mirroring y reverses the
/// spin, so `H_xy(Omega) = H_yx(-Omega) = -H_yx(Omega)`.
#[test]
fn receptance_is_the_inverse_dynamic_stiffness_and_reciprocal_within_a_plane() {
    let (r, ..) = spinning_pinned_beam(30.0);
    let dofs = [dof(11, Dof::Ux), dof(31, Dof::Ux), dof(31, Dof::Uy)];
    let w = 900.0;
    let d = &r.dense;
    for spin in [0.0, 3000.0] {
        let z = DMatrix::from_fn(r.ndof(), r.ndof(), |a, b| {
            C64::new(d.k[(a, b)] - w * w * d.m[(a, b)], w * (d.c[(a, b)] + spin * d.g[(a, b)]))
        });
        let zi = z.try_inverse().unwrap();
        let h = r.receptance(w, spin, &dofs, &dofs).unwrap();
        let scale = h.iter().fold(0.0f64, |m, v| m.max(v.norm()));
        for a in 0..3 {
            for b in 0..3 {
                assert!((h[(a, b)] - zi[(dofs[a], dofs[b])]).norm() < 1e-9 * scale, "spin {spin}: H[{a}{b}]");
            }
        }
        assert!((h[(0, 1)] - h[(1, 0)]).norm() < 1e-10 * h[(0, 1)].norm(), "spin {spin}: x-x reciprocity");
        let (xy, yx) = (h[(0, 2)], h[(2, 0)]);
        if spin == 0.0 {
            assert!(xy.norm() < 1e-12 * scale && yx.norm() < 1e-12 * scale, "planes uncoupled at rest");
        } else {
            assert!(xy.norm() > 1e-6 * scale, "gyroscopic coupling {xy}");
            assert!((xy + yx).norm() < 1e-9 * xy.norm(), "cross-plane antisymmetry: {xy} vs {yx}");
        }
    }
    assert!(r.receptance(w, 0.0, &[r.ndof()], &[0]).is_err());
}
