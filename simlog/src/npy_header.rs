//! The `.npy` header, read before the array: the bytes its shape and dtype claim must be in the
//! file, so that a damaged or hostile header never makes the array reader allocate what the file
//! does not hold (ndarray-npy allocates the claimed array whole before reading it).

use std::io::Read;

/// The largest member of an `.npz` archive read (its size as the archive declares it). A folder
/// of `.npy` files has no such limit: each is bounded by its own size.
pub const NPZ_MEMBER_BYTES: u64 = 2 << 30;

/// Headers longer than this are damage (NumPy writes under 100 bytes; version 2 allows 4 GiB).
const HEADER_BYTES: usize = 1 << 20;

/// Reads the header at the start of `r` and checks that the array it describes fits in the
/// `available` bytes the member or file holds; the problem in words otherwise.
pub fn check(mut r: impl Read, available: u64) -> Result<(), String> {
    let mut lead = [0u8; 8];
    r.read_exact(&mut lead).map_err(|_| "shorter than an .npy header".to_owned())?;
    if &lead[..6] != b"\x93NUMPY" {
        return Err("not an .npy array (its magic is not \\x93NUMPY)".to_owned());
    }
    let (len_bytes, version) = match lead[6] {
        1 => (2, 1),
        2 | 3 => (4, lead[6]),
        v => return Err(format!(".npy format version {v}, which NumPy does not write")),
    };
    let mut len = [0u8; 4];
    r.read_exact(&mut len[..len_bytes]).map_err(|_| "an .npy header cut short".to_owned())?;
    let header_len = u32::from_le_bytes(len) as usize;
    if header_len > HEADER_BYTES {
        return Err(format!("an .npy header of {header_len} bytes (version {version})"));
    }
    let mut text = vec![0u8; header_len];
    r.read_exact(&mut text).map_err(|_| "an .npy header cut short".to_owned())?;
    let text = String::from_utf8_lossy(&text);
    let claimed = claimed_bytes(&text).ok_or_else(|| format!("an .npy header {text:?}"))?;
    let data = available.saturating_sub((8 + len_bytes + header_len) as u64);
    if claimed > data {
        return Err(format!(
            "its header ({}) claims {claimed} bytes of data, {data} are there",
            text.trim()
        ));
    }
    Ok(())
}

/// The bytes an array of the header's `shape` and `descr` holds; None when the header says
/// neither readably.
fn claimed_bytes(header: &str) -> Option<u64> {
    let descr = value_after(header, "'descr'")?;
    let descr = descr.strip_prefix('\'')?.split('\'').next()?;
    let digits: String = descr.chars().rev().take_while(char::is_ascii_digit).collect();
    // A dtype without a size (an object array) is refused by the reader itself, after this.
    let item: u64 = digits.chars().rev().collect::<String>().parse().unwrap_or(1);
    let shape = value_after(header, "'shape'")?;
    let shape = shape.strip_prefix('(')?.split(')').next()?;
    shape
        .split(',')
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .try_fold(item, |bytes, d| bytes.checked_mul(d.parse().ok()?))
}

/// The text after `key` and its colon.
fn value_after<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(key)? + key.len();
    Some(header[at..].trim_start().strip_prefix(':')?.trim_start())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(header: &str, data: &[u8]) -> Vec<u8> {
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(data);
        out
    }

    #[test]
    fn a_header_may_claim_only_what_the_file_holds() {
        let fits = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", &[0; 48]);
        assert_eq!(check(&fits[..], fits.len() as u64), Ok(()));
        let scalar = npy("{'descr': '|b1', 'fortran_order': False, 'shape': (), }", &[1]);
        assert_eq!(check(&scalar[..], scalar.len() as u64), Ok(()));
        let short = npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", &[0; 47]);
        assert!(check(&short[..], short.len() as u64).unwrap_err().contains("claims 48 bytes"));
        let huge =
            npy("{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000,), }", &[0; 8]);
        assert!(check(&huge[..], huge.len() as u64).unwrap_err().contains("claims 4000000000000"));
        let overflow =
            npy("{'descr': '<f8', 'shape': (4294967296, 4294967296, 4294967296), }", &[0; 8]);
        assert!(check(&overflow[..], overflow.len() as u64).is_err());
        assert!(check(&b"PK\x03\x04 not npy"[..], 14).unwrap_err().contains("magic"));
    }
}
