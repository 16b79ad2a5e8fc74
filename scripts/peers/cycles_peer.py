"""The Blender Cycles peer (PDHuman's own renderer): seconds per frame at a given sample count.

Run by scripts/bench_peers.py as `blender -b --factory-startup --python cycles_peer.py -- ARGS`;
prints one line `CYCLES_RESULT {json}` with each frame's wall and CPU seconds. Each frame is the open body's rest
mesh (T pose, smooth shaded, one Principled BSDF skin) lit by an equirectangular HDRI that is also
the background, seen by a camera whose azimuth, elevation and FoV change per frame; Cycles on the
CPU, path tracing at --samples, no denoising (Blender's default denoiser would only add time).
Only bpy.ops.render.render is timed: Blender's start, scene building and the PNG write are not.
RGB only: the labels PDHuman also needs (IUV, depth, distortion) would cost Cycles further passes.
"""

import argparse
import json
import math
import os
import random
import sys
import time

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dolly_zoom import draw_camera  # noqa: E402


def arguments():
    parser = argparse.ArgumentParser(prog="cycles_peer.py")
    parser.add_argument("--body", required=True, help="open_body_v2.npz")
    parser.add_argument("--hdri", required=True, help="an equirectangular .exr")
    parser.add_argument("--out", required=True, help="folder for the rendered PNGs")
    parser.add_argument("--frames", type=int, default=3)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--seed", type=int, default=0)
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    return parser.parse_args(argv)


def add_body(npz_path):
    body = np.load(npz_path)
    # The body is y-up; Blender is z-up.
    vertices = body["v_template"][:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
    mesh = bpy.data.meshes.new("body")
    mesh.from_pydata(vertices.tolist(), [], body["f"].tolist())
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    material = bpy.data.materials.new("skin")
    material.use_nodes = True
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.80, 0.57, 0.45, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.6
    mesh.materials.append(material)
    obj = bpy.data.objects.new("body", mesh)
    bpy.context.scene.collection.objects.link(obj)
    return vertices


def set_world(hdri_path):
    world = bpy.data.worlds.new("hdri")
    world.use_nodes = True
    nodes = world.node_tree.nodes
    environment = nodes.new("ShaderNodeTexEnvironment")
    environment.image = bpy.data.images.load(hdri_path)
    world.node_tree.links.new(environment.outputs["Color"], nodes["Background"].inputs["Color"])
    bpy.context.scene.world = world


def set_renderer(scene, args):
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.seed = args.seed
    scene.render.resolution_x = scene.render.resolution_y = args.size
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"


def place_camera(camera, drawn, centre):
    """The drawn camera in Blender's z-up frame, looking at the centre plus the offset (no roll)."""
    x, y, z = drawn.direction()
    target = [c + o for c, o in zip(centre, drawn.look_at_offset)]
    camera.data.angle = drawn.fov
    # The peers' y-up (x, y, z) is Blender's (x, -z, y).
    camera.location = (target[0] + drawn.distance * x, target[1] - drawn.distance * z, target[2] + drawn.distance * y)
    # The camera looks down its -z: pitch about x, then yaw about z.
    camera.rotation_euler = (math.pi / 2 - drawn.elevation, 0.0, drawn.azimuth)


def main():
    args = arguments()
    scene = bpy.context.scene
    for obj in list(scene.objects):
        bpy.data.objects.remove(obj)
    vertices = add_body(args.body)
    set_world(args.hdri)
    set_renderer(scene, args)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    camera.data.clip_start = 0.01
    scene.collection.objects.link(camera)
    scene.camera = camera
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    radius = float(vertices[:, 2].max() - vertices[:, 2].min()) / 2
    rng = random.Random(args.seed)
    seconds, cpu_seconds = [], []
    for frame in range(args.frames):
        place_camera(camera, draw_camera(rng, radius), centre)
        start, cpu_start = time.perf_counter(), time.process_time()
        bpy.ops.render.render()
        seconds.append(time.perf_counter() - start)
        cpu_seconds.append(time.process_time() - cpu_start)
        bpy.data.images["Render Result"].save_render(f"{args.out}/cycles_{frame:02d}.png")
    print("CYCLES_RESULT " + json.dumps({"frames": args.frames, "samples": args.samples, "seconds": seconds, "cpu_seconds": cpu_seconds}), flush=True)


main()
