//! HDF5 arrays (Minari's `main_data.hdf5`, D4RL files) read into [`LogArray`]s through libhdf5.

use std::ops::Range;
use std::path::Path;

use hdf5::types::{FloatSize, TypeDescriptor};
use hdf5::H5Type;

use super::episode::{LogArray, Values};
use crate::Error;

pub fn open(path: &Path) -> Result<hdf5::File, Error> {
    if !path.is_file() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    // Read-only without HDF5's file lock, as h5py users set HDF5_USE_FILE_LOCKING=FALSE: a lock
    // held elsewhere (a writer's descriptor inherited by a child process, a network file system
    // that has no locks) must not stop a reader.
    hdf5::File::with_options()
        .with_fapl(|p| p.file_locking(false))
        .open(path)
        .map_err(|e| Error::malformed(path, 0, "an HDF5 file", e.to_string()))
}

/// Whether `group` has a member `name` (a dataset or a group).
pub fn has(group: &hdf5::Group, name: &str) -> bool {
    group.link_exists(name)
}

pub fn dataset(file: &Path, group: &hdf5::Group, name: &str) -> Result<hdf5::Dataset, Error> {
    if !group.link_exists(name) {
        let members = group.member_names().unwrap_or_default();
        return Err(Error::array(
            file,
            format!("{}/{name}", group.name().trim_end_matches('/')),
            format!("missing (the group holds {members:?})"),
        ));
    }
    group.dataset(name).map_err(|e| {
        Error::array(file, format!("{}/{name}", group.name()), format!("not a dataset: {e}"))
    })
}

/// Rows of a dataset (all of them without `rows`), in its own dtype.
pub fn read(
    file: &Path,
    ds: &hdf5::Dataset,
    rows: Option<Range<usize>>,
) -> Result<LogArray, Error> {
    let name = ds.name();
    let bad = |e: hdf5::Error| Error::array(file, &name, e.to_string());
    let mut dims = ds.shape();
    if dims.is_empty() {
        return Err(Error::array(file, &name, "a scalar, expected one row per step"));
    }
    if let Some(r) = &rows {
        if r.end > dims[0] {
            return Err(Error::array(
                file,
                &name,
                format!("rows {}..{} asked for, the dataset has {}", r.start, r.end, dims[0]),
            ));
        }
        dims[0] = r.len();
    }
    let ndim = dims.len();
    let get = |_: ()| {
        rows.clone().map(|r| {
            // The row range on the first axis, every element of the others.
            let mut axes = vec![hdf5::SliceOrIndex::from(r)];
            axes.extend((1..ndim).map(|_| hdf5::SliceOrIndex::from(..)));
            hdf5::Selection::new(hdf5::Hyperslab::from(axes))
        })
    };
    fn get_as<T: H5Type>(ds: &hdf5::Dataset, sel: Option<hdf5::Selection>) -> hdf5::Result<Vec<T>> {
        match sel {
            None => ds.read_raw::<T>(),
            Some(s) => Ok(ds.read_slice::<T, _, ndarray::IxDyn>(s)?.into_raw_vec_and_offset().0),
        }
    }
    let dtype = ds.dtype().and_then(|t| t.to_descriptor()).map_err(bad)?;
    let values = match dtype {
        TypeDescriptor::Float(FloatSize::U4) => Values::F32(get_as(ds, get(())).map_err(bad)?),
        TypeDescriptor::Float(_) => Values::F64(get_as(ds, get(())).map_err(bad)?),
        TypeDescriptor::Integer(_) | TypeDescriptor::Unsigned(_) => {
            Values::I64(get_as(ds, get(())).map_err(bad)?)
        }
        TypeDescriptor::Boolean => Values::Bool(get_as(ds, get(())).map_err(bad)?),
        other => {
            return Err(Error::array(
                file,
                &name,
                format!("values of type {other}, expected numbers or booleans"),
            ))
        }
    };
    Ok(LogArray::new(values, &dims))
}

/// Every dataset below `group`, depth first by name, with its path relative to `group`.
pub fn datasets_below(
    file: &Path,
    group: &hdf5::Group,
) -> Result<Vec<(String, hdf5::Dataset)>, Error> {
    let mut out = Vec::new();
    let mut names =
        group.member_names().map_err(|e| Error::array(file, group.name(), e.to_string()))?;
    names.sort();
    for n in names {
        if let Ok(g) = group.group(&n) {
            for (p, d) in datasets_below(file, &g)? {
                out.push((format!("{n}/{p}"), d));
            }
        } else {
            out.push((n.clone(), dataset(file, group, &n)?));
        }
    }
    Ok(out)
}
