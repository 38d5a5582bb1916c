//! Statistics as arrow-rs computes them: values as order keys, a page's extremes and NaN count,
//! and the column index of the pages' extremes with its boundary order.

use parquet::basic::{BoundaryOrder, Type as PhysicalType};
use parquet::errors::ParquetError;
use parquet::file::metadata::ColumnIndexBuilder;
use parquet::file::page_index::column_index::ColumnIndexMetaData;

use super::byte_split::Physical;
use super::Leaf;

/// IEEE 754 total order as a signed integer order (an involution: it also turns a key back into
/// the float's bits).
pub(super) fn total_order_32(bits: i32) -> i32 {
    bits ^ (((bits >> 31) as u32) >> 1) as i32
}

pub(super) fn total_order_64(bits: i64) -> i64 {
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

/// The column index in progress: each page's extremes, and whether they ascend or descend from
/// page to page (the boundary order, judged as arrow-rs does).
pub(super) struct PageExtremes {
    index: ColumnIndexBuilder,
    last: Option<(u64, u64)>,
    ascending: bool,
    descending: bool,
}

impl PageExtremes {
    pub(super) fn new(physical: PhysicalType) -> Self {
        Self {
            index: ColumnIndexBuilder::new(physical),
            last: None,
            ascending: true,
            descending: true,
        }
    }

    pub(super) fn push(&mut self, leaf: Leaf, page: Option<((u64, u64), u64)>) {
        let Some(((min, max), nans)) = page else { return self.index.to_invalid() };
        if let Some((last_min, last_max)) = self.last {
            self.ascending &= last_min <= min && last_max <= max;
            self.descending &= min <= last_min && max <= last_max;
        }
        self.last = Some((min, max));
        self.index.append(
            false,
            leaf.value_bytes(min),
            leaf.value_bytes(max),
            0,
            leaf.is_float().then_some(nans as i64),
        );
    }

    pub(super) fn build(mut self) -> Result<Option<ColumnIndexMetaData>, ParquetError> {
        if !self.index.valid() {
            return Ok(None);
        }
        self.index.set_boundary_order(match (self.ascending, self.descending) {
            (true, _) => BoundaryOrder::ASCENDING,
            (false, true) => BoundaryOrder::DESCENDING,
            (false, false) => BoundaryOrder::UNORDERED,
        });
        self.index.build().map(Some)
    }
}

/// A page's values folded into their extremes (order keys), NaN count and first value's bits.
pub(super) struct PageFold {
    pub(super) min: u64,
    pub(super) max: u64,
    pub(super) nans: u64,
    pub(super) first: Option<u64>,
}

pub(super) fn fold_values<T: Copy, P: Physical>(
    fold: &mut PageFold,
    leaf: Leaf,
    values: &[T],
    bits: impl Fn(T) -> P,
) {
    for &v in values {
        let bits = bits(v).widen();
        fold.first.get_or_insert(bits);
        if leaf.is_nan(bits) {
            fold.nans += 1;
        } else {
            let key = leaf.order_key(bits);
            fold.min = fold.min.min(key);
            fold.max = fold.max.max(key);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The order keys sort floats as IEEE 754's total order does (`total_cmp`), and turn back into
    /// the floats' bits.
    #[test]
    fn order_keys_follow_the_total_order() {
        let values = [-f64::INFINITY, -1.5, -0.0, 0.0, 1e-300, 2.0, f64::INFINITY, f64::NAN];
        for a in values {
            for b in values {
                let (ka, kb) =
                    (total_order_64(a.to_bits() as i64), total_order_64(b.to_bits() as i64));
                assert_eq!(ka.cmp(&kb), a.total_cmp(&b), "{a} against {b}");
                assert_eq!(total_order_64(ka) as u64, a.to_bits());
            }
        }
        for a in values.map(|v| v as f32) {
            for b in values.map(|v| v as f32) {
                let (ka, kb) =
                    (total_order_32(a.to_bits() as i32), total_order_32(b.to_bits() as i32));
                assert_eq!(ka.cmp(&kb), a.total_cmp(&b), "{a} against {b}");
                assert_eq!(total_order_32(ka) as u32, a.to_bits());
            }
        }
    }
}
