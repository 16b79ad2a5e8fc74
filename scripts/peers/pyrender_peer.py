"""The pyrender/OSMesa peer: per sample the four image files pdhuman writes, timed as a loop.

Run by scripts/bench_peers.py in its own venv with PYOPENGL_PLATFORM=osmesa; prints one JSON line
{"samples", "seconds", "samples_per_s"}. What it does, and does not do:
- the open body's rest mesh (T pose, from the cache's open_body_v2.npz), unposed and unshaped;
  the camera's random azimuth stands in for a random body rotation;
- dolly-zoom cameras drawn like the default recipe's (dolly_zoom.py);
- RGB: one skin colour with a Lambert term baked into the vertex colours once, rendered unlit
  (pyrender's FLAT flag): flat lighting, no environment map, no clothing, no antialiasing;
- IUV: part index (argmax skinning weight per vertex) and one UV per vertex as vertex colours,
  interpolated across triangles and read back at 8 bits: approximate (pdhuman's is exact per
  triangle and 16-bit);
- depth from the IUV pass; distortion = T_z / depth on body pixels.
Two render passes per sample (pyrender draws into one colour target).
"""

import argparse
import json
import math
import random
import time
from pathlib import Path

import cv2
import numpy as np
import OpenEXR
import pyrender
from dolly_zoom import draw_camera

NEAR_M, FAR_M = 0.01, 100.0
LIGHT_DIRECTION = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
SKIN_LINEAR = np.array([0.80, 0.57, 0.45])


def body_arrays(npz_path):
    """Rest vertices, faces, per-vertex part index (1..24), per-vertex UV, and the pelvis."""
    body = np.load(npz_path)
    vertices = body["v_template"].astype(np.float32)
    faces = body["f"].astype(np.uint32)
    parts = body["weights"].argmax(axis=1) + 1
    uv = np.zeros((len(vertices), 2), np.float32)
    # One UV per vertex: one of the corners that name it wins (seams become approximate).
    uv[faces.reshape(-1)] = body["vt"][body["ft"].reshape(-1)]
    pelvis = body["J_regressor"][0] @ vertices
    return vertices, faces, parts, uv, pelvis


def vertex_normals(vertices, faces):
    corners = vertices[faces]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, faces[:, k], face_normals)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def flat_mesh(vertices, faces, rgba):
    material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0])
    primitive = pyrender.Primitive(positions=vertices, indices=faces, color_0=rgba, material=material)
    return pyrender.Mesh([primitive])


def look_at_pose(eye, target, roll_rad):
    """Camera-to-world pose in OpenGL convention (the camera looks down its -z)."""
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    right, up = c * right + s * up, -s * right + c * up
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, up, -forward, eye
    return pose


def render_only(renderer, scene, meshes, shown, flags):
    """Colour and depth of the scene with only meshes[shown] visible."""
    for index, mesh in enumerate(meshes):
        mesh.is_visible = index == shown
    return renderer.render(scene, flags=flags)


def write_exr(path, channel, image):
    header = {"compression": OpenEXR.RLE_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {channel: image}) as exr:
        exr.write(str(path))


def write_sample(out, index, rgb, iuv8, depth, t_z):
    name = f"{index:08d}"
    cv2.imwrite(str(out / "rgb" / f"{name}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    iuv = iuv8.astype(np.uint16)  # R = part index as drawn (part / 255), G, B = U, V at 8 bits
    iuv[..., 1:] *= 257
    cv2.imwrite(str(out / "iuv" / f"{name}.png"), cv2.cvtColor(iuv, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    body = depth > 0
    write_exr(out / "depth" / f"{name}.exr", "Z", depth.astype(np.float32))
    distortion = np.where(body, t_z / np.where(body, depth, 1.0), 0.0).astype(np.float32)
    write_exr(out / "distortion" / f"{name}.exr", "Y", distortion)


def run(args):
    vertices, faces, parts, uv, pelvis = body_arrays(args.body)
    shade = 0.35 + 0.65 * np.clip(vertex_normals(vertices, faces) @ LIGHT_DIRECTION, 0.0, 1.0)
    skin = np.concatenate([np.power(SKIN_LINEAR * shade[:, None], 1 / 2.2), np.ones((len(vertices), 1))], axis=1)
    labels = np.concatenate([parts[:, None] / 255.0, uv, np.ones((len(vertices), 1))], axis=1)
    # One scene holding both meshes, shown in turn: pyrender re-uploads everything when the scene
    # object changes between renders, so two scenes would time uploads, not drawing.
    scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[1.0, 1.0, 1.0])
    meshes = [flat_mesh(vertices, faces, rgba.astype(np.float32)) for rgba in (skin, labels)]
    for mesh in meshes:
        scene.add(mesh)
    camera = pyrender.PerspectiveCamera(yfov=1.0, znear=NEAR_M, zfar=FAR_M, aspectRatio=args.width / args.height)
    camera_node = scene.add(camera)
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    radius = float(vertices[:, 1].max() - vertices[:, 1].min()) / 2
    out = Path(args.out)
    for kind in ("rgb", "iuv", "depth", "distortion"):
        (out / kind).mkdir(parents=True, exist_ok=True)
    renderer = pyrender.OffscreenRenderer(args.width, args.height)
    rng = random.Random(args.seed)
    flags = pyrender.RenderFlags.FLAT
    start = time.perf_counter()
    for index in range(args.count):
        drawn = draw_camera(rng, radius)
        target = centre + np.array(drawn.look_at_offset)
        camera.yfov, pose = drawn.fov, look_at_pose(target + drawn.distance * np.array(drawn.direction()), target, drawn.roll)
        scene.set_pose(camera_node, pose)
        rgb, _ = render_only(renderer, scene, meshes, 0, flags)
        iuv8, depth = render_only(renderer, scene, meshes, 1, flags)
        t_z = float(-(np.linalg.inv(pose) @ np.append(pelvis, 1.0))[2])
        write_sample(out, index, rgb[..., :3], iuv8[..., :3], depth, t_z)
    seconds = time.perf_counter() - start
    renderer.delete()
    return {"samples": args.count, "seconds": seconds, "samples_per_s": args.count / seconds}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--body", required=True, help="open_body_v2.npz (SMPL-format arrays)")
    parser.add_argument("--out", required=True, help="output folder: rgb/, iuv/, depth/, distortion/")
    parser.add_argument("--count", type=int, default=300)
    parser.add_argument("--width", type=int, default=512)
    parser.add_argument("--height", type=int, default=512)
    parser.add_argument("--seed", type=int, default=0)
    print(json.dumps(run(parser.parse_args())))


if __name__ == "__main__":
    main()
