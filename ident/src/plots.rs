//! The paper's Figs. 3-6 for each output, drawn with the project's chart helpers (`plots`):
//! fit (target and TS output against eps), error against eps, error histogram, regression of output on target, and
//! the membership functions (FCM start dashed, after ANFIS solid).

use crate::data::pick;
use crate::identify::{Identification, OutputFit};
use crate::metrics::min_max;
use crate::ts::TsSystem;
use plots::{bar_chart, line_chart, BarChart, Chart, Series};
use std::path::{Path, PathBuf};

/// Bins of the error histograms.
pub const HISTOGRAM_BINS: usize = 16;

/// Counts of `v` in `bins` equal bins over [min, max]; returns (bin centres, counts).
pub fn histogram(v: &[f64], bins: usize) -> (Vec<f64>, Vec<f64>) {
    let (lo, hi) = min_max(v);
    let width = if hi > lo { (hi - lo) / bins as f64 } else { 1.0 };
    let mut counts = vec![0.0; bins];
    for &x in v {
        let b = (((x - lo) / width) as usize).min(bins - 1);
        counts[b] += 1.0;
    }
    ((0..bins).map(|b| lo + (b as f64 + 0.5) * width).collect(), counts)
}

fn membership_series(ts: &TsSystem, x_max: f64, dashed: bool, label: &str) -> Vec<Series> {
    let xs: Vec<f64> = (0..=400).map(|k| x_max * k as f64 / 400.0).collect();
    (0..ts.rules.len())
        .map(|i| {
            let ys = xs.iter().map(|&x| ts.membership(i, x)).collect();
            let name = format!("{label} rule {}", i + 1);
            let s = if dashed { Series::dashed(name, xs.clone(), ys) } else { Series::line(name, xs.clone(), ys) };
            s.with_color(i)
        })
        .collect()
}

fn output_plots(id: &Identification, f: &OutputFit, target: &[f64], dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let s = &id.samples;
    let sp = &id.split;
    let train = sp.train();
    let sym = if f.name == "br" { "B_r" } else { "B_t" };
    let unit = "N/(Pa s) per rad/s";
    let err = |idx: &[usize]| -> Vec<f64> { idx.iter().map(|&i| target[i] - f.output[i]).collect() };
    let mut written = Vec::new();
    let mut path = |name: &str| {
        let p = dir.join(format!("{}_{name}.png", f.name));
        written.push(p.clone());
        p
    };

    let fit = Chart::new(format!("{sym}/omega: damper model and TS output"), "eps", format!("{sym}/omega, {unit}"))
        .with(Series::line("damper model (target)", s.eps.clone(), target.to_vec()))
        .with(Series::points("TS, training", pick(&s.eps, &train), pick(&f.output, &train)))
        .with(Series::points("TS, test", pick(&s.eps, &sp.test), pick(&f.output, &sp.test)));
    line_chart(&path("fit"), &fit)?;

    let e_train = err(&train);
    let e_test = err(&sp.test);
    let errors = Chart::new(format!("{sym}/omega: error (target - output)"), "eps", format!("error, {unit}"))
        .with(Series::points("training", pick(&s.eps, &train), e_train.clone()))
        .with(Series::points("test", pick(&s.eps, &sp.test), e_test.clone()));
    line_chart(&path("error"), &errors)?;

    let (centres, counts) = histogram(&e_train, HISTOGRAM_BINS);
    let (_, counts_test) = {
        // test errors counted in the training bins so the bars line up
        let (lo, hi) = min_max(&e_train);
        let width = if hi > lo { (hi - lo) / HISTOGRAM_BINS as f64 } else { 1.0 };
        let mut c = vec![0.0; HISTOGRAM_BINS];
        for &x in &e_test {
            let b = ((x - lo) / width).floor().clamp(0.0, (HISTOGRAM_BINS - 1) as f64) as usize;
            c[b] += 1.0;
        }
        ((), c)
    };
    let cats = centres.iter().map(|c| format!("{c:.1e}")).collect();
    let mut hist =
        BarChart::new(format!("{sym}/omega: error histogram (bins of the training errors)"), "samples", cats)
            .group("training", counts)
            .group("test", counts_test);
    hist.width_px = 1500;
    bar_chart(&path("error_histogram"), &hist)?;

    let (lo, hi) = min_max(target);
    let r = f.regression;
    let reg = Chart::new(
        format!("{sym}/omega regression (training): output = {:.6} target + {:.2e}", r.slope, r.intercept),
        format!("target, {unit}"),
        format!("TS output, {unit}"),
    )
    .with(Series::points("training", pick(target, &train), pick(&f.output, &train)))
    .with(Series::points("test", pick(target, &sp.test), pick(&f.output, &sp.test)))
    .with(Series::line("fit (training)", vec![lo, hi], vec![r.slope * lo + r.intercept, r.slope * hi + r.intercept]))
    .with(Series::dashed("output = target", vec![lo, hi], vec![lo, hi]));
    line_chart(&path("regression"), &reg)?;

    // ANFIS may move a centre past the data (its rule then shapes the upper end through its tail): draw far enough
    // to show every rule, and mark the end of the data.
    let eps_max = id.config.eps_max;
    let x_max = f.training.model.rules.iter().map(|r| r.center + 2.0 * r.sigma).fold(eps_max, f64::max);
    let title = format!("{sym}/omega: membership functions (dashed: FCM start; data up to eps = {eps_max})");
    let mut mf = Chart::new(title, "eps", "membership");
    mf.push(Series::dashed("end of data", vec![eps_max, eps_max], vec![0.0, 1.05]).with_color(7));
    let fcm = membership_series(&f.initial, x_max, true, "FCM");
    let anfis = membership_series(&f.training.model, x_max, false, "ANFIS");
    fcm.into_iter().chain(anfis).for_each(|ser| mf.push(ser));
    line_chart(&path("membership"), &mf.y_range(0.0, 1.05))?;
    Ok(written)
}

/// Write every figure of both outputs into `dir` (created if missing); returns the paths.
pub fn write_plots(id: &Identification, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = output_plots(id, &id.br, &id.samples.br, dir)?;
    out.extend(output_plots(id, &id.bt, &id.samples.bt, dir)?);
    Ok(out)
}
