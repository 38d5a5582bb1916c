//! The FFT slip feature μ_FFT of seed 000 (III-B-1): over a trailing window of N samples of a
//! shear-x signal at rate fs, X = DFT(window), and μ_FFT is the mean of |X_k| / N over the bins
//! whose frequency k·fs/N is strictly above the cut-off (k ≤ N/2). At 100 Hz with N = 32 and a
//! 30 Hz cut-off those are k = 10…16. Before a full window exists the feature is 0 and flagged.
//! A rate whose Nyquist frequency is at or below the cut-off has no such bin: that is refused,
//! never computed as a constant 0 (`SlipParams::check`). At a dataset's control rate (10 Hz) the
//! feature is computed on the sensor's own samples instead (`SourceSlip`, the build's `encode`).

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlipParams {
    pub window: usize,
    pub rate_hz: f64,
    pub cutoff_hz: f64,
}

impl Default for SlipParams {
    fn default() -> Self {
        Self { window: 32, rate_hz: 100.0, cutoff_hz: 30.0 }
    }
}

impl SlipParams {
    /// The DFT bins k ≤ N/2 whose frequency k·fs/N lies strictly above the cut-off.
    pub fn bins(&self) -> std::ops::RangeInclusive<usize> {
        let n = self.window.max(2);
        let first = (0..=n / 2)
            .find(|&k| k as f64 * self.rate_hz / n as f64 > self.cutoff_hz)
            .unwrap_or(n / 2 + 1);
        first..=n / 2
    }

    /// Refuses parameters under which μ_FFT would be a constant: no bin above the cut-off, or a
    /// window too short for a DFT.
    pub fn check(&self) -> Result<(), SlipError> {
        if self.window < 2 {
            return Err(SlipError::Window { window: self.window });
        }
        if self.bins().is_empty() {
            return Err(SlipError::NoBinAboveCutoff { params: *self });
        }
        Ok(())
    }
}

/// Why μ_FFT cannot be computed as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlipError {
    #[error("a {window}-sample window is too short for μ_FFT's DFT (at least 2)")]
    Window { window: usize },
    #[error(
        "at {} Hz a {}-sample DFT has no bin above the {} Hz cut-off (the highest is {} Hz), so μ_FFT would always be 0: \
         compute it on the sensor's own samples, in the build spec's observation (`encode = {{ encoding = \"fft_slip\" }}`)",
        .params.rate_hz, .params.window, .params.cutoff_hz, .params.rate_hz / 2.0
    )]
    NoBinAboveCutoff { params: SlipParams },
}

/// Online μ_FFT: push one sample per frame; the FFT is planned once and reused for every window.
pub struct FftSlip {
    params: SlipParams,
    fft: Arc<dyn Fft<f64>>,
    ring: Vec<f64>,
    next: usize,
    seen: usize,
    buf: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    bins: std::ops::RangeInclusive<usize>,
}

impl FftSlip {
    pub fn new(params: SlipParams) -> Self {
        let n = params.window.max(2);
        let fft = FftPlanner::new().plan_fft_forward(n);
        Self {
            scratch: vec![Complex::default(); fft.get_inplace_scratch_len()],
            params,
            fft,
            ring: vec![0.0; n],
            next: 0,
            seen: 0,
            buf: vec![Complex::default(); n],
            bins: params.bins(),
        }
    }

    pub fn params(&self) -> SlipParams {
        self.params
    }

    /// Forgets the window (at an episode start).
    pub fn reset(&mut self) {
        self.seen = 0;
        self.next = 0;
    }

    /// Adds a sample; returns (μ_FFT, whether a full window existed).
    pub fn push(&mut self, sample: f64) -> (f64, bool) {
        let n = self.ring.len();
        self.ring[self.next] = sample;
        self.next = (self.next + 1) % n;
        self.seen += 1;
        if self.seen < n || self.bins.is_empty() {
            return (0.0, self.seen >= n);
        }
        // Oldest sample first: the window in time order.
        for (i, b) in self.buf.iter_mut().enumerate() {
            *b = Complex::new(self.ring[(self.next + i) % n], 0.0);
        }
        self.fft.process_with_scratch(&mut self.buf, &mut self.scratch);
        let sum: f64 = self.buf[self.bins.clone()].iter().map(|c| c.norm() / n as f64).sum();
        (sum / self.bins.clone().count() as f64, true)
    }
}

/// μ_FFT over a sensor topic's own samples (before any resampling): the window restarts after a
/// gap of more than 1.5 sample periods (dropped messages, the pause between episodes), so every
/// DFT is over evenly spaced samples and its bins mean the frequencies they are named for.
pub struct SourceSlip {
    slip: FftSlip,
    max_gap_ns: i64,
    last_ns: Option<i64>,
}

impl SourceSlip {
    pub fn new(params: SlipParams) -> Result<Self, SlipError> {
        params.check()?;
        Ok(Self {
            slip: FftSlip::new(params),
            max_gap_ns: (1.5e9 / params.rate_hz) as i64,
            last_ns: None,
        })
    }

    /// Adds the sample taken at `time_ns`; returns (μ_FFT, whether a full window existed).
    pub fn push(&mut self, time_ns: i64, sample: f64) -> (f64, bool) {
        if self.last_ns.is_some_and(|t| time_ns - t > self.max_gap_ns) {
            self.slip.reset();
        }
        self.last_ns = Some(time_ns);
        self.slip.push(sample)
    }
}

/// μ_FFT of every frame of a series at once: each window sliced from the series (the batch path;
/// `FftSlip::push` is the online one).
pub fn batch(params: SlipParams, series: &[f64]) -> Vec<(f64, bool)> {
    let probe = FftSlip::new(params);
    let (n, bins) = (probe.ring.len(), probe.bins.clone());
    let mut buf = vec![Complex::default(); n];
    let mut scratch = probe.scratch.clone();
    (0..series.len())
        .map(|t| {
            if t + 1 < n || bins.is_empty() {
                return (0.0, t + 1 >= n);
            }
            for (b, &x) in buf.iter_mut().zip(&series[t + 1 - n..=t]) {
                *b = Complex::new(x, 0.0);
            }
            probe.fft.process_with_scratch(&mut buf, &mut scratch);
            (
                buf[bins.clone()].iter().map(|c| c.norm() / n as f64).sum::<f64>()
                    / bins.clone().count() as f64,
                true,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |X_k| / N by the DFT's definition, summed directly: the independent reference.
    fn reference(window: &[f64], fs: f64, cutoff: f64) -> f64 {
        let n = window.len();
        let bins: Vec<usize> = (0..=n / 2).filter(|&k| k as f64 * fs / n as f64 > cutoff).collect();
        let mag = |k: usize| {
            let (mut re, mut im) = (0.0, 0.0);
            for (t, x) in window.iter().enumerate() {
                let a = -2.0 * std::f64::consts::PI * (k * t) as f64 / n as f64;
                re += x * a.cos();
                im += x * a.sin();
            }
            (re * re + im * im).sqrt() / n as f64
        };
        bins.iter().map(|&k| mag(k)).sum::<f64>() / bins.len() as f64
    }

    fn run(signal: impl Fn(usize) -> f64, frames: usize) -> (Vec<(f64, bool)>, Vec<f64>) {
        let mut s = FftSlip::new(SlipParams::default());
        let xs: Vec<f64> = (0..frames).map(signal).collect();
        (xs.iter().map(|&x| s.push(x)).collect(), xs)
    }

    #[test]
    fn bins_above_thirty_hertz_are_ten_to_sixteen() {
        assert_eq!(FftSlip::new(SlipParams::default()).bins, 10..=16);
    }

    #[test]
    fn a_35_hz_sinusoid_gives_the_analytic_value() {
        let a = 0.2;
        let (out, xs) =
            run(|t| a * (2.0 * std::f64::consts::PI * 35.0 * t as f64 / 100.0).sin(), 80);
        assert!(
            out[..31].iter().all(|&(v, full)| v == 0.0 && !full),
            "no value before a full window"
        );
        for t in 31..80 {
            let want = reference(&xs[t + 1 - 32..=t], 100.0, 30.0);
            assert!((out[t].0 - want).abs() < 1e-12, "frame {t}: {} vs {want}", out[t].0);
            assert!(out[t].1);
        }
        // 35 Hz is not a bin centre, yet most of its energy falls above the cut-off.
        assert!(out[79].0 > 0.2 * a / 7.0, "{}", out[79].0);
    }

    #[test]
    fn low_frequencies_give_only_their_leakage() {
        let sine =
            |f: f64| move |t: usize| (2.0 * std::f64::consts::PI * f * t as f64 / 100.0).sin();
        // A bin-centred 6.25 Hz sine (two periods per window) puts nothing above 30 Hz.
        let (centred, _) = run(sine(6.25), 64);
        assert!(centred[63].0 < 1e-12, "{}", centred[63].0);
        // 5 Hz is 1.6 periods per window: the rectangular window the definition implies leaks,
        // exactly as the DFT says, and far less than a 35 Hz sine of the same amplitude gives.
        let (low, xs) = run(sine(5.0), 64);
        assert!((low[63].0 - reference(&xs[32..], 100.0, 30.0)).abs() < 1e-12);
        let (high, _) = run(sine(35.0), 64);
        assert!(low[63].0 < high[63].0 / 5.0, "5 Hz {} vs 35 Hz {}", low[63].0, high[63].0);
    }

    #[test]
    fn a_step_gives_its_known_leakage() {
        // A step inside the window: the DFT of a window of zeros then ones has |X_k| = |sin(π k m / N) / sin(π k / N)|
        // for m ones; μ_FFT is the mean of those over k = 10…16, divided by N.
        let m = 12;
        let (out, xs) = run(|t| if t >= 32 - m { 1.0 } else { 0.0 }, 32);
        let closed: f64 = (10..=16)
            .map(|k| {
                let k = k as f64;
                ((std::f64::consts::PI * k * m as f64 / 32.0).sin()
                    / (std::f64::consts::PI * k / 32.0).sin())
                .abs()
            })
            .sum::<f64>()
            / 7.0
            / 32.0;
        assert!((out[31].0 - closed).abs() < 1e-12, "{} vs {closed}", out[31].0);
        assert!((out[31].0 - reference(&xs, 100.0, 30.0)).abs() < 1e-12);
    }

    #[test]
    fn a_rate_without_a_bin_above_the_cutoff_is_refused() {
        // 10 Hz: the highest bin is 5 Hz, below 30 Hz.
        let ten = SlipParams { rate_hz: 10.0, ..SlipParams::default() };
        assert!(ten.bins().is_empty());
        let e = ten.check().unwrap_err().to_string();
        assert!(e.contains("no bin above the 30 Hz cut-off") && e.contains("encode"), "{e}");
        assert!(SourceSlip::new(ten).is_err());
        // 60 Hz: the Nyquist bin is exactly 30 Hz, not above it.
        assert!(SlipParams { rate_hz: 60.0, ..SlipParams::default() }.check().is_err());
        assert_eq!(SlipParams { rate_hz: 62.0, ..SlipParams::default() }.bins(), 16..=16);
        assert!(SlipParams { window: 1, ..SlipParams::default() }.check().is_err());
    }

    #[test]
    fn the_source_window_restarts_after_a_gap() {
        let mut s = SourceSlip::new(SlipParams::default()).unwrap();
        let period = 10_000_000;
        for k in 0..32 {
            s.push(k * period, 0.0);
        }
        assert!(s.push(32 * period, 1.0).1, "a full window of evenly spaced samples");
        // 15 ms late is within 1.5 periods; 16 ms is a gap.
        assert!(s.push(32 * period + 15_000_000, 1.0).1);
        assert_eq!(s.push(32 * period + 31_000_000, 1.0), (0.0, false));
    }

    #[test]
    fn reset_starts_a_new_window() {
        let mut s = FftSlip::new(SlipParams::default());
        for t in 0..40 {
            s.push(t as f64);
        }
        s.reset();
        assert_eq!(s.push(1.0), (0.0, false));
    }
}
