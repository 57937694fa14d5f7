//! Row statistics of a run over its steady part, in the units of the compare table.

use serde::Serialize;

/// Min / mean / max of a series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MinMeanMax {
    pub min: f64,
    pub mean: f64,
    pub max: f64,
}

impl MinMeanMax {
    /// `None` for an empty series.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let (mut min, mut max, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for v in values {
            min = min.min(v);
            max = max.max(v);
            sum += v;
            n += 1;
        }
        (n > 0).then(|| MinMeanMax { min, mean: sum / n as f64, max })
    }

    pub fn scaled(self, k: f64) -> Self {
        MinMeanMax { min: self.min * k, mean: self.mean * k, max: self.max * k }
    }
}

/// RMS and max of the coil current.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurrentStats {
    pub rms: f64,
    pub max: f64,
}

/// Frame counters of the link. `sent`: sensor frames handed to the transport; `received`: actuator frames that
/// decoded and matched the sequence number; `rejected`: frames refused by either end (the controller's decode errors
/// as it reports them, and replies the host could not decode or that answered another frame).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FrameCounters {
    pub sent: u64,
    pub received: u64,
    pub rejected: u64,
}

/// Percentage reduction of `value` relative to `reference` (positive = smaller than the reference).
pub fn reduction_pct(value: f64, reference: f64) -> f64 {
    if reference > 0.0 {
        100.0 * (1.0 - value / reference)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_mean_max_and_reduction() {
        let s = MinMeanMax::of([3.0, 1.0, 2.0]).unwrap();
        assert_eq!(s, MinMeanMax { min: 1.0, mean: 2.0, max: 3.0 });
        assert!(MinMeanMax::of(std::iter::empty()).is_none());
        assert_eq!(reduction_pct(75.0, 100.0), 25.0);
        assert!((reduction_pct(120.0, 100.0) + 20.0).abs() < 1e-12);
    }
}
