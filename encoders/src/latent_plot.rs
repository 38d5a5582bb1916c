//! A 2-D picture of a latent space (seed 001, Fig. 9): codes projected on their first two
//! principal components, one colour per label, with its legend.

use taxel_plot::{style, Chart, Mark};
use tch::{Kind, Tensor};

use crate::Error;

/// The first two principal components of `codes` (rows × width), centred.
pub fn pca_2d(codes: &[f32], width: usize) -> Result<Vec<[f32; 2]>, Error> {
    let x = Tensor::from_slice(codes).view([-1, width as i64]);
    let centred = &x - x.mean_dim(0, true, Kind::Float);
    let (_, _, v) =
        centred.f_svd(true, true).map_err(|e| Error::torch("PCA of the latent codes", e))?;
    let k = (width as i64).min(2);
    let proj = centred.matmul(&v.narrow(1, 0, k));
    let v: Vec<f32> = Vec::try_from(proj.flatten(0, -1))
        .map_err(|e| Error::torch("PCA of the latent codes", e))?;
    Ok(v.chunks(k as usize).map(|c| [c[0], c.get(1).copied().unwrap_or(0.0)]).collect())
}

/// The scatter of `points` coloured by their `labels` (the first eight labels in colour, any
/// others together in grey), titled with `subject`; and its legend (label, RGB) in colour order.
pub fn scatter(
    points: &[[f32; 2]],
    labels: &[String],
    subject: &str,
) -> (Chart, Vec<(String, [u8; 3])>) {
    let mut names: Vec<&String> = Vec::new();
    for l in labels {
        if !names.contains(&l) {
            names.push(l);
        }
    }
    let coloured = names.len().min(style::PALETTE.len());
    let mut groups: Vec<Vec<(f64, f64)>> = vec![Vec::new(); coloured + 1];
    for (p, l) in points.iter().zip(labels) {
        let g = names.iter().position(|n| *n == l).unwrap_or(0).min(coloured);
        groups[g].push((p[0] as f64, p[1] as f64));
    }
    let mut chart = Chart::new(
        format!("Latent codes of {subject}"),
        "first principal component",
        "second principal component",
    )
    .size(720, 640);
    let mut legend = Vec::new();
    for (g, points) in groups.into_iter().enumerate() {
        if g < coloured {
            chart = chart.series(Some(names[g]), Mark::Dots, points);
            let c = style::colour(g);
            legend.push((names[g].clone(), [c.0, c.1, c.2]));
        } else if !points.is_empty() {
            let others = format!("{} other labels", names.len() - coloured);
            chart = chart.series(Some(&others), Mark::Dots, points);
        }
    }
    (chart, legend)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pca_finds_the_direction_of_largest_spread() {
        // Points along (1, 1, 0) with a little spread along (0, 0, 1).
        let codes: Vec<f32> = (0..50)
            .flat_map(|i| {
                let t = i as f32 - 25.0;
                [t, t, 0.01 * (i % 3) as f32]
            })
            .collect();
        let p = pca_2d(&codes, 3).unwrap();
        let first: Vec<f32> = p.iter().map(|q| q[0].abs()).collect();
        // The first point sits at t = -25, 24.5 below the mean of t: |projection| = 24.5·√2.
        assert!((first[0] - 24.5 * 2f32.sqrt()).abs() < 1e-3, "{}", first[0]);
        assert!(p.iter().all(|q| q[1].abs() < 0.05));
    }

    #[test]
    fn the_scatter_names_its_data_axes_and_labels() {
        let labels: Vec<String> = (0..30)
            .map(|i| if i < 20 { format!("task {}", i % 2) } else { format!("t{i}") })
            .collect();
        let points: Vec<[f32; 2]> = (0..30).map(|i| [i as f32, (i % 7) as f32]).collect();
        let (chart, legend) = scatter(&points, &labels, "xela-grasps by task");
        assert_eq!(legend.len(), 8);
        let expected = [
            "Latent codes of xela-grasps by task",
            "first principal component",
            "second principal component",
            "task 0",
            "task 1",
            "4 other labels",
        ];
        assert_eq!(taxel_plot::missing_words(&chart, &expected).unwrap(), Vec::<String>::new());
    }
}
