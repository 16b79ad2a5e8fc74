//! Reading and validating the contract's image files: format, size, channels and bit depth.
//! Every problem is a sentence saying what was expected and what was found.

use std::io::Cursor;

use image::{ColorType, ImageDecoder, ImageFormat, ImageReader};
use sha2::{Digest, Sha256};

/// Lower-case hex SHA-256.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

fn decoder_info(bytes: &[u8]) -> Result<(ImageFormat, [u32; 2], ColorType), String> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    let format = reader.format().ok_or("not a PNG or JPEG file")?;
    let decoder = reader
        .into_decoder()
        .map_err(|e| format!("undecodable {format:?}: {e}"))?;
    let (w, h) = decoder.dimensions();
    Ok((format, [w, h], decoder.color_type()))
}

fn expect_header(
    bytes: &[u8],
    format: ImageFormat,
    color: ColorType,
    size: [u32; 2],
) -> Result<(), String> {
    let (found_format, found_size, found_color) = decoder_info(bytes)?;
    if found_format != format || found_color != color || found_size != size {
        return Err(format!(
            "a {}x{} {found_format:?} with {found_color:?} pixels, expected a {}x{} {format:?} with {color:?} pixels",
            found_size[0], found_size[1], size[0], size[1]
        ));
    }
    Ok(())
}

/// An RGB image: 8-bit, 3 channels, PNG or JPEG as the extension says. Only the header is read:
/// the sha256 already proves the pixels are the ones written.
pub fn check_rgb(bytes: &[u8], extension: &str, size: [u32; 2]) -> Result<(), String> {
    let format = if extension == "jpg" {
        ImageFormat::Jpeg
    } else {
        ImageFormat::Png
    };
    expect_header(bytes, format, ColorType::Rgb8, size)
}

/// The IUV image: a 16-bit RGB PNG; returns `[I, U*65535, V*65535]` per pixel, row-major.
pub fn decode_iuv(bytes: &[u8], size: [u32; 2]) -> Result<Vec<u16>, String> {
    expect_header(bytes, ImageFormat::Png, ColorType::Rgb16, size)?;
    let image = image::load_from_memory_with_format(bytes, ImageFormat::Png)
        .map_err(|e| format!("undecodable PNG: {e}"))?;
    Ok(image.into_rgb16().into_raw())
}

/// The person mask: an 8-bit greyscale PNG; returns its values, row-major (whether they are 0
/// and 255 only is a check of its own, per pixel).
pub fn decode_mask(bytes: &[u8], size: [u32; 2]) -> Result<Vec<u8>, String> {
    expect_header(bytes, ImageFormat::Png, ColorType::L8, size)?;
    let image = image::load_from_memory_with_format(bytes, ImageFormat::Png)
        .map_err(|e| format!("undecodable PNG: {e}"))?;
    Ok(image.into_luma8().into_raw())
}

/// A single-layer, single-channel float32 EXR whose one channel is named `channel`.
pub fn decode_exr(bytes: &[u8], channel: &str, size: [u32; 2]) -> Result<Vec<f32>, String> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| format!("undecodable EXR: {e}"))?;
    let [layer] = image.layer_data.as_slice() else {
        return Err(format!("{} layers, expected 1", image.layer_data.len()));
    };
    if layer.size != Vec2(size[0] as usize, size[1] as usize) {
        return Err(format!(
            "{}x{} pixels, expected {}x{}",
            layer.size.0, layer.size.1, size[0], size[1]
        ));
    }
    let names: Vec<String> = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let [only] = layer.channel_data.list.as_slice() else {
        return Err(format!(
            "channels {names:?}, expected exactly [{channel:?}]"
        ));
    };
    if only.name != *channel {
        return Err(format!(
            "channels {names:?}, expected exactly [{channel:?}]"
        ));
    }
    match &only.sample_data {
        FlatSamples::F32(values) => Ok(values.clone()),
        FlatSamples::F16(_) => Err("half-float samples, expected float32".into()),
        FlatSamples::U32(_) => Err("u32 samples, expected float32".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::ImageEncoder;
    use image::codecs::png::PngEncoder;

    fn png(data: &[u8], w: u32, h: u32, color: image::ExtendedColorType) -> Vec<u8> {
        let mut out = Vec::new();
        PngEncoder::new(&mut out)
            .write_image(data, w, h, color)
            .unwrap();
        out
    }

    fn exr(values: &[f32], w: usize, h: usize, channels: &[&str]) -> Vec<u8> {
        use exr::prelude::*;
        let list = channels
            .iter()
            .map(|&c| AnyChannel::new(c, FlatSamples::F32(values.to_vec())))
            .collect();
        let layer = Layer::new(
            (w, h),
            LayerAttributes::default(),
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(list),
        );
        let mut out = Cursor::new(Vec::new());
        Image::from_layer(layer)
            .write()
            .to_buffered(&mut out)
            .unwrap();
        out.into_inner()
    }

    #[test]
    fn iuv_must_be_16_bit_rgb_of_the_right_size() {
        let samples: Vec<u16> = (0..2 * 3 * 3).map(|i| i * 1000).collect();
        let bytes: Vec<u8> = samples.iter().flat_map(|v| v.to_ne_bytes()).collect();
        let good = png(&bytes, 2, 3, image::ExtendedColorType::Rgb16);
        assert_eq!(decode_iuv(&good, [2, 3]).unwrap(), samples);
        assert!(decode_iuv(&good, [3, 2]).unwrap_err().contains("2x3"));
        let eight_bit = png(&[0; 18], 2, 3, image::ExtendedColorType::Rgb8);
        let err = decode_iuv(&eight_bit, [2, 3]).unwrap_err();
        assert!(err.contains("Rgb8") && err.contains("Rgb16"), "{err}");
        assert!(check_rgb(&eight_bit, "png", [2, 3]).is_ok());
        assert!(
            check_rgb(&eight_bit, "jpg", [2, 3])
                .unwrap_err()
                .contains("Jpeg")
        );
    }

    #[test]
    fn the_mask_must_be_8_bit_grey_of_the_right_size() {
        let values = [0, 255, 7, 0, 255, 255];
        let good = png(&values, 3, 2, image::ExtendedColorType::L8);
        assert_eq!(decode_mask(&good, [3, 2]).unwrap(), values);
        assert!(decode_mask(&good, [2, 3]).unwrap_err().contains("3x2"));
        let rgb = png(&[0; 18], 3, 2, image::ExtendedColorType::Rgb8);
        let err = decode_mask(&rgb, [3, 2]).unwrap_err();
        assert!(err.contains("Rgb8") && err.contains("L8"), "{err}");
        let wide: Vec<u8> = [0u16, 65535, 0, 0, 65535, 0]
            .iter()
            .flat_map(|v| v.to_ne_bytes())
            .collect();
        let sixteen = png(&wide, 3, 2, image::ExtendedColorType::L16);
        assert!(decode_mask(&sixteen, [3, 2]).unwrap_err().contains("L16"));
    }

    #[test]
    fn exr_needs_one_float_channel_with_the_contract_name() {
        let values = [0.0, 1.5, 2.25, 0.0];
        assert_eq!(
            decode_exr(&exr(&values, 2, 2, &["Z"]), "Z", [2, 2]).unwrap(),
            values
        );
        assert!(
            decode_exr(&exr(&values, 2, 2, &["Y"]), "Z", [2, 2])
                .unwrap_err()
                .contains("[\"Y\"]")
        );
        assert!(
            decode_exr(&exr(&values, 2, 2, &["Y", "Z"]), "Z", [2, 2])
                .unwrap_err()
                .contains("exactly")
        );
        assert!(
            decode_exr(&exr(&values, 4, 1, &["Z"]), "Z", [2, 2])
                .unwrap_err()
                .contains("4x1")
        );
        assert!(decode_exr(b"not an exr", "Z", [2, 2]).is_err());
    }
}
