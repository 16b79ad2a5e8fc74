"""PDHumanDataset against the files, decoded here independently of the reader (our own PNG and EXR
decoders on zlib and numpy), and against the records."""

import json

import numpy as np
import pytest
from independent_decoders import decode_exr_single_f32, decode_png8_grey, decode_png16_rgb

import pdhuman_reader.decode
from pdhuman_reader import PDHumanDataset, read_iuv_png, torch_dataset
from pdhuman_reader.decode import part_and_uv


@pytest.fixture(scope="session")
def records(dataset_dir):
    return {split: [json.loads(l) for l in open(dataset_dir / "samples" / f"{split}.jsonl")] for split in ("train", "test")}


@pytest.mark.parametrize("split", ["train", "test"])
def test_arrays_equal_the_files(dataset_dir, records, split):
    from PIL import Image

    ds = PDHumanDataset(dataset_dir, split)
    assert len(ds) == len(records[split]) > 0
    for sample, rec in zip(ds, records[split]):
        files = {k: dataset_dir / v["path"] for k, v in rec["files"].items()}
        w, h = rec["image_size"]
        np.testing.assert_array_equal(sample["rgb"], np.asarray(Image.open(files["rgb"]).convert("RGB")))
        iuv = decode_png16_rgb(files["iuv"])
        assert iuv[..., 1:].max() > 255, "U and V use all 16 bits, so an 8-bit read could not pass"
        np.testing.assert_array_equal(sample["iuv"], iuv)
        np.testing.assert_array_equal(sample["part"], iuv[..., 0])
        np.testing.assert_array_equal(sample["uv"], iuv[..., 1:] / np.float32(65535))
        name, depth = decode_exr_single_f32(files["depth"])
        assert name == "Z" and depth.shape == (h, w)
        np.testing.assert_array_equal(sample["depth"], depth)
        name, distortion = decode_exr_single_f32(files["distortion"])
        assert name == "Y"
        np.testing.assert_array_equal(sample["distortion"], distortion)
        mask = decode_png8_grey(files["mask"])
        assert sample["mask"].dtype == np.uint8 and sample["mask"].shape == (h, w)
        np.testing.assert_array_equal(sample["mask"], mask)
        # The labels agree with each other: body pixels have depth, distortion = T_z / z, and are
        # person pixels of a mask that holds 0 and 255 only.
        body = iuv[..., 0] > 0
        assert set(np.unique(mask)) <= {0, 255} and body.any()
        assert (mask[body] == 255).all()
        np.testing.assert_array_equal(depth > 0, body)
        np.testing.assert_array_equal(distortion[body], (rec["T_z"] / depth[body].astype(np.float64)).astype(np.float32))
        assert sample["tau"] == pytest.approx(float(distortion.max()), rel=1e-6)


def test_camera_smpl_and_keypoints_equal_the_records(dataset_dir, records):
    ds = PDHumanDataset(dataset_dir, "test")
    for sample, rec in zip(ds, records["test"]):
        assert sample["id"] == rec["id"]
        np.testing.assert_array_equal(sample["K"], np.array(rec["camera"]["K"]))
        np.testing.assert_array_equal(sample["R"], np.array(rec["camera"]["R"]))
        np.testing.assert_array_equal(sample["t"], np.array(rec["camera"]["t"]))
        for key in ("betas", "global_orient", "body_pose", "transl", "global_orient_world", "transl_world"):
            np.testing.assert_array_equal(sample["smpl"][key], np.array(rec["body"][key]), err_msg=key)
        assert sample["smpl"]["body_pose"].shape == (23, 3)
        np.testing.assert_array_equal(sample["keypoints2d"], np.array(rec["joints2d"]))
        np.testing.assert_array_equal(sample["keypoints3d"], np.array(rec["joints3d_cam"]))
        np.testing.assert_array_equal(sample["joints_visible"], np.array(rec["joints_visible"]))
        assert sample["K"][0, 0] == rec["camera"]["focal_px"]


def test_protocols_select_their_ids(dataset_dir, records):
    for k in range(1, 6):
        ids = open(dataset_dir / "protocols" / f"test_p{k}.txt").read().split()
        ds = PDHumanDataset(dataset_dir, "test", protocol=k)
        assert [r["id"] for r in ds.records] == ids
        assert all(r["tau"] >= [1.4, 1.8, 2.2, 2.6, 3.0][k - 1] for r in ds.records)
    with pytest.raises(ValueError, match="protocols 1..5"):
        PDHumanDataset(dataset_dir, "test", protocol=6)
    with pytest.raises(ValueError, match="'val' is not in this dataset"):
        PDHumanDataset(dataset_dir, "val")


def test_torch_adapter_yields_tensors(dataset_dir):
    torch = pytest.importorskip("torch", reason="torch is not installed: the torch adapter is not tested")
    ds = torch_dataset(dataset_dir, "test")
    plain = PDHumanDataset(dataset_dir, "test")
    sample = next(iter(torch.utils.data.DataLoader(ds, batch_size=2)))
    assert sample["rgb"].shape == (2, *plain[0]["rgb"].shape)
    assert torch.equal(sample["depth"][1], torch.from_numpy(plain[1]["depth"]))
    assert torch.equal(sample["smpl"]["body_pose"][0], torch.from_numpy(plain[0]["smpl"]["body_pose"]))


@pytest.mark.parametrize("rgb_order_decode", [True, False], ids=["IMREAD_COLOR_RGB", "BGR then swapped"])
def test_both_iuv_decode_paths_equal_the_file(dataset_dir, records, monkeypatch, rgb_order_decode):
    """OpenCV with IMREAD_COLOR_RGB decodes the IUV straight into RGB order; older OpenCV (the
    dependency floor) decodes BGR and swaps: both give the file's 16-bit values."""
    if not rgb_order_decode:
        monkeypatch.setattr(pdhuman_reader.decode, "_IMREAD_COLOR_RGB", None)
    elif pdhuman_reader.decode._IMREAD_COLOR_RGB is None:
        pytest.skip("this OpenCV has no IMREAD_COLOR_RGB")
    for rec in records["test"][:2]:
        path = dataset_dir / rec["files"]["iuv"]["path"]
        iuv = read_iuv_png(path)
        assert iuv.dtype == np.uint16 and iuv.flags.c_contiguous
        np.testing.assert_array_equal(iuv, decode_png16_rgb(path))


@pytest.mark.parametrize("into", [False, True], ids=["new arrays", "into given arrays"])
def test_part_and_uv_over_every_16_bit_value(into):
    iuv = np.stack([np.arange(65536) % 25, np.arange(65536), np.arange(65536)[::-1]], axis=-1).astype(np.uint16).reshape(256, 256, 3)
    if into:
        given = np.full((256, 256), 99, np.uint8), np.full((256, 256, 2), -1, np.float32)
        part, uv = part_and_uv(iuv, *given)
        assert part is given[0] and uv is given[1]
    else:
        part, uv = part_and_uv(iuv)
    assert part.dtype == np.uint8 and uv.dtype == np.float32 and uv.shape == (256, 256, 2) and uv.flags.c_contiguous
    np.testing.assert_array_equal(part, iuv[..., 0])
    np.testing.assert_array_equal(uv, iuv[..., 1:].astype(np.float32) / np.float32(65535))
