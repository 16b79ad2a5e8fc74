"""WebDataset shards written by `pdhuman export webdataset`: a decoder for their image members and
the conversion of a shard sample to the dict :class:`PDHumanDataset` yields.

Members per sample (docs/EXPORTS.md): ``{id}.rgb.png`` (or ``.rgb.jpg``), ``{id}.iuv.png``,
``{id}.depth.exr``, ``{id}.distortion.exr``, ``{id}.mask.png`` and ``{id}.json``. WebDataset's own image decoders go
through Pillow, which reads the 16-bit IUV PNG as 8-bit without a word, so the image members must
be decoded here: put :func:`decode_member` first in ``.decode(...)``, or leave the members as bytes
and let :func:`shard_sample` decode only the fields asked for.
"""

import json

from .annotations import annotations
from .fields import IMAGE_FIELDS, add_image, check_fields, decode_field, sample_arrays

# Member kind (the name after the sample key) -> image field.
MEMBER_FIELDS = {"rgb.png": "rgb", "rgb.jpg": "rgb", "iuv.png": "iuv", "depth.exr": "depth", "distortion.exr": "distortion", "mask.png": "mask"}


def member_kind(name):
    """The last two dotted parts of a member name, lower case: "iuv.png" for WebDataset's key
    ".iuv.png" as for the tar member "00000003.iuv.png"."""
    return ".".join(name.lower().rsplit(".", 2)[-2:])


def decode_member(key, data):
    """A WebDataset decode handler: the image of an image member (same arrays and checks as the
    directory reader), ``None`` for any other member, which WebDataset then hands to its next handler."""
    kind = member_kind(key)
    field = MEMBER_FIELDS.get(kind)
    return None if field is None else decode_field(field, data, f"WebDataset member .{kind}")


def shard_sample(sample, fields=IMAGE_FIELDS):
    """A WebDataset sample ({member kind: value}) as the dict :class:`PDHumanDataset` yields, with the
    image fields named in ``fields``. Members still in bytes are decoded here, and only those asked for."""
    key = sample.get("__key__", "?")
    record = sample.get("json")
    if record is None:
        raise ValueError(f"shard sample {key}: no .json member (the record), found {sorted(sample)}")
    record = json.loads(record) if isinstance(record, (bytes, str)) else record
    out = annotations(record)
    members = {member_kind(k): v for k, v in sample.items() if not k.startswith("__")}
    chosen = {}
    for field in check_fields(fields):
        kinds = [k for k in members if MEMBER_FIELDS.get(k) == field]
        if not kinds:
            raise ValueError(f"shard sample {key}: no member for the field {field!r}, found {sorted(members)}")
        chosen[field] = kinds[0]
    # The members still in bytes are decoded into one allocation, as the directory reader does.
    to_decode = [f for f, kind in chosen.items() if isinstance(members[kind], bytes)]
    arrays = sample_arrays(record["image_size"], to_decode) if to_decode else None
    for field, kind in chosen.items():
        value = members[kind]
        if isinstance(value, bytes):
            value = decode_field(field, value, f"shard sample {key} member .{kind}", arrays)
            add_image(out, field, value, arrays)
        else:
            add_image(out, field, value)
    return out
