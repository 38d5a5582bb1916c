//! The area under the ROC curve as the Mann–Whitney statistic: the probability that a random
//! positive scores above a random negative, ties counting one half. One sort (O(n log n)), then
//! an exact count in integers (twice U, so that halves stay whole) and a single division, and the
//! ROC curve's points as scikit-learn's `roc_curve` gives them (collinear points dropped).

use serde::Serialize;

/// Why scores and labels give no AUROC.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AurocError {
    #[error("{scores} scores for {labels} labels")]
    Lengths { scores: usize, labels: usize },
    #[error("score {index} is {value}: AUROC needs finite scores")]
    NotFinite { index: usize, value: f64 },
    #[error("only {class} labels ({count} of them): AUROC needs positives and negatives")]
    OneClass { class: &'static str, count: usize },
}

/// Counts behind an AUROC, kept exact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Counts {
    pub positives: u64,
    pub negatives: u64,
    /// Twice the Mann–Whitney U of the positives: 2 · #(pos > neg) + #(pos = neg).
    pub twice_u: u128,
}

impl Counts {
    pub fn auroc(&self) -> f64 {
        self.twice_u as f64 / (2 * self.positives as u128 * self.negatives as u128) as f64
    }
}

/// The scores' order, ascending, after checking them.
fn sorted(scores: &[f64], labels: &[bool]) -> Result<Vec<usize>, AurocError> {
    if scores.len() != labels.len() {
        return Err(AurocError::Lengths { scores: scores.len(), labels: labels.len() });
    }
    if let Some((index, &value)) = scores.iter().enumerate().find(|(_, s)| !s.is_finite()) {
        return Err(AurocError::NotFinite { index, value });
    }
    let positives = labels.iter().filter(|&&l| l).count();
    match (positives, labels.len() - positives) {
        (0, count) => return Err(AurocError::OneClass { class: "negative", count }),
        (count, 0) => return Err(AurocError::OneClass { class: "positive", count }),
        _ => {}
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_unstable_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    Ok(order)
}

/// The exact counts of `scores` against `labels` (true: positive).
pub fn counts(scores: &[f64], labels: &[bool]) -> Result<Counts, AurocError> {
    Ok(counts_in_order(&sorted(scores, labels)?, scores, labels))
}

/// The exact counts and the ROC curve from one sort.
pub fn counts_and_roc(scores: &[f64], labels: &[bool]) -> Result<(Counts, Roc), AurocError> {
    let order = sorted(scores, labels)?;
    Ok((counts_in_order(&order, scores, labels), roc_in_order(&order, scores, labels)))
}

fn counts_in_order(order: &[usize], scores: &[f64], labels: &[bool]) -> Counts {
    let (mut positives, mut negatives, mut twice_u) = (0u64, 0u64, 0u128);
    let mut i = 0;
    while i < order.len() {
        // One group of equal scores: its positives beat every negative below it and tie with
        // the group's own negatives.
        let (mut p, mut q) = (0u64, 0u64);
        let mut j = i;
        while j < order.len() && scores[order[j]] == scores[order[i]] {
            if labels[order[j]] {
                p += 1
            } else {
                q += 1
            }
            j += 1;
        }
        twice_u += 2 * p as u128 * negatives as u128 + p as u128 * q as u128;
        positives += p;
        negatives += q;
        i = j;
    }
    Counts { positives, negatives, twice_u }
}

pub fn auroc(scores: &[f64], labels: &[bool]) -> Result<f64, AurocError> {
    Ok(counts(scores, labels)?.auroc())
}

/// ROC curve points, as scikit-learn's `roc_curve(..., drop_intermediate=True)` returns them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Roc {
    pub fpr: Vec<f64>,
    pub tpr: Vec<f64>,
    /// Descending; the first is +∞ (the curve starts at (0, 0)), written as null in JSON.
    pub thresholds: Vec<f64>,
}

pub fn roc_curve(scores: &[f64], labels: &[bool]) -> Result<Roc, AurocError> {
    Ok(roc_in_order(&sorted(scores, labels)?, scores, labels))
}

/// The ROC curve from the scores' ascending `order`.
fn roc_in_order(order: &[usize], scores: &[f64], labels: &[bool]) -> Roc {
    // One point per distinct score, descending: the cumulative positives and negatives above it.
    let (mut tps, mut fps, mut thresholds) = (Vec::new(), Vec::new(), Vec::new());
    let (mut tp, mut fp) = (0u64, 0u64);
    for k in (0..order.len()).rev() {
        let i = order[k];
        if labels[i] {
            tp += 1
        } else {
            fp += 1
        }
        if k == 0 || scores[order[k - 1]] != scores[i] {
            tps.push(tp);
            fps.push(fp);
            thresholds.push(scores[i]);
        }
    }
    // Keep the ends and every point where the curve bends (a non-zero second difference).
    let n = tps.len();
    let bends = |v: &[u64], k: usize| v[k + 1] as i128 - 2 * v[k] as i128 + v[k - 1] as i128 != 0;
    let keep: Vec<usize> =
        (0..n).filter(|&k| k == 0 || k + 1 == n || bends(&fps, k) || bends(&tps, k)).collect();
    let (p, q) = (tp as f64, fp as f64);
    let mut roc = Roc { fpr: vec![0.0], tpr: vec![0.0], thresholds: vec![f64::INFINITY] };
    for k in keep {
        roc.fpr.push(fps[k] as f64 / q);
        roc.tpr.push(tps[k] as f64 / p);
        roc.thresholds.push(thresholds[k]);
    }
    roc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_cases() {
        // Every positive above every negative, and the reverse.
        assert_eq!(auroc(&[0.1, 0.2, 0.8, 0.9], &[false, false, true, true]).unwrap(), 1.0);
        assert_eq!(auroc(&[0.9, 0.8, 0.2, 0.1], &[false, false, true, true]).unwrap(), 0.0);
        // Pairs (pos, neg): (0.8, 0.1) win, (0.8, 0.9) lose, (0.4, 0.1) win, (0.4, 0.9) lose: 1/2.
        assert_eq!(auroc(&[0.1, 0.4, 0.8, 0.9], &[false, true, true, false]).unwrap(), 0.5);
        // 3 positives, 2 negatives, one tie: 0.9 beats both negatives (2), 0.7 beats both (2),
        // the positive 0.5 beats 0.3 and ties the negative 0.5 (1.5): U = 5.5 of 6 pairs.
        let (s, l) = ([0.9, 0.5, 0.5, 0.3, 0.7], [true, true, false, false, true]);
        let c = counts(&s, &l).unwrap();
        assert_eq!((c.positives, c.negatives, c.twice_u), (3, 2, 11));
        assert_eq!(c.auroc(), 11.0 / 12.0);
    }

    #[test]
    fn all_tied_scores_give_one_half() {
        assert_eq!(auroc(&[0.3; 7], &[true, false, true, false, false, true, true]).unwrap(), 0.5);
    }

    #[test]
    fn degenerate_inputs_are_errors_not_numbers() {
        assert_eq!(
            auroc(&[0.1, 0.2], &[true, true]),
            Err(AurocError::OneClass { class: "positive", count: 2 })
        );
        assert_eq!(
            auroc(&[0.1, 0.2], &[false, false]),
            Err(AurocError::OneClass { class: "negative", count: 2 })
        );
        assert!(matches!(
            auroc(&[0.1, f64::NAN], &[true, false]),
            Err(AurocError::NotFinite { index: 1, .. })
        ));
        assert!(matches!(auroc(&[0.1], &[true, false]), Err(AurocError::Lengths { .. })));
        assert!(matches!(auroc(&[], &[]), Err(AurocError::OneClass { .. })));
    }

    /// scikit-learn's documented example: roc_curve([1, 1, 2, 2], [0.1, 0.4, 0.35, 0.8]) gives
    /// fpr [0, 0, 0.5, 0.5, 1], tpr [0, 0.5, 0.5, 1, 1], thresholds [inf, 0.8, 0.4, 0.35, 0.1].
    #[test]
    fn roc_points_match_scikit_learns_example() {
        let roc = roc_curve(&[0.1, 0.4, 0.35, 0.8], &[false, false, true, true]).unwrap();
        assert_eq!(roc.fpr, vec![0.0, 0.0, 0.5, 0.5, 1.0]);
        assert_eq!(roc.tpr, vec![0.0, 0.5, 0.5, 1.0, 1.0]);
        assert_eq!(roc.thresholds, vec![f64::INFINITY, 0.8, 0.4, 0.35, 0.1]);
        assert_eq!(auroc(&[0.1, 0.4, 0.35, 0.8], &[false, false, true, true]).unwrap(), 0.75);
        // Collinear points are dropped: four positives in a row are one segment.
        let roc = roc_curve(&[0.9, 0.8, 0.7, 0.6, 0.1], &[true, true, true, true, false]).unwrap();
        assert_eq!(roc.tpr, vec![0.0, 0.25, 1.0, 1.0]);
    }
}
