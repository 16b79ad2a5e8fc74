"""Writes the bad-input corpus that tests/robustness.rs feeds to `pdhuman`: small malformed files of
every format the generator reads, one defect each. The files are committed; this script says how
each was made. Run: python3 tests/corpus/make_corpus.py (needs numpy)."""

import io, os, pickle, struct, zipfile
import numpy as np

ROOT = os.path.dirname(os.path.abspath(__file__))


def put(folder, name, data):
    os.makedirs(os.path.join(ROOT, folder), exist_ok=True)
    with open(os.path.join(ROOT, folder, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def npz_bytes(**arrays):
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def npy_member(header, payload):
    """A raw .npy stream with a hand-written header dict (padded as numpy pads it)."""
    text = header.encode("latin1")
    pad = 64 - (10 + len(text) + 1) % 64
    text += b" " * pad + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text + payload


def zip_of(members, compression=zipfile.ZIP_STORED):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as z:
        for name, data in members.items():
            # A fixed timestamp keeps the files byte-identical from run to run.
            z.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), data, compress_type=compression)
    return buf.getvalue()


# ---- body models (pdhuman body info FILE; generate --body FILE) ----
V = 8
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
f32 = np.float32
GOOD = dict(v_template=np.linspace(-1, 1, V * 3, dtype=f32).reshape(V, 3), shapedirs=np.zeros((V, 3, 10), f32),
            posedirs=np.zeros((V, 3, 207), f32), J_regressor=np.full((24, V), 1.0 / V, f32),
            weights=np.tile(np.eye(24, dtype=f32)[:1], (V, 1)), kintree_table=np.array([PARENTS, list(range(24))]),
            f=np.array([[0, 1, 2], [2, 3, 4]]))


def model(**changes):
    m = dict(GOOD)
    for k, v in changes.items():
        if v is None:
            del m[k]
        else:
            m[k] = v
    return m


good_npz = npz_bytes(**GOOD)
put("body", "truncated.npz", good_npz[: len(good_npz) // 2])
put("body", "not_a_zip.npz", b"this is a text file, not a numpy archive\n")
put("body", "shape_mismatch.npz", npz_bytes(**model(shapedirs=np.zeros((V + 1, 3, 10), f32))))
put("body", "nan_template.npz", npz_bytes(**model(v_template=np.full((V, 3), np.nan, f32))))
put("body", "inf_weights.npz", npz_bytes(**model(weights=np.full((V, 24), np.inf, f32))))
put("body", "missing_weights.npz", npz_bytes(**model(weights=None)))
put("body", "face_out_of_range.npz", npz_bytes(**model(f=np.array([[0, 1, V + 5]]))))
put("body", "bad_parents.npz", npz_bytes(**model(kintree_table=np.array([[-1] + list(range(1, 24)), list(range(24))]))))
put("body", "weights_do_not_sum.npz", npz_bytes(**model(weights=np.full((V, 24), 0.5, f32))))
put("body", "string_template.npz", npz_bytes(**model(v_template=np.array([["a", "b", "c"]] * V))))
put("body", "complex_template.npz", npz_bytes(**model(v_template=np.zeros((V, 3), np.complex64))))
# A header claiming 10^12 float64 elements over 8 bytes of data: refused without allocating.
members = {k + ".npy": (lambda b: (np.save(b, v), b.getvalue())[1])(io.BytesIO()) for k, v in GOOD.items()}
members["v_template.npy"] = npy_member("{'descr': '<f8', 'fortran_order': False, 'shape': (1000000, 1000000), }", b"\0" * 8)
put("body", "huge_header.npz", zip_of(members, zipfile.ZIP_DEFLATED))
members = dict(members)
members["v_template.npy"] = b"\x93NUMPX\x01\x00" + members["f.npy"][8:]
put("body", "bad_npy_magic.npz", zip_of(members, zipfile.ZIP_DEFLATED))
members["v_template.npy"] = npy_member("{'descr': '<f4', 'fortran_order': Maybe, 'shape': (8, 3), }", b"\0" * 96)
put("body", "bad_npy_header.npz", zip_of(members, zipfile.ZIP_DEFLATED))
put("body", "garbage.pkl", bytes(range(256)) * 4)
good_pkl = pickle.dumps({k: v for k, v in GOOD.items()}, protocol=2)
put("body", "truncated.pkl", good_pkl[: len(good_pkl) // 3])
put("body", "list_not_dict.pkl", pickle.dumps([1, 2, 3], protocol=2))
put("body", "missing_faces.pkl", pickle.dumps({k: v for k, v in GOOD.items() if k != "f"}, protocol=2))
# 100,000 nested empty lists: a reader that recursed per level would overflow its stack.
put("body", "deep_nesting.pkl", b"\x80\x02" + b"]" * 100_000 + b"a" * 99_999 + b".")
put("body", "empty.npz", b"")

# ---- recipes (pdhuman generate --recipe FILE) ----
put("recipe", "syntax_error.toml", 'name = "x\n[camera\n')
put("recipe", "unknown_key.toml", 'name = "x"\n[camera]\nfov = [10, 140]\n')
put("recipe", "nan_fov.toml", 'name = "x"\n[camera]\nfov_deg = [nan, 140.0]\n')
put("recipe", "wrong_type.toml", 'name = "x"\nseed = "zero"\n')
put("recipe", "negative_count.toml", 'name = "x"\n[splits.train]\ncount = -4\n')
put("recipe", "huge_image.toml", 'name = "x"\n[image]\nwidth = 1000000\nheight = 1000000\n')
put("recipe", "not_utf8.toml", b'name = "\xff\xfe"\n')
put("recipe", "bad_pose_source.toml", 'name = "x"\n[pose]\n[[pose.sources]]\nkind = "kinect"\n')

# ---- BVH motions (a recipe's [[pose.sources]] kind = "bvh") ----
def bvh(frames_line="Frames: 2", rows=None, channels="CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation", names=("Hips", "LowerBack")):
    rows = rows if rows is not None else ["0 0 0 0 0 0 0 0 0"] * 2
    return "\n".join(["HIERARCHY", f"ROOT {names[0]}", "{", "  OFFSET 0 0 0", "  " + channels,
                      f"  JOINT {names[1]}", "  {", "    OFFSET 0 1 0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
                      "    End Site", "    {", "      OFFSET 0 1 0", "    }", "  }", "}", "MOTION", frames_line,
                      "Frame Time: 0.033333"] + rows) + "\n"

put("bvh", "truncated.bvh", bvh(frames_line="Frames: 5"))
put("bvh", "nan_value.bvh", bvh(rows=["0 0 0 nan 0 0 0 0 0", "0 0 0 0 0 0 0 0 0"]))
put("bvh", "short_row.bvh", bvh(rows=["0 0 0 0 0 0 0 0", "0 0 0 0 0 0 0 0 0"]))
put("bvh", "huge_frame_count.bvh", bvh(frames_line="Frames: 1000000000000"))
put("bvh", "no_hierarchy.bvh", "MOTION\nFrames: 1\nFrame Time: 0.1\n0\n")
put("bvh", "unknown_skeleton.bvh", bvh(names=("Root", "Thing")))
put("bvh", "not_utf8.bvh", b"HIERARCHY\nROOT \xff\xfe\n")
# 50,000 nested joints: a parser that recursed per joint would overflow its stack.
depth = 50_000
put("bvh", "deep_nesting.bvh", "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    + "JOINT j\n{\nOFFSET 0 0 0\n" * depth + "}\n" * (depth + 1) + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n")

# ---- AMASS motions (kind = "amass") ----
T = 2
put("amass", "bad_width.npz", npz_bytes(poses=np.zeros((T, 70))))
put("amass", "nan_pose.npz", npz_bytes(poses=np.where(np.arange(T * 72).reshape(T, 72) == 40, np.nan, 0.0)))
put("amass", "trans_mismatch.npz", npz_bytes(poses=np.zeros((T, 72)), trans=np.zeros((T + 1, 3))))
put("amass", "missing_poses.npz", npz_bytes(trans=np.zeros((T, 3))))
put("amass", "string_poses.npz", npz_bytes(poses=np.array([["x"] * 72] * T)))
amass_ok = npz_bytes(poses=np.zeros((T, 72)), trans=np.zeros((T, 3)))
put("amass", "truncated.npz", amass_ok[:200])
put("amass", "zero_framerate.npz", npz_bytes(poses=np.zeros((T, 72)), mocap_framerate=np.array(0.0)))

# ---- environment maps (appearance.environments = a folder) ----
def hdr(width, height, texels=None):
    head = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n".encode()
    count = width * height if texels is None else texels
    return head + bytes([128, 64, 32, 128]) * count


def exr(width, height, value=0.5, claimed=None):
    def attr(name, kind, data):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data
    chans = b"".join(c.encode() + b"\0" + struct.pack("<iBBBBii", 1, 0, 0, 0, 0, 1, 1) for c in "BGR") + b"\0"
    cw, ch = claimed or (width, height)
    box = struct.pack("<iiii", 0, 0, cw - 1, ch - 1)
    header = (attr("channels", "chlist", chans) + attr("compression", "compression", b"\0")
              + attr("dataWindow", "box2i", box) + attr("displayWindow", "box2i", box)
              + attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
              + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0))
              + attr("screenWindowWidth", "float", struct.pack("<f", 1.0)) + b"\0")
    start = 8 + len(header) + 8 * height
    row = np.full(width * 3, value, np.float16).tobytes()
    lines = b"".join(struct.pack("<ii", y, len(row)) + row for y in range(height))
    offsets = b"".join(struct.pack("<Q", start + y * (8 + len(row))) for y in range(height))
    return struct.pack("<ii", 20000630, 2) + header + offsets + lines

good_exr = exr(4, 2)
put("environment", "truncated.exr", good_exr[: len(good_exr) - 20])
put("environment", "not_2to1.hdr", hdr(3, 2))
put("environment", "negative.exr", exr(4, 2, value=-1.0))
put("environment", "infinite.exr", exr(4, 2, value=np.inf))
put("environment", "garbage.hdr", b"#?RADIANCE\nthis is not a header\n")
put("environment", "huge_claim.hdr", hdr(2_000_000, 1_000_000, texels=4))
put("environment", "huge_claim.exr", exr(4, 2, claimed=(65536, 32768)))
put("environment", "unsupported.png", b"\x89PNG\r\n\x1a\n")

# ---- anny wheels (pdhuman body build-open --wheel FILE --out OUT) ----
put("wheel", "not_a_zip.whl", b"PK\x03\x04 but nothing else\n")
put("wheel", "wrong_version.whl", zip_of({"anny-0.6.2.dist-info/METADATA": "Name: anny\nVersion: 0.5.0\n"}))
put("wheel", "metadata_only.whl", zip_of({"anny-0.6.2.dist-info/METADATA": "Name: anny\nVersion: 0.6.2\n"}))
whole = zip_of({"anny-0.6.2.dist-info/METADATA": "Name: anny\nVersion: 0.6.2\n" + "x" * 4000}, zipfile.ZIP_DEFLATED)
put("wheel", "truncated.whl", whole[: len(whole) // 2])
# METADATA's central-directory entry claims 10^12 uncompressed bytes: refused without allocating.
w = bytearray(zip_of({"anny-0.6.2.dist-info/METADATA": "Name: anny\nVersion: 0.6.2\n"}))
cd = w.rfind(b"PK\x01\x02")
w[cd + 24: cd + 28] = struct.pack("<I", 0xFFFFFFFF)
put("wheel", "huge_size.whl", bytes(w))
print("corpus written to", ROOT)
