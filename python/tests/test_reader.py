"""PDHumanDataset against the files, decoded here independently of the reader (our own PNG and EXR
decoders on zlib and numpy), and against the records."""

import json
import struct
import zlib

import numpy as np
import pytest

from pdhuman_reader import PDHumanDataset, torch_dataset


def decode_png16_rgb(path):
    """Minimal PNG decoder for 16-bit RGB, non-interlaced: IDAT, inflate, undo the row filters."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert (depth, colour, interlace) == (16, 2, 0)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    raw, bpp = zlib.decompress(idat), 6
    stride = width * bpp
    prev, out = bytearray(stride), bytearray()
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out += line
        prev = line
    return np.frombuffer(bytes(out), dtype=">u2").reshape(height, width, 3).astype(np.uint16)


def unrle(block):
    """OpenEXR's run-length code: a signed count byte; n < 0 copies -n literal bytes, n >= 0
    repeats the next byte n + 1 times."""
    out, i = bytearray(), 0
    while i < len(block):
        n = struct.unpack("b", block[i : i + 1])[0]
        if n < 0:
            out += block[i + 1 : i + 1 - n]
            i += 1 - n
        else:
            out += block[i + 1 : i + 2] * (n + 1)
            i += 2
    return bytes(out)


def decode_exr_single_f32(path):
    """Minimal EXR decoder for one float32 channel in scanlines, uncompressed, RLE, ZIPS or ZIP."""
    data = open(path, "rb").read()
    assert struct.unpack("<I", data[:4])[0] == 20000630
    pos, attrs = 8, {}
    while data[pos] != 0:
        end = data.index(b"\0", pos)
        name = data[pos:end].decode()
        end2 = data.index(b"\0", end + 1)
        size = struct.unpack("<i", data[end2 + 1 : end2 + 5])[0]
        attrs[name] = data[end2 + 5 : end2 + 5 + size]
        pos = end2 + 5 + size
    pos += 1
    channel = attrs["channels"]
    name = channel[: channel.index(b"\0")].decode()
    assert struct.unpack("<i", channel[len(name) + 1 : len(name) + 5])[0] == 2, "float32"
    assert channel[len(name) + 1 + 16 :] == b"\0", "one channel"
    xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"])
    width, height = xmax - xmin + 1, ymax - ymin + 1
    compression = attrs["compression"][0]
    lines = {0: 1, 1: 1, 2: 1, 3: 16}[compression]
    chunks = (height + lines - 1) // lines
    offsets = struct.unpack(f"<{chunks}Q", data[pos : pos + 8 * chunks])
    image = np.zeros((height, width), dtype=np.float32)
    for offset in offsets:
        y, size = struct.unpack("<ii", data[offset : offset + 8])
        block = data[offset + 8 : offset + 8 + size]
        n = min(lines, ymax + 1 - y)
        expected = n * width * 4
        if compression != 0 and size < expected:
            unpacked = unrle(block) if compression == 1 else zlib.decompress(block)
            d = np.frombuffer(unpacked, dtype=np.uint8).astype(np.int64)
            # Undo the predictor (each byte stored as its difference to the previous + 128) ...
            t = ((d[0] + np.concatenate([[0], np.cumsum(d[1:] - 128)])) % 256).astype(np.uint8)
            # ... then the split into even bytes (first half) and odd bytes (second half).
            half = (len(t) + 1) // 2
            raw = np.empty_like(t)
            raw[0::2], raw[1::2] = t[:half], t[half:]
            block = raw.tobytes()
        image[y - ymin : y - ymin + n] = np.frombuffer(block, dtype="<f4").reshape(n, width)
    return name, image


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
        np.testing.assert_array_equal(sample["iuv"], iuv)
        np.testing.assert_array_equal(sample["part"], iuv[..., 0])
        np.testing.assert_array_equal(sample["uv"], iuv[..., 1:] / np.float32(65535))
        name, depth = decode_exr_single_f32(files["depth"])
        assert name == "Z" and depth.shape == (h, w)
        np.testing.assert_array_equal(sample["depth"], depth)
        name, distortion = decode_exr_single_f32(files["distortion"])
        assert name == "Y"
        np.testing.assert_array_equal(sample["distortion"], distortion)
        # The labels agree with each other: body pixels have depth, distortion = T_z / z.
        body = iuv[..., 0] > 0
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
