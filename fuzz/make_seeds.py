"""Writes the fuzz seeds in fuzz/seeds/TARGET/: small valid inputs of every format, so mutation
starts from files that reach deep into each parser. Run from anywhere: python3 fuzz/make_seeds.py
[ANNY_WHEEL]. Needs numpy; the wheel (for real torch checkpoints) is optional."""

import io, os, pickle, sys, zipfile
import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds")
WHEEL = sys.argv[1] if len(sys.argv) > 1 else os.path.expanduser("~/.cache/pdhuman/anny-0.6.2-py3-none-any.whl")


def put(target, name, data):
    os.makedirs(os.path.join(ROOT, target), exist_ok=True)
    with open(os.path.join(ROOT, target, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def npy_bytes(array):
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=True)
    return buf.getvalue()


def npz_bytes(compressed=False, **arrays):
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    return buf.getvalue()


# npy: every dtype the reader supports, Fortran order, 0-d, strings.
put("npy", "f32.npy", npy_bytes(np.arange(6, dtype=np.float32).reshape(2, 3)))
put("npy", "f64_fortran.npy", npy_bytes(np.asfortranarray(np.arange(12.0).reshape(3, 4))))
put("npy", "i64.npy", npy_bytes(np.array([-1, 0, 2**40])))
put("npy", "u8_3d.npy", npy_bytes(np.arange(24, dtype=np.uint8).reshape(2, 3, 4)))
put("npy", "bool.npy", npy_bytes(np.array([True, False])))
put("npy", "str.npy", npy_bytes(np.array(["female", "male"])))
put("npy", "scalar.npy", npy_bytes(np.float64(3.5)))
put("npy", "i32_empty.npy", npy_bytes(np.zeros((0, 3), np.int32)))

# npz: stored and deflated, with a pickled dict (HumanData's `smpl`).
small = dict(a=np.arange(4.0), b=np.eye(3, dtype=np.float32), name=np.array("x"))
put("npz", "stored.npz", npz_bytes(**small))
put("npz", "deflated.npz", npz_bytes(compressed=True, **small))
put("npz", "object_dict.npz", npz_bytes(smpl=np.array(dict(betas=np.zeros((2, 10), np.float32)), dtype=object), n=np.int64(2)))

# pickle: numpy arrays in dicts and lists, protocols 2 and 4, a chumpy-like object.
value = dict(v_template=np.zeros((4, 3)), f=np.array([[0, 1, 2]], np.uint32), names=["a", "b"], w=0.5, n=None, flag=True, t=(1, 2))
put("pickle", "dict_p2.pkl", pickle.dumps(value, protocol=2))
put("pickle", "dict_p4.pkl", pickle.dumps(value, protocol=4))
put("pickle", "list_p0.pkl", pickle.dumps([1, 2.5, "s", b"b", {1: 2}], protocol=0))
put("pickle", "object_array.pkl", np.array(dict(k=np.arange(3)), dtype=object).dumps())

# torch: a checkpoint in torch's zip layout written without torch (stand-in `torch` modules give
# the GLOBAL names, a persistent_id hook the storage keys), as pyio's own tests write them.
def fake_torch():
    import collections, sys, tempfile, types
    torch = types.ModuleType("torch"); utils = types.ModuleType("torch._utils")
    def _rebuild_tensor_v2(*a): pass
    utils._rebuild_tensor_v2 = _rebuild_tensor_v2
    utils._rebuild_tensor_v2.__module__ = "torch._utils"
    class FloatStorage: pass
    class LongStorage: pass
    FloatStorage.__module__ = LongStorage.__module__ = "torch"
    # pickle finds globals by module and qualified name.
    _rebuild_tensor_v2.__qualname__ = "_rebuild_tensor_v2"
    FloatStorage.__qualname__, LongStorage.__qualname__ = "FloatStorage", "LongStorage"
    torch.FloatStorage, torch.LongStorage, torch._utils = FloatStorage, LongStorage, utils
    sys.modules["torch"], sys.modules["torch._utils"] = torch, utils
    class Storage:
        def __init__(self, cls, key, array): self.cls, self.key, self.array = cls, key, array
    class Tensor:
        def __init__(self, *args): self.args = args
        def __reduce__(self): return (_rebuild_tensor_v2, self.args + (False, collections.OrderedDict()))
    class Pickler(pickle.Pickler):
        def persistent_id(self, obj):
            return ("storage", obj.cls, obj.key, "cpu", obj.array.size) if isinstance(obj, Storage) else None
    s0 = Storage(FloatStorage, "0", np.linspace(0, 1, 12, dtype=np.float32))
    s1 = Storage(LongStorage, "1", np.array([3, -1, 7], np.int64))
    obj = collections.OrderedDict(w=Tensor(s0, 0, (3, 4), (4, 1)), t=Tensor(s0, 2, (2, 2), (1, 2)), ids=Tensor(s1, 0, (3,), (1,)),
                                  meta=dict(names=["a", "b"], scale=0.5))
    buf = io.BytesIO(); Pickler(buf, protocol=2).dump(obj)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("archive/data.pkl", buf.getvalue()); z.writestr("archive/byteorder", "little")
        for st in (s0, s1):
            z.writestr("archive/data/" + st.key, st.array.tobytes())
    del sys.modules["torch"], sys.modules["torch._utils"]
    return out.getvalue()

put("torch", "tensors.pth", fake_torch())

# From the anny wheel when it is here (not committed: the wheel's content stays in the wheel; see
# fuzz/.gitignore): its two smallest checkpoints (real torch output) and a small wheel-shaped zip.
if os.path.exists(WHEEL):
    with zipfile.ZipFile(WHEEL) as z:
        for name in ["boys.pth", "girls.pth"]:
            put("torch", "from-wheel-" + name, z.read("anny/data/shape_calibration/" + name))
        calibration = {n: z.read("anny/data/shape_calibration/" + n) for n in ["boys.pth", "girls.pth"]}
        metadata = z.read("anny-0.6.2.dist-info/METADATA")
    # wheel: the version-checked METADATA and the calibration members, so a mutated zip gets as far
    # as the mesh; and a wheel that is only METADATA.
    for name, members in [("from-wheel-calibration.whl", calibration), ("from-wheel-metadata.whl", {})]:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("anny-0.6.2.dist-info/METADATA", metadata[:200] + b"\nVersion: 0.6.2\n")
            for member, data in members.items():
                z.writestr("anny/data/shape_calibration/" + member, data)
        put("wheel", name, buf.getvalue())

# wheel (always): a zip holding only a METADATA of the right version, so mutation reaches the
# member reads.
buf = io.BytesIO()
with zipfile.ZipFile(buf, "w") as z:
    z.writestr(zipfile.ZipInfo("anny-0.6.2.dist-info/METADATA", date_time=(1980, 1, 1, 0, 0, 0)), "Name: anny\nVersion: 0.6.2\n")
put("wheel", "metadata.whl", buf.getvalue())

# recipe: the repository's recipes and a pose/environment variant.
here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "manifests")
for name in ["ci-tiny.toml", "pdhuman.toml"]:
    with open(os.path.join(here, name)) as f:
        put("recipe", name, f.read())
put("recipe", "poses.toml", """name = "poses"
seed = 3
[image]
width = 64
height = 48
rgb_format = "jpeg"
[camera]
fov_deg = [20.0, 100.0]
[splits.train]
count = 2
[splits.test]
count = 1
protocols = [1.4]
[pose]
[[pose.sources]]
kind = "library"
weight = 2.0
[[pose.sources]]
kind = "bvh"
files = ["walk.bvh"]
stride = 2
skeleton = "cmu"
[appearance]
environments = "maps"
""")

# bvh: a CMU-named and a Mixamo-named skeleton with two frames.
def bvh(names, root_channels=6):
    lines = ["HIERARCHY", f"ROOT {names[0]}", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for name in names[1:]:
        lines += [f"  JOINT {name}", "  {", "    OFFSET 0 1.5 0", "    CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["    End Site", "    {", "      OFFSET 0 1 0", "    }"]
    lines += ["  }"] * (len(names) - 1) + ["}", "MOTION", "Frames: 2", "Frame Time: 0.0333333"]
    width = 6 + 3 * (len(names) - 1)
    lines += [" ".join(f"{(i * 7 + k) % 13 - 6:.2f}" for k in range(width)) for i in range(2)]
    return "\n".join(lines) + "\n"

put("bvh", "cmu.bvh", bvh(["Hips", "LowerBack", "Spine", "Neck"]))
put("bvh", "mixamo.bvh", bvh(["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2"]))

# amass: SMPL-H width with trans, betas and framerate; SMPL width without. First byte: the stride.
T = 3
put("amass", "smplh.npz", b"\x00" + npz_bytes(poses=np.linspace(-1, 1, T * 156).reshape(T, 156), trans=np.zeros((T, 3)),
                                         betas=np.zeros(16), mocap_framerate=np.array(120.0), gender=np.array("male")))
put("amass", "smpl_f32.npz", b"\x01" + npz_bytes(poses=np.zeros((2, 72), np.float32)))

# environment: first byte even = .exr, odd = .hdr. A 4x2 Radiance HDR (flat RLE-free scanlines)
# and a 4x2 OpenEXR written by hand (scanline, uncompressed, half RGB).
def hdr(width, height):
    head = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {height} +X {width}\n".encode()
    return head + bytes([128, 64, 32, 128]) * (width * height)

def exr(width, height):
    import struct
    def attr(name, kind, data):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(data)) + data
    chans = b"".join(c.encode() + b"\0" + struct.pack("<iBBBBii", 1, 0, 0, 0, 0, 1, 1) for c in "BGR") + b"\0"
    box = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    header = (attr("channels", "chlist", chans) + attr("compression", "compression", b"\0")
              + attr("dataWindow", "box2i", box) + attr("displayWindow", "box2i", box)
              + attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
              + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0))
              + attr("screenWindowWidth", "float", struct.pack("<f", 1.0)) + b"\0")
    start = 8 + len(header) + 8 * height
    row = np.full(width * 3, 0.5, np.float16).tobytes()
    lines = b"".join(struct.pack("<ii", y, len(row)) + row for y in range(height))
    offsets = b"".join(struct.pack("<Q", start + y * (8 + len(row))) for y in range(height))
    return struct.pack("<ii", 20000630, 2) + header + offsets + lines

put("environment", "map.hdr", b"\x01" + hdr(4, 2))
put("environment", "map.exr", b"\x00" + exr(4, 2))

# body: a minimal valid SMPL-format model (8 vertices) as .npz (first byte even) and .pkl (odd).
V = 8
parents = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
f32 = np.float32
model = dict(v_template=np.random.default_rng(0).normal(size=(V, 3)).astype(f32), shapedirs=np.zeros((V, 3, 10), f32),
             posedirs=np.zeros((V, 3, 207), f32), J_regressor=np.full((24, V), 1.0 / V, f32),
             weights=np.tile(np.eye(24, dtype=f32)[:1], (V, 1)), kintree_table=np.array([parents, list(range(24))]),
             f=np.array([[0, 1, 2], [2, 3, 4]]), gender=np.array("neutral"))
put("body", "model.npz", b"\x00" + npz_bytes(compressed=True, **model))
put("body", "model.pkl", b"\x01" + pickle.dumps(model, protocol=2))
print("seeds written to", ROOT)
