//! Exploration datasets (LeRobot layout): one episode is one object in one mass configuration,
//! one frame one exploration in the order it was made. The columns are documented in the README
//! ("Exploration datasets"), so that a lab can write its own.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, AsArray, BooleanArray, Float32Array, Int64Array, RecordBatch, StringArray,
};
use arrow::datatypes::Int64Type;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use taxel_datasets::columns::{append_f32, encode_png, frames, image_bytes, image_column};
use taxel_datasets::{Dataset, DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks, Written};

use crate::image::decode_square_png;
use crate::Error;

/// Image and map side (pixels).
pub const SIDE: usize = 88;
/// Values of one tactile reading: two fingers' 4 × 4 taxels, (x, y, z) each.
pub const PADS: usize = 96;
/// The tactile column: the temporal difference of three successive readings (now − before,
/// before − the one before that), as `taxel_features::temporal` computes it.
pub const TACTILE: usize = 2 * PADS;

pub const OBJECT_ID: &str = "object_id";
pub const SHAPE: &str = "shape";
pub const CONFIG: &str = "config";
pub const IMAGE: &str = "observation.image";
pub const POINT: &str = "action";
pub const ACTION_TYPE: &str = "action_type";
pub const TACTILE_COLUMN: &str = "observation.tactile";
pub const FT: &str = "observation.ft";
pub const SUCCESS: &str = "success";
pub const WHY: &str = "why";

/// What an exploration tried.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionType {
    Grasp,
    PushTranslate,
    PushCw,
    PushCcw,
}

impl ActionType {
    pub const ALL: [ActionType; 4] =
        [Self::Grasp, Self::PushTranslate, Self::PushCw, Self::PushCcw];

    pub fn name(self) -> &'static str {
        match self {
            Self::Grasp => "grasp",
            Self::PushTranslate => "push_translate",
            Self::PushCw => "push_cw",
            Self::PushCcw => "push_ccw",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == s)
    }

    /// The column of this affordance's ground-truth region map.
    pub fn region_column(self) -> String {
        format!("region.{}", self.name())
    }
}

/// One exploration.
#[derive(Clone, Debug, PartialEq)]
pub struct Exploration {
    /// The top-down picture before acting, RGB, `SIDE` × `SIDE`.
    pub image: Vec<u8>,
    /// The manipulation point (u, v) in image pixels.
    pub point: [f32; 2],
    pub action: ActionType,
    /// `TACTILE` values.
    pub tactile: Vec<f32>,
    /// Force (x, y, z), torque (x, y, z).
    pub ft: [f32; 6],
    pub success: bool,
    pub why: String,
}

/// Ground truth of an episode, `SIDE` × `SIDE` masks: where the object is, and where each
/// affordance succeeds (by [`ActionType::index`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Regions {
    pub object: Vec<bool>,
    pub affordances: [Vec<bool>; 4],
}

impl Regions {
    /// The pixels an affordance can be tried at: the object for grasps, for pushes (along +x)
    /// the first object pixel of every row.
    pub fn candidates(&self, affordance: ActionType) -> Vec<usize> {
        match affordance {
            ActionType::Grasp => (0..SIDE * SIDE).filter(|&i| self.object[i]).collect(),
            _ => (0..SIDE)
                .filter_map(|v| (0..SIDE).map(|u| v * SIDE + u).find(|&i| self.object[i]))
                .collect(),
        }
    }
}

/// One object in one mass configuration, and its explorations in order.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectEpisode {
    pub object_id: i64,
    pub shape: String,
    pub config: i64,
    pub explorations: Vec<Exploration>,
    /// The ground truth, when known.
    pub regions: Option<Regions>,
}

/// The column of the object's mask.
pub const OBJECT_MASK: &str = "region.object";

/// The mask columns: the object's, then each affordance's region.
fn mask_columns() -> Vec<String> {
    std::iter::once(OBJECT_MASK.to_owned())
        .chain(ActionType::ALL.map(|a| a.region_column()))
        .collect()
}

fn features(regions: bool) -> IndexMap<String, Feature> {
    let mut f = IndexMap::new();
    f.insert(OBJECT_ID.to_owned(), Feature::new(Dtype::Int64, vec![1]));
    f.insert(SHAPE.to_owned(), Feature::new(Dtype::String, vec![1]));
    f.insert(CONFIG.to_owned(), Feature::new(Dtype::Int64, vec![1]));
    f.insert(IMAGE.to_owned(), Feature::new(Dtype::Image, vec![SIDE, SIDE, 3]));
    f.insert(POINT.to_owned(), Feature::new(Dtype::Float32, vec![2]));
    f.insert(ACTION_TYPE.to_owned(), Feature::new(Dtype::String, vec![1]));
    f.insert(TACTILE_COLUMN.to_owned(), Feature::new(Dtype::Float32, vec![TACTILE]));
    f.insert(FT.to_owned(), Feature::new(Dtype::Float32, vec![6]));
    f.insert(SUCCESS.to_owned(), Feature::new(Dtype::Bool, vec![1]));
    f.insert(WHY.to_owned(), Feature::new(Dtype::String, vec![1]));
    if regions {
        for column in mask_columns() {
            f.insert(column, Feature::new(Dtype::Image, vec![SIDE, SIDE, 1]));
        }
    }
    f
}

/// Writes `episodes` as an exploration dataset at `out` (10 fps: one frame an exploration); each
/// episode's task names its object and configuration, and `origin` (for the generator, its seed).
pub fn write(
    out: &Path,
    episodes: &[ObjectEpisode],
    origin: &str,
    provenance: Vec<(&str, serde_json::Value)>,
) -> Result<Written, Error> {
    let with_regions = episodes.iter().all(|e| e.regions.is_some());
    let features = features(with_regions);
    let mut writer = DatasetWriter::create(
        out,
        DatasetSpec {
            fps: 10,
            robot_type: Some("gripper with two XELA uSkin pads and an F/T sensor".into()),
            features: features.clone(),
            record_sources: false,
        },
    )?;
    for ep in episodes {
        let n = ep.explorations.len();
        let x = &ep.explorations;
        let mut cols: Vec<(String, ArrayRef)> = vec![
            (OBJECT_ID.into(), Arc::new(Int64Array::from(vec![ep.object_id; n]))),
            (SHAPE.into(), Arc::new(StringArray::from(vec![ep.shape.as_str(); n]))),
            (CONFIG.into(), Arc::new(Int64Array::from(vec![ep.config; n]))),
            (
                IMAGE.into(),
                image_column(
                    &x.iter().map(|e| encode_png(&e.image, SIDE, SIDE, 3)).collect::<Vec<_>>(),
                ),
            ),
            (
                POINT.into(),
                Arc::new(Float32Array::from(x.iter().flat_map(|e| e.point).collect::<Vec<_>>())),
            ),
            (
                ACTION_TYPE.into(),
                Arc::new(StringArray::from(x.iter().map(|e| e.action.name()).collect::<Vec<_>>())),
            ),
            (
                TACTILE_COLUMN.into(),
                Arc::new(Float32Array::from(
                    x.iter().flat_map(|e| e.tactile.iter().copied()).collect::<Vec<_>>(),
                )),
            ),
            (
                FT.into(),
                Arc::new(Float32Array::from(x.iter().flat_map(|e| e.ft).collect::<Vec<_>>())),
            ),
            (SUCCESS.into(), Arc::new(x.iter().map(|e| Some(e.success)).collect::<BooleanArray>())),
            (
                WHY.into(),
                Arc::new(StringArray::from(x.iter().map(|e| e.why.as_str()).collect::<Vec<_>>())),
            ),
        ];
        if let (true, Some(regions)) = (with_regions, &ep.regions) {
            let masks = std::iter::once(&regions.object).chain(&regions.affordances);
            for (column, mask) in mask_columns().into_iter().zip(masks) {
                let gray: Vec<u8> = mask.iter().map(|&on| if on { 255 } else { 0 }).collect();
                cols.push((column, image_column(&vec![encode_png(&gray, SIDE, SIDE, 1); n])));
            }
        }
        let task = format!(
            "explore {} (object {}, configuration {}; {origin})",
            ep.shape, ep.object_id, ep.config
        );
        writer.write_episode(&frames(&features, cols)?, FrameTasks::Same(&task), None)?;
    }
    for (key, value) in provenance {
        writer.set_provenance(key, value);
    }
    Ok(writer.finish()?)
}

fn strings<'a>(batch: &'a RecordBatch, name: &str, ds: &Dataset) -> Result<Vec<&'a str>, Error> {
    let col = batch.column_by_name(name).ok_or_else(|| ds.no_such_column(name))?;
    let s = col.as_string_opt::<i32>().ok_or_else(|| Error::Column {
        dataset: ds.root.clone(),
        column: name.to_owned(),
        expected: "text",
    })?;
    Ok((0..s.len()).map(|i| s.value(i)).collect())
}

fn floats(batch: &RecordBatch, name: &str, width: usize, ds: &Dataset) -> Result<Vec<f32>, Error> {
    let col = batch.column_by_name(name).ok_or_else(|| ds.no_such_column(name))?;
    let mut v = Vec::with_capacity(batch.num_rows() * width);
    append_f32(col.as_ref(), width, &mut v).map_err(|problem| taxel_datasets::Error::Column {
        path: ds.root.clone(),
        column: name.to_owned(),
        problem,
    })?;
    Ok(v)
}

fn image(
    col: &dyn Array,
    row: usize,
    channels: usize,
    name: &str,
    ds: &Dataset,
) -> Result<Vec<u8>, Error> {
    let bytes = image_bytes(col, row).ok_or_else(|| Error::Column {
        dataset: ds.root.clone(),
        column: name.to_owned(),
        expected: "PNG images",
    })?;
    decode_square_png(bytes, SIDE, channels).map_err(|problem| Error::Image {
        dataset: ds.root.clone(),
        column: name.to_owned(),
        row,
        problem,
    })
}

/// Every episode of an exploration dataset.
pub fn load(ds: &Dataset) -> Result<Vec<ObjectEpisode>, Error> {
    let regions = mask_columns().iter().all(|c| ds.info.feature(c).is_some());
    let mut out = Vec::with_capacity(ds.episodes.len());
    for ep in &ds.episodes {
        let b = ds.read_episode(ep.index, None)?;
        let n = b.num_rows();
        let ints = |name: &str| -> Result<Vec<i64>, Error> {
            let col = b.column_by_name(name).ok_or_else(|| ds.no_such_column(name))?;
            Ok(col
                .as_primitive_opt::<Int64Type>()
                .ok_or_else(|| Error::Column {
                    dataset: ds.root.clone(),
                    column: name.to_owned(),
                    expected: "int64",
                })?
                .values()
                .to_vec())
        };
        let (object, config, shape) = (ints(OBJECT_ID)?, ints(CONFIG)?, strings(&b, SHAPE, ds)?);
        let actions = strings(&b, ACTION_TYPE, ds)?;
        let (points, tactile, ft) = (
            floats(&b, POINT, 2, ds)?,
            floats(&b, TACTILE_COLUMN, TACTILE, ds)?,
            floats(&b, FT, 6, ds)?,
        );
        let success = b
            .column_by_name(SUCCESS)
            .and_then(|c| c.as_boolean_opt().cloned())
            .ok_or_else(|| Error::Column {
                dataset: ds.root.clone(),
                column: SUCCESS.into(),
                expected: "booleans",
            })?;
        let why = strings(&b, WHY, ds)?;
        let images = b.column_by_name(IMAGE).ok_or_else(|| ds.no_such_column(IMAGE))?;
        let mut explorations = Vec::with_capacity(n);
        for r in 0..n {
            let action = ActionType::parse(actions[r]).ok_or_else(|| Error::ActionType {
                dataset: ds.root.clone(),
                episode: ep.index,
                frame: r,
                found: actions[r].to_owned(),
            })?;
            explorations.push(Exploration {
                image: image(images.as_ref(), r, 3, IMAGE, ds)?,
                point: [points[2 * r], points[2 * r + 1]],
                action,
                tactile: tactile[r * TACTILE..(r + 1) * TACTILE].to_vec(),
                ft: ft[r * 6..(r + 1) * 6].try_into().expect("six values"),
                success: success.value(r),
                why: why[r].to_owned(),
            });
        }
        let regions = if regions && n > 0 {
            let mut masks = Vec::with_capacity(5);
            for column in mask_columns() {
                let c = b.column_by_name(&column).ok_or_else(|| ds.no_such_column(&column))?;
                masks.push(
                    image(c.as_ref(), 0, 1, &column, ds)?
                        .into_iter()
                        .map(|p| p > 127)
                        .collect::<Vec<bool>>(),
                );
            }
            let object = masks.remove(0);
            Some(Regions { object, affordances: masks.try_into().expect("four affordance masks") })
        } else {
            None
        };
        out.push(ObjectEpisode {
            object_id: object.first().copied().unwrap_or(0),
            shape: shape.first().map_or_else(String::new, |s| s.to_string()),
            config: config.first().copied().unwrap_or(0),
            explorations,
            regions,
        });
    }
    Ok(out)
}
