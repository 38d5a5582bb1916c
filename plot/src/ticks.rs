//! Tick values written as a reader would: as many decimals as the value needs, no more.

/// `v` on an axis spanning `span`: no more decimals than the value needs at that scale
/// (0.25 stays 0.25, 20000 stays 20000), and a power of ten where plain digits get long.
pub fn label(v: f64, span: f64) -> String {
    let span = span.abs();
    if v == 0.0 || v.abs() < span * 1e-9 {
        return "0".into();
    }
    if v.abs() >= 1e6 || v.abs() < 1e-4 {
        return format!("{v:.1e}").replace(".0e", "e");
    }
    let tolerance = span.max(1e-12) * 1e-6;
    let decimals = (0..=6)
        .find(|&d| {
            let scale = 10f64.powi(d);
            ((v * scale).round() / scale - v).abs() <= tolerance
        })
        .unwrap_or(6) as usize;
    format!("{v:.decimals$}")
}

/// `(lo, hi)` of the finite values, padded a twentieth each side; a flat or empty range opens to
/// a unit around its value.
pub fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = (hi - lo) / 20.0;
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_those_the_value_needs() {
        assert_eq!(label(20_000.0, 30_000.0), "20000");
        assert_eq!(label(0.25, 1.0), "0.25");
        assert_eq!(label(0.5, 1.0), "0.5");
        assert_eq!(label(0.004, 0.01), "0.004");
        assert_eq!(label(-0.0, 1.0), "0");
        assert_eq!(label(1e-17, 1.0), "0");
        assert_eq!(label(2.5e7, 5e7), "2.5e7");
        assert_eq!(label(3e6, 5e6), "3e6");
        assert_eq!(label(2e-5, 1e-4), "2e-5");
    }

    #[test]
    fn ranges_pad_and_open_flat_data() {
        assert_eq!(padded([0.0, 10.0].into_iter()), (-0.5, 10.5));
        assert_eq!(padded([3.0, 3.0].into_iter()), (2.5, 3.5));
        assert_eq!(padded([f64::NAN].into_iter()), (0.0, 1.0));
    }
}
