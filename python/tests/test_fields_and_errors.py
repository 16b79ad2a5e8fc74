"""fields= reads only the files asked for; a file of the wrong kind is refused with its name, what was
expected and what was found, never converted (an 8-bit PNG in the IUV's place, above all)."""

import json
import shutil

import numpy as np
import pytest
from conftest import assert_samples_equal
from PIL import Image

from pdhuman_reader import IMAGE_FIELDS, PDHumanDataset, decode_exr_channel, decode_iuv_png, decode_mask_png, decode_rgb, read_iuv_png, read_mask_png

ANNOTATIONS_ONLY = {"id", "split", "index", "image_size", "K", "R", "t", "smpl", "keypoints2d", "keypoints3d", "joints_visible", "bbox_xywh", "T_z", "tau", "fov_deg"}


@pytest.fixture
def dataset_copy(dataset_dir, tmp_path):
    """A copy of the dataset to break."""
    return shutil.copytree(dataset_dir, tmp_path / "copy")


def test_fields_read_only_those_files(dataset_copy):
    full = PDHumanDataset(dataset_copy, "test")
    expected = [full[i] for i in range(len(full))]
    for kind in ("iuv", "depth", "distortion", "mask"):
        shutil.rmtree(dataset_copy / "images" / "test" / kind)
    rgb_only = PDHumanDataset(dataset_copy, "test", fields=["rgb"])
    for i, want in enumerate(expected):
        assert_samples_equal(rgb_only[i], {k: v for k, v in want.items() if k in ANNOTATIONS_ONLY | {"rgb"}})
    assert set(PDHumanDataset(dataset_copy, "test", fields=[])[0]) == ANNOTATIONS_ONLY


def test_fields_give_their_keys(dataset_dir):
    full = PDHumanDataset(dataset_dir, "test")[1]
    for field, keys in {"iuv": {"iuv", "part", "uv"}, "depth": {"depth"}, "distortion": {"distortion"}, "mask": {"mask"}}.items():
        sample = PDHumanDataset(dataset_dir, "test", fields=[field])[1]
        assert_samples_equal(sample, {k: v for k, v in full.items() if k in ANNOTATIONS_ONLY | keys})
    assert set(full) == ANNOTATIONS_ONLY | {"rgb", "iuv", "part", "uv", "depth", "distortion", "mask"}
    assert IMAGE_FIELDS == ("rgb", "iuv", "depth", "distortion", "mask")


def test_unknown_field_is_refused(dataset_dir):
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['normals'\]: the image fields are \['rgb', 'iuv', 'depth', 'distortion', 'mask'\]"):
        PDHumanDataset(dataset_dir, "test", fields=["rgb", "normals"])


def test_8_bit_png_in_the_iuv_place_is_refused(dataset_copy):
    """What Pillow makes of the IUV PNG (8-bit RGB) put back in its place."""
    ds = PDHumanDataset(dataset_copy, "test")
    iuv_path = dataset_copy / ds.records[0]["files"]["iuv"]["path"]
    Image.open(iuv_path).save(iuv_path)
    assert Image.open(iuv_path).mode == "RGB"
    message = rf"{iuv_path}: expected a 16-bit RGB PNG \(the IUV image\), found bit depth 8, colour type RGB"
    with pytest.raises(ValueError, match=message):
        ds[0]
    with pytest.raises(ValueError, match=message):
        read_iuv_png(iuv_path)


def test_grey_16_bit_png_in_the_iuv_place_is_refused(dataset_copy):
    ds = PDHumanDataset(dataset_copy, "test")
    iuv_path = dataset_copy / ds.records[0]["files"]["iuv"]["path"]
    Image.fromarray(np.zeros((4, 4), dtype=np.uint16)).save(iuv_path)
    with pytest.raises(ValueError, match="found bit depth 16, colour type grey"):
        ds[0]


def test_wrong_kinds_of_file_are_refused(dataset_dir):
    record = PDHumanDataset(dataset_dir, "test").records[0]
    data = {k: (dataset_dir / v["path"]).read_bytes() for k, v in record["files"].items()}
    with pytest.raises(ValueError, match=r"rgb/\d+.png: expected a 16-bit RGB PNG \(the IUV image\), found bit depth 8, colour type RGB"):
        read_iuv_png(dataset_dir / record["files"]["rgb"]["path"])
    with pytest.raises(ValueError, match="x.png: expected an 8-bit RGB image, found 16-bit samples with 3 channel"):
        decode_rgb(data["iuv"], "x.png")
    with pytest.raises(ValueError, match="x.exr: expected the single channel 'Y', found \\['Z'\\]"):
        decode_exr_channel(data["depth"], "Y", "x.exr")
    with pytest.raises(ValueError, match="x.exr: expected an EXR file, OpenEXR cannot read it"):
        decode_exr_channel(data["rgb"], "Z", "x.exr")
    with pytest.raises(ValueError, match="x.png: expected a PNG file, found no PNG signature"):
        decode_iuv_png(data["depth"], "x.png")
    with pytest.raises(ValueError, match=r"x.png: expected an 8-bit greyscale PNG \(the person mask\), found bit depth 16, colour type RGB"):
        decode_mask_png(data["iuv"], "x.png")
    with pytest.raises(ValueError, match=r"mask/\d+.png: expected a 16-bit RGB PNG \(the IUV image\), found bit depth 8, colour type grey"):
        read_iuv_png(dataset_dir / record["files"]["mask"]["path"])
    assert read_mask_png(dataset_dir / record["files"]["mask"]["path"]).shape == tuple(record["image_size"][::-1])


def test_16_bit_grey_png_in_the_mask_place_is_refused(dataset_copy):
    ds = PDHumanDataset(dataset_copy, "test", fields=["mask"])
    mask_path = dataset_copy / ds.records[0]["files"]["mask"]["path"]
    Image.fromarray(np.zeros((4, 4), dtype=np.uint16)).save(mask_path)
    with pytest.raises(ValueError, match=rf"{mask_path}: expected an 8-bit greyscale PNG \(the person mask\), found bit depth 16, colour type grey"):
        ds[0]


def test_a_record_without_a_mask_file_names_the_field(dataset_copy):
    """A dataset written before the mask existed: its records name no mask file."""
    journal = dataset_copy / "samples" / "test.jsonl"
    records = [json.loads(line) for line in journal.read_text().splitlines()]
    for record in records:
        del record["files"]["mask"]
    journal.write_text("".join(json.dumps(r) + "\n" for r in records))
    with pytest.raises(ValueError, match=r"sample test/00000000 records no 'mask' file \(it has \['depth', 'distortion', 'iuv', 'rgb'\]"):
        PDHumanDataset(dataset_copy, "test")[0]
    assert "mask" not in PDHumanDataset(dataset_copy, "test", fields=["rgb", "depth"])[0]
