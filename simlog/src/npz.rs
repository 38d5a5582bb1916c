//! NumPy logs: an `.npz` archive, one `.npy` file, or a directory of `.npy` files (array names
//! are member names or relative paths without `.npy`). A TOML map says how arrays form episodes
//! and which column each becomes; without one, taxel infers the common layouts and says so.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use indexmap::IndexMap;
use ndarray::ArrayD;
use ndarray_npy::{NpzReader, ReadableElement};
use serde::Deserialize;

use super::episode::{self, EpisodeLog, Imported, LogArray, LogSource, Values};
use super::SimOptions;
use crate::npy_header::{self, NPZ_MEMBER_BYTES};
use crate::Error;

/// The `--map` file.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArrayMap {
    /// How arrays form episodes; inferred when absent.
    pub layout: Option<NpzLayout>,
    /// `keys` layout: where the episode number sits in an array name, e.g. `episode_{k}/{name}`.
    pub key: Option<String>,
    /// `flat` layout: arrays whose nonzero rows end an episode (default: the `next.done` and
    /// `next.truncated` arrays).
    pub cut: Option<Vec<String>>,
    /// `episode-axis` layout: an array of each episode's number of steps (rows past it are padding).
    pub lengths: Option<String>,
    pub fps: Option<u32>,
    pub task: Option<String>,
    /// Array name (without its episode part) → dataset column, or `"skip"`.
    #[serde(default)]
    pub columns: IndexMap<String, String>,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum NpzLayout {
    /// One array per episode and name: `ep0_qpos`, `episode_3/actions`.
    Keys,
    /// Every array has a leading episode axis: `[episodes, steps, ...]`.
    EpisodeAxis,
    /// One long run of steps, cut into episodes at termination flags.
    Flat,
}

impl ArrayMap {
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        toml::from_str(&text).map_err(|e| {
            Error::malformed(
                path,
                e.span().map_or(0, |s| s.start as u64),
                "an array map (TOML)",
                e.message().to_owned(),
            )
        })
    }
}

/// The column an array becomes when the map does not say.
fn column_for(name: &str) -> String {
    let leaf = name.rsplit('/').next().unwrap_or(name);
    match leaf {
        "ctrl" | "action" | "actions" | "act" => "action".into(),
        "reward" | "rewards" | "rew" => "next.reward".into(),
        "terminal" | "terminals" | "terminated" | "terminations" | "done" | "dones" => {
            "next.done".into()
        }
        "timeout" | "timeouts" | "truncated" | "truncations" => "next.truncated".into(),
        "observation" | "observations" | "obs" | "state" => "observation.state".into(),
        "next_observations" | "next_obs" => NEXT_OBSERVATIONS.into(),
        _ => match name.strip_prefix("infos/").or_else(|| name.strip_prefix("info/")) {
            Some(rest) => format!("info.{}", rest.replace('/', ".")),
            None => format!("observation.{}", name.replace('/', ".")),
        },
    }
}

/// Not a column: the source of each episode's final observation in a flat log.
const NEXT_OBSERVATIONS: &str = "(final observations)";

enum Source {
    /// The archive twice: ndarray-npy reads the arrays, the zip reader their sizes and headers
    /// first ([`npy_header`]).
    Npz(Box<NpzReader<File>>, Box<zip::ZipArchive<File>>, PathBuf),
    Npy(Vec<(String, PathBuf)>),
}

fn to_log<T: Copy>(a: ArrayD<T>, wrap: fn(Vec<T>) -> Values) -> LogArray {
    let dims = a.shape().to_vec();
    LogArray::new(wrap(a.iter().copied().collect()), &dims)
}

fn widen<T: Into<i64>>(v: Vec<T>) -> Values {
    Values::I64(v.into_iter().map(Into::into).collect())
}

/// Something that reads one array as a given element type, failing on another dtype.
trait ReadAs {
    fn read<T: ReadableElement>(&mut self) -> Option<ArrayD<T>>;
}

struct Member<'a>(&'a mut NpzReader<File>, &'a str);

impl ReadAs for Member<'_> {
    fn read<T: ReadableElement>(&mut self) -> Option<ArrayD<T>> {
        self.0.by_name::<ndarray::OwnedRepr<T>, ndarray::IxDyn>(self.1).ok()
    }
}

impl ReadAs for &Path {
    fn read<T: ReadableElement>(&mut self) -> Option<ArrayD<T>> {
        ndarray_npy::read_npy::<_, ArrayD<T>>(*self).ok()
    }
}

/// Tries each dtype NumPy logs are written in.
fn any_dtype(r: &mut impl ReadAs) -> Option<LogArray> {
    r.read::<f64>()
        .map(|a| to_log(a, Values::F64))
        .or_else(|| r.read::<f32>().map(|a| to_log(a, Values::F32)))
        .or_else(|| r.read::<i64>().map(|a| to_log(a, Values::I64)))
        .or_else(|| r.read::<i32>().map(|a| to_log(a, widen)))
        .or_else(|| r.read::<i16>().map(|a| to_log(a, widen)))
        .or_else(|| r.read::<i8>().map(|a| to_log(a, widen)))
        .or_else(|| r.read::<u32>().map(|a| to_log(a, widen)))
        .or_else(|| r.read::<u16>().map(|a| to_log(a, widen)))
        .or_else(|| r.read::<u8>().map(|a| to_log(a, widen)))
        .or_else(|| r.read::<bool>().map(|a| to_log(a, Values::Bool)))
}

const UNREADABLE: &str =
    "not a numeric or boolean array (float16, complex, object and string arrays are not read)";

impl Source {
    fn open(path: &Path) -> Result<Self, Error> {
        if path.is_dir() {
            let mut found = Vec::new();
            collect_npy(path, path, &mut found)?;
            found.sort();
            if found.is_empty() {
                return Err(Error::array(path, "*.npy", "the directory holds no .npy file"));
            }
            return Ok(Source::Npy(found));
        }
        if path.extension().is_some_and(|e| e == "npy") {
            let name =
                path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            return Ok(Source::Npy(vec![(name, path.to_owned())]));
        }
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let not_npz = |e: &dyn std::fmt::Display| {
            Error::malformed(path, 0, "a NumPy .npz archive", e.to_string())
        };
        let npz = NpzReader::new(file).map_err(|e| not_npz(&e))?;
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let zip = zip::ZipArchive::new(file).map_err(|e| not_npz(&e))?;
        Ok(Source::Npz(Box::new(npz), Box::new(zip), path.to_owned()))
    }

    fn names(&mut self) -> Result<Vec<String>, Error> {
        match self {
            Source::Npz(z, _, path) => Ok(z
                .names()
                .map_err(|e| Error::malformed(path, 0, "a NumPy .npz archive", e.to_string()))?
                .into_iter()
                .map(|n| n.trim_end_matches(".npy").to_owned())
                .collect()),
            Source::Npy(files) => Ok(files.iter().map(|f| f.0.clone()).collect()),
        }
    }

    fn load(&mut self, name: &str) -> Result<LogArray, Error> {
        match self {
            Source::Npz(z, zip, path) => {
                let member = format!("{name}.npy");
                let entry = zip.by_name(&member).map_err(|e| Error::array(path, name, e))?;
                let size = entry.size();
                if size > NPZ_MEMBER_BYTES {
                    let problem = format!(
                        "{size} bytes, over the limit of {NPZ_MEMBER_BYTES} bytes for one member \
                         of an .npz (a folder of .npy files has none)"
                    );
                    return Err(Error::array(path, name, problem));
                }
                npy_header::check(entry, size).map_err(|e| Error::array(path, name, e))?;
                any_dtype(&mut Member(z, &member))
                    .ok_or_else(|| Error::array(path, name, UNREADABLE))
            }
            Source::Npy(files) => {
                let path =
                    files.iter().find(|f| f.0 == name).map(|f| f.1.clone()).expect("a listed name");
                let file = File::open(&path).map_err(|e| Error::io(&path, e))?;
                let size = file.metadata().map_err(|e| Error::io(&path, e))?.len();
                npy_header::check(file, size).map_err(|e| Error::array(&path, name, e))?;
                any_dtype(&mut path.as_path()).ok_or_else(|| Error::array(&path, name, UNREADABLE))
            }
        }
    }
}

fn collect_npy(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) -> Result<(), Error> {
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let p = e.map_err(|e| Error::io(dir, e))?.path();
        if p.is_dir() {
            collect_npy(root, &p, out)?;
        } else if p.extension().is_some_and(|x| x == "npy") {
            let rel = p.strip_prefix(root).unwrap_or(&p).with_extension("");
            out.push((rel.to_string_lossy().replace('\\', "/"), p));
        }
    }
    Ok(())
}

/// Where the episode number sits in an array name: `ep{k}_{name}` is `ep`, number, `_`, name.
#[derive(Debug)]
struct KeyPattern {
    text: String,
    pre: String,
    mid: String,
    post: String,
    number_first: bool,
}

/// The patterns tried when no map gives one.
const KNOWN_KEYS: [&str; 6] = [
    "ep{k}_{name}",
    "episode_{k}/{name}",
    "episode_{k}_{name}",
    "episode{k}/{name}",
    "traj{k}_{name}",
    "trajectory_{k}/{name}",
];

impl KeyPattern {
    fn parse(text: &str) -> Option<Self> {
        let (k, n) = (text.find("{k}")?, text.find("{name}")?);
        let (first, second, flen, slen) = if k < n { (k, n, 3, 6) } else { (n, k, 6, 3) };
        let mid = text.get(first + flen..second)?;
        Some(Self {
            text: text.into(),
            pre: text[..first].into(),
            mid: mid.into(),
            post: text[second + slen..].into(),
            number_first: k < n,
        })
    }

    /// (episode number, name) of a key that matches.
    fn split<'a>(&self, key: &'a str) -> Option<(usize, &'a str)> {
        let body = key.strip_prefix(self.pre.as_str())?.strip_suffix(self.post.as_str())?;
        let (number, name) = if self.number_first {
            let digits = body.len() - body.trim_start_matches(|c: char| c.is_ascii_digit()).len();
            (&body[..digits], body[digits..].strip_prefix(self.mid.as_str())?)
        } else {
            let digits = body.len() - body.trim_end_matches(|c: char| c.is_ascii_digit()).len();
            (
                &body[body.len() - digits..],
                body[..body.len() - digits].strip_suffix(self.mid.as_str())?,
            )
        };
        (!name.is_empty()).then_some(())?;
        Some((number.parse().ok()?, name))
    }
}

pub fn import(path: &Path, out: &Path, opts: &SimOptions) -> Result<Imported, Error> {
    let map = match &opts.map {
        Some(p) => ArrayMap::read(p)?,
        None => ArrayMap::default(),
    };
    let mut src = Source::open(path)?;
    let names = src.names()?;
    let mut notes = Vec::new();
    let given = opts.map.as_ref().map(|p| format!("the map {}", p.display()));
    let how = |what: &str| {
        given.clone().map_or_else(|| format!("{what} (inferred)"), |g| format!("{what} ({g})"))
    };

    let pattern = match (&map.key, map.layout) {
        (Some(k), _) => Some(
            KeyPattern::parse(k)
                .ok_or_else(|| Error::KeyPattern { path: path.to_owned(), pattern: k.clone() })?,
        ),
        (None, None | Some(NpzLayout::Keys)) => KNOWN_KEYS
            .iter()
            .filter_map(|p| KeyPattern::parse(p))
            .find(|p| names.iter().all(|n| p.split(n).is_some())),
        _ => None,
    };
    let layout = match (map.layout, &pattern) {
        (Some(l), _) => l,
        (None, Some(_)) => NpzLayout::Keys,
        (None, None) => NpzLayout::Flat,
    };
    let column = |base: &str| map.columns.get(base).cloned().unwrap_or_else(|| column_for(base));
    let mut listed = BTreeMap::new();

    let episodes: Vec<Result<EpisodeLog, Error>> = match layout {
        NpzLayout::Keys => {
            let pattern =
                pattern.ok_or_else(|| Error::KeysWithoutPattern { path: path.to_owned() })?;
            notes.push(how(&format!("one array per episode and name, keys {}", pattern.text)));
            let mut by_episode: BTreeMap<usize, Vec<(String, String)>> = BTreeMap::new();
            for n in &names {
                let (k, base) = pattern.split(n).ok_or_else(|| {
                    Error::array(
                        path,
                        n,
                        format!("does not match the key pattern {}", pattern.text),
                    )
                })?;
                by_episode.entry(k).or_default().push((n.clone(), base.to_owned()));
            }
            let mut out = Vec::new();
            for members in by_episode.values() {
                let mut arrays = Vec::new();
                for (full, base) in members {
                    let c = column(base);
                    listed.insert(base.clone(), c.clone());
                    if c != "skip" {
                        arrays.push((c, full.clone(), src.load(full)?));
                    }
                }
                out.push(episode_from(path, arrays));
            }
            out
        }
        NpzLayout::Flat => {
            let mut arrays = Vec::new();
            for n in &names {
                let c = column(n);
                listed.insert(n.clone(), c.clone());
                if c != "skip" {
                    arrays.push((c, n.clone(), src.load(n)?));
                }
            }
            flat_episodes(path, arrays, map.cut.as_deref(), &mut notes)?
        }
        NpzLayout::EpisodeAxis => {
            let mut arrays = Vec::new();
            for n in names.iter().filter(|&n| Some(n) != map.lengths.as_ref()) {
                let c = column(n);
                listed.insert(n.clone(), c.clone());
                if c != "skip" {
                    arrays.push((c, n.clone(), src.load(n)?));
                }
            }
            let lengths =
                map.lengths.as_ref().map(|n| src.load(n).map(|a| a.values.as_f64())).transpose()?;
            notes.push(how("a leading episode axis on every array"));
            axis_episodes(path, arrays, lengths)?
        }
    };
    for (array, c) in &listed {
        let from = if map.columns.contains_key(array) { "from the map" } else { "inferred" };
        notes.push(format!("{array} -> {c} ({from})"));
    }
    let task = opts.task.clone().or(map.task.clone()).unwrap_or_else(|| "simulation".into());
    let format = if matches!(src, Source::Npz(..)) { "npz" } else { "npy" };
    let src = LogSource {
        path,
        format,
        task: &task,
        fps: opts.fps.or(map.fps),
        provenance: serde_json::json!({"layout": format!("{layout:?}")}),
        notes,
    };
    episode::write(out, src, episodes)
}

/// An episode from (column, source, array) triples; a next-observations array lends its last row
/// to `observation.state` as the final observation.
fn episode_from(path: &Path, arrays: Vec<(String, String, LogArray)>) -> Result<EpisodeLog, Error> {
    let mut log = EpisodeLog::default();
    let mut next = None;
    for (c, source, a) in arrays {
        if c == NEXT_OBSERVATIONS {
            next = Some(a);
        } else {
            log.insert(c, source, a);
        }
    }
    if let (Some(next), Some((_, obs))) = (next, log.columns.get_mut("observation.state")) {
        if next.rows > 0 && next.rows == obs.rows {
            obs.append(&next.rows(next.rows - 1, next.rows))
                .map_err(|e| Error::array(path, "next_observations", e))?;
        }
    }
    Ok(log)
}

fn flat_episodes(
    path: &Path,
    arrays: Vec<(String, String, LogArray)>,
    cut: Option<&[String]>,
    notes: &mut Vec<String>,
) -> Result<Vec<Result<EpisodeLog, Error>>, Error> {
    if let Some(cut) = cut {
        for n in cut {
            if !arrays.iter().any(|a| &a.1 == n) {
                return Err(Error::array(path, n, "named in `cut` but not in the log"));
            }
        }
    }
    let rows = arrays.first().map_or(0, |a| a.2.rows);
    if let Some((_, n, a)) = arrays.iter().find(|a| a.2.rows != rows) {
        return Err(Error::array(path, n, format!("{} rows, {} has {rows}", a.rows, arrays[0].1)));
    }
    let cutters: Vec<&LogArray> = arrays
        .iter()
        .filter(|(c, n, _)| {
            cut.map_or(c == "next.done" || c == "next.truncated", |cut| cut.contains(n))
        })
        .map(|a| &a.2)
        .collect();
    let flags: Vec<Vec<bool>> = cutters.iter().map(|a| a.values.truthy()).collect();
    let mut ends: Vec<usize> =
        (0..rows).filter(|&t| flags.iter().any(|f| f[t])).map(|t| t + 1).collect();
    if ends.last() != Some(&rows) && rows > 0 {
        if !ends.is_empty() {
            notes.push(format!(
                "{} rows after the last termination flag form a last episode",
                rows - ends.last().copied().unwrap_or(0)
            ));
        }
        ends.push(rows);
    }
    notes.push(format!(
        "one run of {rows} steps cut into {} episodes at the termination flags",
        ends.len()
    ));
    let starts = std::iter::once(0).chain(ends.iter().copied());
    Ok(starts
        .zip(ends.iter().copied())
        .map(|(from, to)| {
            episode_from(
                path,
                arrays.iter().map(|(c, n, a)| (c.clone(), n.clone(), a.rows(from, to))).collect(),
            )
        })
        .collect())
}

fn axis_episodes(
    path: &Path,
    arrays: Vec<(String, String, LogArray)>,
    lengths: Option<Vec<f64>>,
) -> Result<Vec<Result<EpisodeLog, Error>>, Error> {
    let count = arrays.first().map_or(0, |a| a.2.rows);
    let step_rows = arrays
        .iter()
        .find(|a| a.0 == "action" || a.0 == "next.reward")
        .and_then(|a| a.2.shape.first().copied());
    let mut out = Vec::new();
    for e in 0..count {
        let mut ep = Vec::new();
        for (c, n, a) in &arrays {
            if a.rows != count || a.shape.is_empty() {
                return Err(Error::array(
                    path,
                    n,
                    format!(
                        "shape {:?}, expected [{count} episodes, steps, ...]",
                        [vec![a.rows], a.shape.clone()].concat()
                    ),
                ));
            }
            let t = a.shape[0];
            let one = LogArray::new(a.rows(e, e + 1).values, &a.shape);
            let keep = match (&lengths, step_rows) {
                (Some(l), Some(s)) => {
                    let n_steps = *l.get(e).ok_or_else(|| {
                        Error::array(path, "lengths", format!("no length for episode {e}"))
                    })? as usize;
                    (n_steps + t.saturating_sub(s)).min(t)
                }
                _ => t,
            };
            ep.push((c.clone(), format!("{n}[{e}]"), one.rows(0, keep)));
        }
        out.push(episode_from(path, ep));
    }
    Ok(out)
}
