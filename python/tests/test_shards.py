"""The WebDataset decoders on the shards of `pdhuman export webdataset`: tar members read with tarfile
decode to the arrays of our own decoders and of PDHumanDataset, under WebDataset itself where it is
installed, and the DataLoader example runs where torch is."""

import importlib.util
import tarfile
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_samples_equal
from independent_decoders import decode_exr_single_f32, decode_png8_grey, decode_png16_rgb

from pdhuman_reader import PDHumanDataset, decode_member, shard_sample

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "webdataset_dataloader.py"


def shard_members(shards_dir):
    """{sample id: {member kind: bytes}} over all shards, read with tarfile."""
    samples = {}
    for shard in sorted(shards_dir.glob("test-*.tar")):
        with tarfile.open(shard) as tar:
            for member in tar.getmembers():
                key, kind = member.name.split(".", 1)
                samples.setdefault(key, {})[kind] = tar.extractfile(member).read()
    return samples


def test_decode_member_matches_our_decoders(shards_dir):
    members = shard_members(shards_dir)
    assert len(members) == 4
    for key, sample in members.items():
        iuv = decode_member(f"{key}.iuv.png", sample["iuv.png"])
        assert iuv.dtype == np.uint16 and iuv[..., 1:].max() > 255
        np.testing.assert_array_equal(iuv, decode_png16_rgb(sample["iuv.png"]))
        for kind, channel in (("depth.exr", "Z"), ("distortion.exr", "Y")):
            name, expected = decode_exr_single_f32(sample[kind])
            assert name == channel
            np.testing.assert_array_equal(decode_member(f".{kind}", sample[kind]), expected)
        mask = decode_member(f"{key}.mask.png", sample["mask.png"])
        assert mask.dtype == np.uint8 and mask.shape == iuv.shape[:2]
        np.testing.assert_array_equal(mask, decode_png8_grey(sample["mask.png"]))
        assert decode_member(".rgb.png", sample["rgb.png"]).shape == (*iuv.shape[:2], 3)
        assert decode_member(".json", sample["json"]) is None


def test_shard_sample_equals_the_dataset_sample(dataset_dir, shards_dir):
    ds = PDHumanDataset(dataset_dir, "test")
    by_id = {r["id"]: i for i, r in enumerate(ds.records)}
    for key, members in shard_members(shards_dir).items():
        assert_samples_equal(shard_sample({"__key__": key, **members}), ds[by_id[key]])
        rgb_only = shard_sample({"__key__": key, **members}, fields=["rgb"])
        assert "iuv" not in rgb_only and "depth" not in rgb_only
    with pytest.raises(ValueError, match=r"shard sample 00000000: no member for the field 'iuv', found \['json', 'rgb.png'\]"):
        shard_sample({"__key__": "00000000", "json": members["json"], "rgb.png": members["rgb.png"]})


def test_webdataset_decode_keeps_the_iuv_16_bit(dataset_dir, shards_dir):
    wds = pytest.importorskip("webdataset", reason="webdataset is not installed: the decoders are tested on tar members only")
    ds = PDHumanDataset(dataset_dir, "test")
    urls = [str(p) for p in sorted(shards_dir.glob("test-*.tar"))]
    # "rgb8" would read the IUV PNG through Pillow as 8-bit; decode_member, first, takes the images.
    pipeline = wds.WebDataset(urls, shardshuffle=False).decode(decode_member, "rgb8").map(shard_sample)
    samples = list(pipeline)
    assert len(samples) == len(ds)
    for sample, expected in zip(samples, ds):
        assert sample.pop("__key__") == expected["id"]
        assert_samples_equal(sample, expected)


def test_dataloader_example_batches_the_shards(dataset_dir, shards_dir):
    torch = pytest.importorskip("torch", reason="torch is not installed: the DataLoader example is not run")
    pytest.importorskip("webdataset", reason="webdataset is not installed: the DataLoader example is not run")
    spec = importlib.util.spec_from_file_location("webdataset_dataloader", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    urls = [str(p) for p in sorted(shards_dir.glob("test-*.tar"))]
    batches = list(example.shard_loader(urls, fields=["rgb", "iuv"], batch_size=2, num_workers=2))
    plain = PDHumanDataset(dataset_dir, "test", fields=["rgb", "iuv"])
    ids = [i for batch in batches for i in batch["id"]]
    assert sorted(ids) == [r["id"] for r in plain.records]
    first = batches[0]
    i = [r["id"] for r in plain.records].index(first["id"][0])
    assert torch.equal(first["iuv"][0], torch.from_numpy(plain[i]["iuv"].astype(np.int32)))
    assert torch.equal(first["rgb"][0], torch.from_numpy(plain[i]["rgb"]))
