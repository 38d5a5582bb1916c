//! Pictures of a cross-validation run, each titled with what it shows: ROC curves per
//! affordance (one per model, AUROC in the legend, chance dashed), and sample affordance maps
//! (the image, the four predicted maps, the four ground-truth regions, the explorations marked).

use std::path::Path;

use taxel_plot::{Chart, Mark, Strip, Tile};

use crate::auroc::Roc;
use crate::cv::Protocol;
use crate::exploration::{ActionType, ObjectEpisode, SIDE};
use crate::nets::Model;
use crate::train::Trained;
use crate::Error;

/// A model's pooled ROC curve on one affordance, with its AUROC.
pub struct ModelRoc {
    pub model: crate::cv::Predictor,
    pub roc: Roc,
    pub auroc: f64,
}

/// ROC curves of each model on `affordance`, on the unit square with chance's diagonal.
pub fn roc_chart(
    curves: &[ModelRoc],
    affordance: ActionType,
    protocol: Protocol,
    explorations: usize,
    folds: usize,
) -> Chart {
    let title = format!(
        "ROC, {} ({} protocol, {explorations} explorations, {folds} folds pooled)",
        affordance.name(),
        protocol.name()
    );
    let mut chart = Chart::new(title, "false-positive rate", "true-positive rate")
        .x_range(0.0, 1.0)
        .y_range(0.0, 1.0)
        .size(640, 600)
        .series(Some("chance"), Mark::Reference, vec![(0.0, 0.0), (1.0, 1.0)]);
    for c in curves {
        let name = format!("{} (AUROC {:.3})", c.model.label(), c.auroc);
        let points = c.roc.fpr.iter().copied().zip(c.roc.tpr.iter().copied()).collect();
        chart = chart.series(Some(&name), Mark::Line, points);
    }
    chart
}

/// A value in [0, 1] on a dark-to-bright heat scale.
fn heat(v: f32) -> [u8; 3] {
    let v = v.clamp(0.0, 1.0);
    [
        (255.0 * (1.5 * v).min(1.0)) as u8,
        (255.0 * (1.5 * v - 0.5).clamp(0.0, 1.0)) as u8,
        (255.0 * (3.0 * v - 2.0).clamp(0.0, 1.0)) as u8,
    ]
}

/// The marks on every tile: the previous explorations (green a success, red a failure) and the
/// query's point (blue).
const MARKS: &str =
    "Marks: green a successful exploration, red a failed one, blue the query's point. Maps: bright = likely.";

/// One query's strip: its image, the predicted maps and, where known, the ground-truth regions.
pub fn maps_strip(ep: &ObjectEpisode, query: usize, n: usize, maps: &[f32], model: Model) -> Strip {
    let x = &ep.explorations[query];
    let title = format!(
        "Affordance maps of {} object {} (configuration {}), {}, after {n} explorations",
        ep.shape,
        ep.object_id,
        ep.config,
        model.label()
    );
    let marks: Vec<([f32; 2], [u8; 3])> = ep.explorations[query - n..query]
        .iter()
        .map(|p| (p.point, if p.success { [40, 200, 60] } else { [220, 40, 40] }))
        .chain([(x.point, [40, 90, 255])])
        .collect();
    let tile = |caption: String, pixel: &dyn Fn(usize) -> [u8; 3]| {
        let mut rgb: Vec<u8> = (0..SIDE * SIDE).flat_map(pixel).collect();
        for (point, colour) in &marks {
            for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (u, v) = (point[0] as i64 + dx, point[1] as i64 + dy);
                if (0..SIDE as i64).contains(&u) && (0..SIDE as i64).contains(&v) {
                    let at = (v as usize * SIDE + u as usize) * 3;
                    rgb[at..at + 3].copy_from_slice(colour);
                }
            }
        }
        Tile { caption, width: SIDE as u32, height: SIDE as u32, rgb }
    };
    let mut strip = Strip::new(title, MARKS, 2)
        .tile(tile("image".into(), &|i| [x.image[i * 3], x.image[i * 3 + 1], x.image[i * 3 + 2]]));
    for a in ActionType::ALL {
        let map = &maps[a.index() * SIDE * SIDE..(a.index() + 1) * SIDE * SIDE];
        strip = strip.tile(tile(format!("{}\npredicted", a.name()), &|i| heat(map[i])));
    }
    if let Some(r) = &ep.regions {
        for a in ActionType::ALL {
            let region = &r.affordances[a.index()];
            strip = strip.tile(tile(format!("{}\nground truth", a.name()), &|i| {
                let g = if region[i] {
                    255
                } else if r.object[i] {
                    90
                } else {
                    20
                };
                [g, g, g]
            }));
        }
    }
    strip
}

/// For the first three episodes: the first query with `n` previous explorations, as one strip.
pub fn sample_maps(
    episodes: &[&ObjectEpisode],
    trained: &Trained,
    n: usize,
    dir: &Path,
) -> Result<(), Error> {
    let predictions = trained.predict(episodes, n);
    let mut done: Vec<usize> = Vec::new();
    for (e, q, maps) in predictions {
        if done.contains(&e) || done.len() == 3 {
            continue;
        }
        done.push(e);
        let ep = episodes[e];
        let strip = maps_strip(ep, q, n, &maps, trained.model);
        let name = format!("{}-object{}-config{}.png", ep.shape, ep.object_id, ep.config);
        taxel_plot::png(&strip, &dir.join(name))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{episode, SynthOptions};

    #[test]
    fn the_roc_chart_names_the_affordance_protocol_and_each_models_auroc() {
        let roc = Roc { fpr: vec![0.0, 0.3, 1.0], tpr: vec![0.0, 0.8, 1.0], thresholds: vec![] };
        let curves =
            [ModelRoc { model: crate::cv::Predictor::Network(Model::Tagn), roc, auroc: 0.8125 }];
        let chart = roc_chart(&curves, ActionType::PushCw, Protocol::Unseen, 5, 5);
        let expected = [
            "ROC, push_cw (unseen protocol, 5 explorations, 5 folds pooled)",
            "false-positive rate",
            "true-positive rate",
            "chance",
            "tAGN (AUROC 0.812)",
        ];
        assert_eq!(taxel_plot::missing_words(&chart, &expected).unwrap(), Vec::<String>::new());
    }

    #[test]
    fn a_maps_strip_captions_every_tile() {
        let ep = episode(&SynthOptions { objects: 1, explorations: 6, seed: 3 }, 0, 1);
        let maps = vec![0.5; 4 * SIDE * SIDE];
        let strip = maps_strip(&ep, 5, 5, &maps, Model::Agn);
        let words = taxel_plot::svg_words(&taxel_plot::svg(&strip).unwrap());
        let title = format!(
            "Affordance maps of {} object {} (configuration {}), AGN, after 5 explorations",
            ep.shape, ep.object_id, ep.config
        );
        assert!(words.contains(&title), "{words:?}");
        assert!(words.contains(&MARKS.to_owned()));
        for a in ActionType::ALL {
            assert!(words.contains(&a.name().to_owned()), "{} not in {words:?}", a.name());
        }
        assert_eq!(words.iter().filter(|w| *w == "predicted").count(), 4);
        assert_eq!(words.iter().filter(|w| *w == "ground truth").count(), 4);
        assert!(words.contains(&"image".to_owned()));
    }
}
