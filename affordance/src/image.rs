//! The exploration datasets' square 8-bit images, decoded with their size checked.

use taxel_datasets::columns::decode_png;
use taxel_datasets::ImageError;

/// A `side` × `side` PNG of `channels` 8-bit channels, as bytes.
pub fn decode_square_png(
    bytes: &[u8],
    side: usize,
    channels: usize,
) -> Result<Vec<u8>, ImageError> {
    let (pixels, width, height) = decode_png(bytes, channels)?;
    if (width, height) != (side, side) {
        return Err(ImageError::Size { width, height, expected: side });
    }
    Ok(pixels)
}
