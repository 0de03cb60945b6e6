//! Timing statistics of a run in constant memory: fixed-size histograms (1 µs bins).

use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Bins of 1 µs; longer samples go to the last bin (the max is exact).
const BINS: usize = 20_000;

/// A histogram of durations with 1 µs bins up to 20 ms (allocated once, before the loop).
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Box<[u32]>,
    count: u64,
    sum_ns: u128,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// Empty.
    pub fn new() -> Self {
        Self {
            bins: vec![0u32; BINS].into_boxed_slice(),
            count: 0,
            sum_ns: 0,
            max_ns: 0,
        }
    }

    /// Adds a sample (no allocation).
    #[inline]
    pub fn add(&mut self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        let bin = usize::try_from(ns / 1000).unwrap_or(BINS - 1).min(BINS - 1);
        self.bins[bin] = self.bins[bin].saturating_add(1);
        self.count += 1;
        self.sum_ns += u128::from(ns);
        self.max_ns = self.max_ns.max(ns);
    }

    /// Samples added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The q-quantile, µs (upper edge of its bin; exact max for q = 1).
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        if q >= 1.0 {
            return self.max_ns as f64 / 1e3;
        }
        let rank = (q * self.count as f64).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (i, c) in self.bins.iter().enumerate() {
            seen += u64::from(*c);
            if seen >= rank {
                return ((i + 1) as f64).min(self.max_ns as f64 / 1e3);
            }
        }
        self.max_ns as f64 / 1e3
    }

    /// The statistics.
    pub fn stats(&self) -> Stats {
        Stats {
            samples: self.count,
            mean_us: if self.count == 0 {
                0.0
            } else {
                self.sum_ns as f64 / self.count as f64 / 1e3
            },
            p50_us: self.quantile_us(0.5),
            p99_us: self.quantile_us(0.99),
            p999_us: self.quantile_us(0.999),
            max_us: self.quantile_us(1.0),
        }
    }
}

/// Quantiles of a histogram, µs (p50/p99/p99.9 are upper bin edges, 1 µs resolution).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Samples.
    pub samples: u64,
    /// Mean, µs.
    pub mean_us: f64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
}

/// The `timing` object of summary.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// The control period, µs.
    pub period_us: f64,
    /// Wake-up jitter: how late each step started after its absolute deadline
    /// start + k h, µs.
    pub jitter: Stats,
    /// Period jitter: |(wake_k − wake_{k−1}) − h| between consecutive steps that kept
    /// their deadline (skipped deadlines are counted as misses instead), µs.
    pub period_jitter: Stats,
    /// Steps whose work (read, law, write) ended after the next deadline, plus deadlines
    /// skipped because of them.
    pub deadline_misses: u64,
    /// Time in the law (`DynServo::step`), µs.
    pub law: Stats,
    /// Time in hardware I/O (reading the robot's datagrams and writing the command), µs.
    pub io: Stats,
}

impl Timing {
    /// One table for the terminal.
    pub fn table(&self) -> String {
        let row = |name: &str, s: &Stats| {
            format!(
                "{name:<22}{:>9.1}{:>9.1}{:>9.1}{:>9.1}{:>10.1}\n",
                s.p50_us, s.p99_us, s.p999_us, s.max_us, s.mean_us
            )
        };
        let mut t = format!(
            "{:<22}{:>9}{:>9}{:>9}{:>9}{:>10}\n",
            "timing (µs)", "p50", "p99", "p99.9", "max", "mean"
        );
        t += &row("wake-up jitter", &self.jitter);
        t += &row("period jitter", &self.period_jitter);
        t += &row("law", &self.law);
        t += &row("I/O", &self.io);
        t += &format!(
            "deadline misses       {} of {} steps (period {} µs)",
            self.deadline_misses, self.jitter.samples, self.period_us
        );
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for us in 0..1000u64 {
            h.add(Duration::from_nanos(us * 1000 + 500));
        }
        let s = h.stats();
        assert_eq!(s.samples, 1000);
        assert_eq!(s.p50_us, 500.0);
        assert_eq!(s.p99_us, 990.0);
        assert_eq!(s.p999_us, 999.0);
        assert!((s.max_us - 999.5).abs() < 1e-9);
        assert!((s.mean_us - 500.0).abs() < 1e-9);
    }

    #[test]
    fn long_samples_saturate_into_the_last_bin_with_an_exact_max() {
        let mut h = Histogram::new();
        h.add(Duration::from_secs(1));
        assert_eq!(h.stats().max_us, 1e6);
        assert_eq!(h.quantile_us(0.5), 20_000.0);
    }
}
