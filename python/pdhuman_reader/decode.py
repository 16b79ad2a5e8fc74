"""Decoders for the five image files of a sample, from bytes (a WebDataset member) or from a path.

Chosen by measurement (scripts/bench_python_reader.py, figures in docs/EXPORTS.md): OpenCV for both
PNGs and JPEG, the OpenEXR wheel for EXR (OpenCV's wheels are built without OpenEXR). Every decoder
checks what it got and raises ``ValueError`` naming the file, what was expected and what was found:
nothing is converted silently (Pillow, for one, reads the 16-bit IUV PNG as 8-bit without a word).
"""

import io
import struct

import cv2
import numpy as np
import OpenEXR

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PNG_COLOUR_TYPES = {0: "grey", 2: "RGB", 3: "palette", 4: "grey+alpha", 6: "RGBA"}


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


# OpenCV with IMREAD_COLOR_RGB (4.11 on) decodes colour straight into RGB order (libpng swaps as it
# writes), which saves a pass over the image and a copy; older versions decode to BGR and swap after.
_IMREAD_COLOR_RGB = getattr(cv2, "IMREAD_COLOR_RGB", None)


def _imdecode(data, name, flags=cv2.IMREAD_UNCHANGED):
    """OpenCV's decode, by default with the file's own bit depth and channels (IMREAD_UNCHANGED),
    colour channels in OpenCV's BGR order."""
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    if image is None:
        raise ValueError(f"{name}: OpenCV cannot decode this image")
    return image


def _bgr_to_rgb(image, out, name):
    """The image in RGB order, in a new array or in ``out`` (of the image's dtype, its size checked):
    cvtColor into the source itself would copy the source first."""
    if out is None:
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    _check_size(image, out, name)
    cv2.cvtColor(image, cv2.COLOR_BGR2RGB, dst=out)
    return out


def _check_size(image, out, name):
    """ValueError unless the decoded image has the height and width of ``out``, the array it goes
    into (sized by the record's image_size)."""
    if image.shape[:2] != out.shape[:2]:
        (h, w), (out_h, out_w) = image.shape[:2], out.shape[:2]
        raise ValueError(f"{name}: expected a {out_w}x{out_h} image (the sample's image_size), found {w}x{h}")


def _into(image, out, name):
    """The decoded image itself, or copied into ``out`` after its size is checked."""
    if out is None:
        return image
    _check_size(image, out, name)
    np.copyto(out, image)
    return out


def png_header(data, name):
    """(bit depth, colour type name) from the PNG's IHDR chunk, which the PNG standard puts first."""
    if data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise ValueError(f"{name}: expected a PNG file, found no PNG signature and IHDR chunk")
    bit_depth, colour_type = struct.unpack(">BB", data[24:26])
    return bit_depth, PNG_COLOUR_TYPES.get(colour_type, f"unknown ({colour_type})")


def decode_rgb(data, name="<rgb>", out=None):
    """The 8-bit RGB image (PNG or JPEG bytes) as an (H, W, 3) uint8 array, new or written into
    ``out`` (an (H, W, 3) uint8 array of the image's size, checked) and returned. The same goes for
    ``out`` in each decoder below."""
    image = _imdecode(data, name)
    channels = image.shape[2] if image.ndim == 3 else 1
    if image.dtype != np.uint8 or channels != 3:
        raise ValueError(f"{name}: expected an 8-bit RGB image, found {8 * image.dtype.itemsize}-bit samples with {channels} channel(s)")
    return _bgr_to_rgb(image, out, name)


def decode_iuv_png(data, name="<iuv>", out=None):
    """The 16-bit IUV PNG bytes as an (H, W, 3) uint16 array: part index, round(U*65535), round(V*65535)."""
    bit_depth, colour = png_header(data, name)
    if (bit_depth, colour) != (16, "RGB"):
        raise ValueError(f"{name}: expected a 16-bit RGB PNG (the IUV image), found bit depth {bit_depth}, colour type {colour}")
    # The header is checked, so colour at the file's depth, orientation as stored (as IMREAD_UNCHANGED
    # reads it), changes nothing but the channel order.
    if _IMREAD_COLOR_RGB is not None:
        return _into(_imdecode(data, name, _IMREAD_COLOR_RGB | cv2.IMREAD_ANYDEPTH | cv2.IMREAD_IGNORE_ORIENTATION), out, name)
    return _bgr_to_rgb(_imdecode(data, name), out, name)


def decode_mask_png(data, name="<mask>", out=None):
    """The 8-bit greyscale person mask PNG bytes as an (H, W) uint8 array: 255 where the person (body,
    garments, hair, shoes) is seen, 0 elsewhere."""
    bit_depth, colour = png_header(data, name)
    if (bit_depth, colour) != (8, "grey"):
        raise ValueError(f"{name}: expected an 8-bit greyscale PNG (the person mask), found bit depth {bit_depth}, colour type {colour}")
    # A greyscale PNG at 8 bits decodes as stored: an (H, W) uint8 array.
    return _into(_imdecode(data, name), out, name)


def decode_exr_channel(data, channel, name="<exr>", out=None):
    """The bytes of a single-channel float32 EXR (channel "Z" for depth, "Y" for distortion) as an
    (H, W) float32 array."""
    try:
        exr = OpenEXR.File(io.BytesIO(data), separate_channels=True)
    except RuntimeError as e:
        raise ValueError(f"{name}: expected an EXR file, OpenEXR cannot read it ({e})") from e
    with exr:
        channels = exr.channels()
        if list(channels) != [channel]:
            raise ValueError(f"{name}: expected the single channel {channel!r}, found {sorted(channels)}")
        pixels = channels[channel].pixels
    if pixels.dtype != np.float32:
        raise ValueError(f"{name}: expected float32 samples in {channel!r}, found {pixels.dtype}")
    return np.ascontiguousarray(pixels) if out is None else _into(pixels, out, name)


def part_and_uv(iuv, part=None, uv=None):
    """The IUV array split into the part index (H, W) uint8 and UV (H, W, 2) float32 in [0, 1]
    (U / 65535 and V / 65535, divided in float32), new arrays or written into ``part`` and ``uv``."""
    shape = iuv.shape[:2]
    part = np.empty(shape, dtype=np.uint8) if part is None else part
    uv = np.empty(shape + (2,), dtype=np.float32) if uv is None else uv
    np.copyto(part, iuv[..., 0], casting="unsafe")  # part indices are 0..24
    # OpenCV gathers U and V out of the three channels in one pass; numpy's cast and divide of the
    # strided view iuv[..., 1:] took three times as long. Then one numpy pass casts and divides.
    uv16 = cv2.mixChannels([iuv], [np.empty(shape + (2,), dtype=np.uint16)], [1, 0, 2, 1])[0]
    np.divide(uv16, np.float32(65535.0), out=uv, dtype=np.float32)
    return part, uv


def read_rgb(path):
    """The 8-bit RGB image file (PNG or JPEG) as an (H, W, 3) uint8 array."""
    return decode_rgb(read_bytes(path), str(path))


def read_iuv_png(path):
    """The 16-bit IUV PNG file as an (H, W, 3) uint16 array (see :func:`decode_iuv_png`)."""
    return decode_iuv_png(read_bytes(path), str(path))


def read_mask_png(path):
    """The 8-bit greyscale person mask PNG file as an (H, W) uint8 array (see :func:`decode_mask_png`)."""
    return decode_mask_png(read_bytes(path), str(path))


def read_exr_channel(path, channel):
    """A single-channel float32 EXR file as an (H, W) float32 array (see :func:`decode_exr_channel`)."""
    return decode_exr_channel(read_bytes(path), channel, str(path))
