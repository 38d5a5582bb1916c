//! Pictures of a cross-validation run (no text: the file names and the README say what they
//! show): ROC curves per affordance (tAGN blue, AGN orange, DAP green), and sample affordance maps
//! (the image, the four predicted maps, the four ground-truth regions, the explorations marked:
//! green a success, red a failure, blue the query's point).

use std::path::Path;

use taxel_torch::plot::Canvas;

use crate::auroc::Roc;
use crate::exploration::{ObjectEpisode, SIDE};
use crate::nets::Model;
use crate::train::Trained;
use crate::Error;

fn colour(model: Model) -> [u8; 3] {
    match model {
        Model::Tagn => [31, 119, 180],
        Model::Agn => [255, 127, 14],
        Model::Dap => [44, 160, 44],
    }
}

/// ROC curves of each model on one affordance, on the unit square with its diagonal.
pub fn roc_png(curves: &[(Model, Roc)], path: &Path) -> Result<(), Error> {
    let (side, margin) = (320usize, 20.0);
    let mut c = Canvas::new(side, side);
    let span = side as f64 - 2.0 * margin;
    let at = |fpr: f64, tpr: f64| (margin + fpr * span, side as f64 - margin - tpr * span);
    for k in 0..=4 {
        let t = k as f64 / 4.0;
        c.line(at(t, 0.0), at(t, 1.0), [230, 230, 230]);
        c.line(at(0.0, t), at(1.0, t), [230, 230, 230]);
    }
    c.line(at(0.0, 0.0), at(1.0, 1.0), [170, 170, 170]);
    for (model, roc) in curves {
        for k in 1..roc.fpr.len() {
            c.line(at(roc.fpr[k - 1], roc.tpr[k - 1]), at(roc.fpr[k], roc.tpr[k]), colour(*model));
        }
    }
    Ok(c.save(path)?)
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
        let tiles = 9;
        let mut c = Canvas::new(tiles * (SIDE + 4), SIDE);
        let x = &ep.explorations[q];
        for i in 0..SIDE * SIDE {
            let (u, v) = ((i % SIDE) as i64, (i / SIDE) as i64);
            c.put(u, v, [x.image[i * 3], x.image[i * 3 + 1], x.image[i * 3 + 2]]);
            for a in 0..4 {
                c.put(u + ((1 + a) * (SIDE + 4)) as i64, v, heat(maps[a * SIDE * SIDE + i]));
                if let Some(r) = &ep.regions {
                    let g = if r.affordances[a][i] {
                        255
                    } else if r.object[i] {
                        90
                    } else {
                        20
                    };
                    c.put(u + ((5 + a) * (SIDE + 4)) as i64, v, [g, g, g]);
                }
            }
        }
        let marks = ep.explorations[q - n..q]
            .iter()
            .map(|p| (p.point, if p.success { [40, 200, 60] } else { [220, 40, 40] }))
            .chain([(x.point, [40, 90, 255])]);
        for (point, col) in marks {
            for tile in 0..tiles {
                for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                    c.put(
                        point[0] as i64 + dx + (tile * (SIDE + 4)) as i64,
                        point[1] as i64 + dy,
                        col,
                    );
                }
            }
        }
        c.save(&dir.join(format!("{}-object{}-config{}.png", ep.shape, ep.object_id, ep.config)))?;
    }
    Ok(())
}
