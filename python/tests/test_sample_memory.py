"""A sample's image arrays are views of one allocation per sample (pdhuman_reader.fields.sample_arrays):
never shared between samples, each written in place by its decoder, of the record's image_size, and,
under glibc, read without faulting a sample's worth of fresh pages in per sample (docs/EXPORTS.md, Speed)."""

import json
import os
import platform
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import OpenEXR
import pytest

import pdhuman_reader
import pdhuman_reader.decode
from pdhuman_reader import PDHumanDataset, decode_exr_channel, decode_iuv_png, decode_rgb
from pdhuman_reader.fields import FIELD_KEYS, sample_arrays

IMAGE_KEYS = [key for keys in FIELD_KEYS.values() for key in keys]


def test_a_sample_is_one_block_of_its_own(dataset_dir):
    ds = PDHumanDataset(dataset_dir, "test")
    held = [ds[i] for i in range(len(ds))]
    for sample in held:
        block = sample["rgb"].base
        assert block is not None and block.flags.owndata
        for key in IMAGE_KEYS:
            array = sample[key]
            assert array.base is block and array.flags.c_contiguous and array.flags.writeable, key
            assert array.ctypes.data % 16 == 0, key
            for other in IMAGE_KEYS:
                assert other == key or not np.shares_memory(array, sample[other]), (key, other)
    # No two samples held at once share memory, and a sample read after others is what it was.
    for a in range(len(held)):
        for b in range(a + 1, len(held)):
            assert not np.shares_memory(held[a]["rgb"].base, held[b]["rgb"].base)
    again = ds[0]
    for key in IMAGE_KEYS:
        np.testing.assert_array_equal(held[0][key], again[key])


def test_sample_arrays_layout():
    arrays = sample_arrays([6, 4], ["rgb", "iuv", "distortion"])
    assert list(arrays) == ["rgb", "iuv", "part", "uv", "distortion"]
    shapes = {k: (v.shape, v.dtype) for k, v in arrays.items()}
    assert shapes == {"rgb": ((4, 6, 3), np.uint8), "iuv": ((4, 6, 3), np.uint16), "part": ((4, 6), np.uint8), "uv": ((4, 6, 2), np.float32), "distortion": ((4, 6), np.float32)}
    # 24 pixels: each array starts 64-byte aligned in the block (72, 144, 24, 192, 96 bytes)
    assert arrays["rgb"].base.nbytes == 128 + 192 + 64 + 192 + 128
    assert [a.ctypes.data - arrays["rgb"].ctypes.data for a in arrays.values()] == [0, 128, 320, 384, 576]


@pytest.mark.parametrize("rgb_order_decode", [True, False], ids=["IMREAD_COLOR_RGB", "BGR then swapped"])
def test_decoders_write_into_out(dataset_dir, monkeypatch, rgb_order_decode):
    if not rgb_order_decode:
        monkeypatch.setattr(pdhuman_reader.decode, "_IMREAD_COLOR_RGB", None)
    elif pdhuman_reader.decode._IMREAD_COLOR_RGB is None:
        pytest.skip("this OpenCV has no IMREAD_COLOR_RGB")
    record = PDHumanDataset(dataset_dir, "test").records[0]
    data = {k: (dataset_dir / v["path"]).read_bytes() for k, v in record["files"].items()}
    decoders = {
        "rgb": decode_rgb,
        "iuv": decode_iuv_png,
        "depth": lambda d, name, out=None: decode_exr_channel(d, "Z", name, out),
        "distortion": lambda d, name, out=None: decode_exr_channel(d, "Y", name, out),
    }
    for field, decode in decoders.items():
        expected = decode(data[field], field)
        out = sample_arrays(record["image_size"], [field])[field]
        out[...] = 7  # every element must be overwritten
        assert decode(data[field], field, out) is out
        assert out.dtype == expected.dtype
        np.testing.assert_array_equal(out, expected)


def write_exr(path, channel, pixels):
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, {channel: pixels}).write(str(path))


@pytest.mark.parametrize("field", ["rgb", "iuv", "depth", "distortion"])
def test_image_of_another_size_than_the_record_is_refused(dataset_dir, tmp_path, field):
    root = shutil.copytree(dataset_dir, tmp_path / "copy")
    ds = PDHumanDataset(root, "test")
    w, h = ds.records[0]["image_size"]
    path = root / ds.records[0]["files"][field]["path"]
    if field == "rgb":
        cv2.imwrite(str(path), np.zeros((h, w // 2, 3), np.uint8))
    elif field == "iuv":
        cv2.imwrite(str(path), np.zeros((h // 2, w, 3), np.uint16))
    else:
        write_exr(path, "Z" if field == "depth" else "Y", np.zeros((h + 1, w), np.float32))
    found = {"rgb": f"{w // 2}x{h}", "iuv": f"{w}x{h // 2}"}.get(field, f"{w}x{h + 1}")
    with pytest.raises(ValueError, match=rf"{path}: expected a {w}x{h} image \(the sample's image_size\), found {found}"):
        ds[0]


FAULTS_SCRIPT = """
import resource, sys
from pdhuman_reader import PDHumanDataset
ds = PDHumanDataset(sys.argv[1], "test")
for i in range(len(ds)):  # the first samples: the heap grows, malloc adapts
    ds[i]
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(3):
    for i in range(len(ds)):
        ds[i]
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / (3 * len(ds)))
"""


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc", reason="the page fault figure is glibc's malloc on Linux")
def test_512_samples_do_not_fault_their_memory_in_each_time(dataset_dir, tmp_path):
    """The ci-tiny test split scaled up to 512x512 (nearest neighbour), read in a fresh process with
    the default malloc settings: per sample, far fewer page faults than the sample's 6.75 MB of
    arrays would take (six arrays freed together made glibc trim them off every sample: ~1600)."""
    root = shutil.copytree(dataset_dir, tmp_path / "big")
    lines = (root / "samples" / "test.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines if line.strip()]
    for record in records:
        w, h = record["image_size"]
        record["image_size"] = [512, 512]
        for field, file in record["files"].items():
            path = root / file["path"]
            if field in ("rgb", "iuv", "mask"):
                image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
                cv2.imwrite(str(path), cv2.resize(image, (512, 512), interpolation=cv2.INTER_NEAREST))
            else:
                channel = "Z" if field == "depth" else "Y"
                pixels = decode_exr_channel(path.read_bytes(), channel)
                write_exr(path, channel, np.ascontiguousarray(pixels[np.arange(512) * h // 512][:, np.arange(512) * w // 512]))
    (root / "samples" / "test.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    assert PDHumanDataset(root, "test")[0]["uv"].shape == (512, 512, 2)
    sample_pages = 512 * 512 * (3 + 6 + 1 + 8 + 4 + 4 + 1) / resource.getpagesize()
    env = dict(os.environ, PYTHONPATH=str(Path(pdhuman_reader.__file__).resolve().parents[1]))
    for name in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_", "GLIBC_TUNABLES"):
        env.pop(name, None)
    out = subprocess.run([sys.executable, "-c", FAULTS_SCRIPT, str(root)], env=env, check=True, capture_output=True, text=True).stdout
    faults = float(out)
    assert faults < 0.1 * sample_pages, f"{faults:.0f} page faults per sample, where a sample's arrays are {sample_pages:.0f} pages"
