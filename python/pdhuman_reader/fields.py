"""The image fields a sample can carry, and the one decoder of each; readers decode only the fields
asked for."""

from .decode import decode_exr_channel, decode_iuv_png, decode_rgb, part_and_uv

IMAGE_FIELDS = ("rgb", "iuv", "depth", "distortion")
# The sample keys each field fills: the IUV image also gives its part index and UV.
FIELD_KEYS = {"rgb": ("rgb",), "iuv": ("iuv", "part", "uv"), "depth": ("depth",), "distortion": ("distortion",)}
_DECODERS = {
    "rgb": decode_rgb,
    "iuv": decode_iuv_png,
    "depth": lambda data, name: decode_exr_channel(data, "Z", name),
    "distortion": lambda data, name: decode_exr_channel(data, "Y", name),
}


def check_fields(fields):
    """The fields asked for, in IMAGE_FIELDS order; ValueError for a name that is not one."""
    unknown = [f for f in fields if f not in IMAGE_FIELDS]
    if unknown:
        raise ValueError(f"unknown field(s) {unknown}: the image fields are {list(IMAGE_FIELDS)} (the annotations always come)")
    return tuple(f for f in IMAGE_FIELDS if f in fields)


def decode_field(field, data, name):
    """The field's file bytes decoded (``name`` names the file in errors)."""
    return _DECODERS[field](data, name)


def add_image(sample, field, image):
    """Puts a decoded image under its field's keys of ``sample``; ``None`` (a records-only dataset)
    fills every key with ``None``."""
    sample[field] = image
    if field == "iuv":
        sample["part"], sample["uv"] = part_and_uv(image) if image is not None else (None, None)
