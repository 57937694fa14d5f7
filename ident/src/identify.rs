//! The damper identification pipeline: sample, split, cluster (FCM), train (ANFIS), export as the core's
//! `TsModelData`, and evaluate the exported f32 model with the core's own `TsModel` (so the reported figures are
//! those of the model the controller runs, not of its f64 parent).

use crate::anfis::{self, AnfisConfig, AnfisResult};
use crate::data::{pick, sample_damper, split, DamperSamples, Split};
use crate::error::{check_range, IdentError};
use crate::fcm::{fuzzy_c_means, gaussians_from_clusters, FcmConfig};
use crate::metrics::{fit_metrics, regression, FitMetrics, Regression};
use crate::ts::TsSystem;
use controller_core::damper::SfdGeometry;
use controller_core::fuzzy::{TsModel, TsModelData, TsSystemData};

/// Rules per output (the paper's 4 clusters).
pub const RULES: usize = 4;

#[derive(Debug, Clone, PartialEq)]
pub struct IdentConfig {
    pub geometry: SfdGeometry,
    /// Upper end of the eccentricity range (lower end 0).
    pub eps_max: f64,
    pub samples: usize,
    pub train_fraction: f64,
    /// Part of the training set held out for the ANFIS stopping rule.
    pub validation_fraction: f64,
    pub seed: u64,
    pub fcm: FcmConfig,
    pub anfis: AnfisConfig,
}

impl Default for IdentConfig {
    fn default() -> Self {
        Self {
            geometry: SfdGeometry::PAPER,
            eps_max: 0.8,
            samples: 1000,
            train_fraction: 0.7,
            validation_fraction: 0.2,
            seed: 2026,
            fcm: FcmConfig { clusters: RULES, ..FcmConfig::default() },
            anfis: AnfisConfig { max_epochs: 20_000, patience: 500, min_improvement: 1e-3, ..AnfisConfig::default() },
        }
    }
}

/// One identified output (B_r or B_t).
#[derive(Debug, Clone, PartialEq)]
pub struct OutputFit {
    /// "br" or "bt".
    pub name: &'static str,
    /// FCM premises with their least-squares consequents (the "primary fuzzy system" of the paper).
    pub initial: TsSystem,
    pub fcm_iterations: usize,
    pub training: AnfisResult,
    /// The exported model's output (f32 core evaluation) at every sample.
    pub output: Vec<f64>,
    pub train: FitMetrics,
    pub test: FitMetrics,
    /// Regression of output on target over the training set (the paper's Fig. 4).
    pub regression: Regression,
    pub regression_test: Regression,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    pub config: IdentConfig,
    pub samples: DamperSamples,
    pub split: Split,
    pub br: OutputFit,
    pub bt: OutputFit,
    pub data: TsModelData<RULES>,
}

/// FCM on (eps, B) scaled to the unit square (the product-space clustering of MATLAB's `genfis3`, which puts more
/// clusters where B bends), then Gaussian premises on eps from the clusters.
fn initial_premises(xs: &[f64], ys: &[f64], cfg: &IdentConfig) -> Result<(Vec<(f64, f64)>, usize), IdentError> {
    let (ylo, yhi) = crate::metrics::min_max(ys);
    let yspan = if yhi > ylo { yhi - ylo } else { 1.0 };
    let pts: Vec<Vec<f64>> = xs.iter().zip(ys).map(|(&x, &y)| vec![x / cfg.eps_max, (y - ylo) / yspan]).collect();
    let res = fuzzy_c_means(&pts, &cfg.fcm)?;
    if !res.converged {
        return Err(IdentError::Numerical("fuzzy c-means did not converge within fcm.max_iterations"));
    }
    let mut g = gaussians_from_clusters(&pts, &res, cfg.fcm.fuzzifier, 0, cfg.anfis.min_sigma / cfg.eps_max)?;
    g.iter_mut().for_each(|(c, s)| (*c, *s) = (*c * cfg.eps_max, *s * cfg.eps_max));
    g.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok((g, res.iterations))
}

fn identify_output(
    target: &[f64],
    s: &DamperSamples,
    sp: &Split,
    cfg: &IdentConfig,
) -> Result<(TsSystem, usize, AnfisResult), IdentError> {
    let (fx, fy) = (pick(&s.eps, &sp.fit), pick(target, &sp.fit));
    let (vx, vy) = (pick(&s.eps, &sp.validation), pick(target, &sp.validation));
    let (premises, fcm_iterations) = initial_premises(&fx, &fy, cfg)?;
    let mut initial = TsSystem::from_premises(&premises)?;
    crate::lse::fit_consequents(&mut initial, &fx, &fy)?;
    let mut training = anfis::train(&initial, &fx, &fy, &vx, &vy, &cfg.anfis)?;
    // Rules in eps order make the generated table and the membership plot readable.
    training.model.rules.sort_by(|a, b| a.center.total_cmp(&b.center));
    Ok((initial, fcm_iterations, training))
}

fn export(ts: &TsSystem) -> TsSystemData<RULES> {
    let mut d = TsSystemData { center: [0.0; RULES], sigma: [0.0; RULES], slope: [0.0; RULES], offset: [0.0; RULES] };
    for (i, r) in ts.rules.iter().enumerate().take(RULES) {
        d.center[i] = r.center as f32;
        d.sigma[i] = r.sigma as f32;
        d.slope[i] = r.slope as f32;
        d.offset[i] = r.offset as f32;
    }
    d
}

fn evaluate(
    name: &'static str,
    initial: TsSystem,
    fcm_iterations: usize,
    training: AnfisResult,
    output: Vec<f64>,
    target: &[f64],
    sp: &Split,
) -> Result<OutputFit, IdentError> {
    let train_idx = sp.train();
    let (tt, to) = (pick(target, &train_idx), pick(&output, &train_idx));
    let (st, so) = (pick(target, &sp.test), pick(&output, &sp.test));
    Ok(OutputFit {
        name,
        initial,
        fcm_iterations,
        training,
        train: fit_metrics(&tt, &to)?,
        test: fit_metrics(&st, &so)?,
        regression: regression(&tt, &to)?,
        regression_test: regression(&st, &so)?,
        output,
    })
}

/// Run the whole identification.
pub fn identify(cfg: &IdentConfig) -> Result<Identification, IdentError> {
    check_range("ident.fcm.clusters", cfg.fcm.clusters as f64, RULES as f64, RULES as f64, "exactly RULES = 4")?;
    let samples = sample_damper(&cfg.geometry, cfg.eps_max, cfg.samples)?;
    let sp = split(cfg.samples, cfg.train_fraction, cfg.validation_fraction, cfg.seed)?;
    let (br_init, br_it, br_train) = identify_output(&samples.br, &samples, &sp, cfg)?;
    let (bt_init, bt_it, bt_train) = identify_output(&samples.bt, &samples, &sp, cfg)?;
    let data = TsModelData { br: export(&br_train.model), bt: export(&bt_train.model) };
    let model =
        TsModel::from_data(&data).map_err(|_| IdentError::Numerical("exported TS data rejected by the core"))?;
    let (mut br_out, mut bt_out) = (Vec::with_capacity(cfg.samples), Vec::with_capacity(cfg.samples));
    for &e in &samples.eps {
        let (br, bt) = model.per_whirl(e as f32);
        br_out.push(br as f64);
        bt_out.push(bt as f64);
    }
    let br = evaluate("br", br_init, br_it, br_train, br_out, &samples.br, &sp)?;
    let bt = evaluate("bt", bt_init, bt_it, bt_train, bt_out, &samples.bt, &sp)?;
    Ok(Identification { config: cfg.clone(), samples, split: sp, br, bt, data })
}
