"""The image fields a sample can carry, and the one decoder of each; readers decode only the fields
asked for."""

import numpy as np

from .decode import decode_exr_channel, decode_iuv_png, decode_mask_png, decode_rgb, part_and_uv

IMAGE_FIELDS = ("rgb", "iuv", "depth", "distortion", "mask")
# The arrays each field fills, as (sample key, dtype, channels; None for an (H, W) array): the IUV
# image also gives its part index and UV.
FIELD_ARRAYS = {
    "rgb": (("rgb", np.uint8, 3),),
    "iuv": (("iuv", np.uint16, 3), ("part", np.uint8, None), ("uv", np.float32, 2)),
    "depth": (("depth", np.float32, None),),
    "distortion": (("distortion", np.float32, None),),
    "mask": (("mask", np.uint8, None),),
}
FIELD_KEYS = {field: tuple(key for key, _, _ in arrays) for field, arrays in FIELD_ARRAYS.items()}
_DECODERS = {
    "rgb": decode_rgb,
    "iuv": decode_iuv_png,
    "depth": lambda data, name, out=None: decode_exr_channel(data, "Z", name, out),
    "distortion": lambda data, name, out=None: decode_exr_channel(data, "Y", name, out),
    "mask": decode_mask_png,
}
# Offsets of the arrays within a sample's block: a cache line apart.
_ALIGN = 64


def check_fields(fields):
    """The fields asked for, in IMAGE_FIELDS order; ValueError for a name that is not one."""
    unknown = [f for f in fields if f not in IMAGE_FIELDS]
    if unknown:
        raise ValueError(f"unknown field(s) {unknown}: the image fields are {list(IMAGE_FIELDS)} (the annotations always come)")
    return tuple(f for f in IMAGE_FIELDS if f in fields)


def sample_arrays(image_size, fields):
    """{sample key: empty array} for every array the ``fields`` fill at ``image_size`` ([W, H], as
    the record gives it), all of them views of one block allocated here, one per sample.

    One allocation instead of seven: glibc's malloc hands a freed block of this size back to the
    kernel the first time only (freeing it raises its own adaptive thresholds above the block's
    size), so the next samples reuse the same memory instead of faulting fresh pages in; six
    separate arrays freed together made it trim the heap after every sample. (Samples held and
    dropped several at a time still exceed that threshold: docs/EXPORTS.md, Speed.) A view keeps its
    whole block alive: copy an array that is to outlive the rest of its sample by long."""
    w, h = (int(v) for v in image_size)
    layout, total = [], 0
    for field in fields:
        for key, dtype, channels in FIELD_ARRAYS[field]:
            shape = (h, w) if channels is None else (h, w, channels)
            nbytes = h * w * (channels or 1) * np.dtype(dtype).itemsize
            layout.append((key, dtype, shape, total, nbytes))
            total += -(-nbytes // _ALIGN) * _ALIGN
    block = np.empty(total, dtype=np.uint8)
    return {key: block[offset:offset + nbytes].view(dtype).reshape(shape) for key, dtype, shape, offset, nbytes in layout}


def decode_field(field, data, name, out=None):
    """The field's file bytes decoded (``name`` names the file in errors), into ``out[field]`` where
    ``out`` (arrays from :func:`sample_arrays`) is given."""
    return _DECODERS[field](data, name, None if out is None else out[field])


def add_image(sample, field, image, out=None):
    """Puts a decoded image under its field's keys of ``sample`` (the IUV's part and UV into
    ``out``'s arrays where given); ``None`` (a records-only dataset) fills every key with ``None``."""
    sample[field] = image
    if field == "iuv":
        if image is None:
            sample["part"], sample["uv"] = None, None
        elif out is None:
            sample["part"], sample["uv"] = part_and_uv(image)
        else:
            sample["part"], sample["uv"] = part_and_uv(image, out["part"], out["uv"])
