//! 8-bit images as the datasets store them (PNG), and back.

use taxel_datasets::ImageError;

/// `pixels` (rows of `width` × `channels` bytes; 1 channel: grey, 3: RGB) as PNG bytes.
pub fn encode_png(pixels: &[u8], width: usize, height: usize, channels: usize) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
    enc.set_color(if channels == 1 { png::ColorType::Grayscale } else { png::ColorType::Rgb });
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().expect("a PNG header in memory");
    w.write_image_data(pixels).expect("a PNG of the stated size in memory");
    w.finish().expect("a PNG in memory");
    out
}

/// A `side` × `side` PNG of `channels` 8-bit channels, as bytes.
pub fn decode_png(bytes: &[u8], side: usize, channels: usize) -> Result<Vec<u8>, ImageError> {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().map_err(ImageError::NotPng)?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or(ImageError::TooLarge)?];
    let frame = reader.next_frame(&mut buf).map_err(ImageError::NotPng)?;
    let found = frame.color_type.samples();
    if frame.bit_depth != png::BitDepth::Eight || found != channels || frame.width as usize != side || frame.height as usize != side {
        return Err(ImageError::Channels { found, depth: frame.bit_depth, expected: channels });
    }
    buf.truncate(frame.buffer_size());
    Ok(buf)
}
