#!/usr/bin/env python3
"""Samples per second of pdhuman_reader.PDHumanDataset against a bare decode loop, in one process.

The bare loop decodes the same five files per sample with the fastest decoders found, without checks,
conversions or annotations: the floor the reader is measured against. Variants run in turns within
each round (A, B, C, A, B, C, ...) so that load from other processes falls on all of them alike; the
table gives the median over rounds of the wall time and of the CPU time (user plus system, less
swayed by other processes' load than wall time) per sample, with the page faults per sample (fresh
memory the process took from the kernel, which it faults in page by page).
`--steps` also times each step of the reader beside its bare counterpart, `--candidates` the
decoders the reader did not choose.

    python3 scripts/bench_python_reader.py DATASET [--split test] [--rounds 5] [--steps] [--candidates]
"""

import argparse
import json
import os
import resource
import statistics
import time

# OpenCV reads EXR only where built with OpenEXR and allowed before it is imported (a candidate).
os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
import cv2  # noqa: E402
import numpy as np  # noqa: E402
import OpenEXR  # noqa: E402

from pdhuman_reader import IMAGE_FIELDS, PDHumanDataset, decode_exr_channel, decode_iuv_png, decode_rgb  # noqa: E402
from pdhuman_reader.annotations import annotations  # noqa: E402
from pdhuman_reader.decode import part_and_uv, read_bytes  # noqa: E402


def bare_exr(path):
    with OpenEXR.File(path, separate_channels=True) as exr:
        return exr.channels()


def bare_sample(paths):
    cv2.imread(paths["rgb"], cv2.IMREAD_UNCHANGED)
    cv2.imread(paths["iuv"], cv2.IMREAD_UNCHANGED)
    bare_exr(paths["depth"])
    bare_exr(paths["distortion"])
    cv2.imread(paths["mask"], cv2.IMREAD_UNCHANGED)


def reader_steps(paths, records):
    """Each step of the reader's full sample beside the bare loop's for the same file, by name; each
    takes the sample's index. part_and_uv splits IUV arrays decoded beforehand (the first few)."""
    iuvs = [decode_iuv_png(read_bytes(p["iuv"])) for p in paths[:4]]
    return {
        "step: RGB, bare cv2.imread": lambda i: cv2.imread(paths[i]["rgb"], cv2.IMREAD_UNCHANGED),
        "step: RGB, decode_rgb": lambda i: decode_rgb(read_bytes(paths[i]["rgb"])),
        "step: IUV, bare cv2.imread": lambda i: cv2.imread(paths[i]["iuv"], cv2.IMREAD_UNCHANGED),
        "step: IUV, decode_iuv_png": lambda i: decode_iuv_png(read_bytes(paths[i]["iuv"])),
        "step: part_and_uv": lambda i: part_and_uv(iuvs[i % len(iuvs)]),
        "step: depth, bare OpenEXR": lambda i: bare_exr(paths[i]["depth"]),
        "step: depth, decode_exr_channel": lambda i: decode_exr_channel(read_bytes(paths[i]["depth"]), "Z"),
        "step: annotations": lambda i: annotations(records[i]),
    }


def opencv_has_openexr():
    lines = [line.strip() for line in cv2.getBuildInformation().splitlines() if line.strip().startswith("OpenEXR:")]
    return bool(lines) and not lines[0].endswith("NO")


def candidate_decoders():
    """Decoders not chosen, by name: each takes the sample's paths and decodes one file."""
    candidates = {}
    try:
        from PIL import Image

        candidates["RGB, Pillow"] = lambda paths: np.asarray(Image.open(paths["rgb"]))
    except ImportError:
        pass
    try:
        import png

        candidates["IUV, pypng"] = lambda paths: np.vstack(list(png.Reader(filename=paths["iuv"]).asDirect()[2]))
    except ImportError:
        pass
    if opencv_has_openexr():
        candidates["depth, OpenCV"] = lambda paths: cv2.imread(paths["depth"], cv2.IMREAD_UNCHANGED)
    return candidates


def time_per_sample(run, n):
    """(Wall seconds, CPU seconds, page faults) per sample."""
    before = resource.getrusage(resource.RUSAGE_SELF)
    start = time.perf_counter()
    for i in range(n):
        run(i)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return seconds / n, cpu / n, (after.ru_minflt - before.ru_minflt) / n


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset")
    parser.add_argument("--split", default="test")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", action="store_true", help="also time each step of the reader beside the bare loop's")
    parser.add_argument("--candidates", action="store_true", help="also time the decoders not chosen (pypng: a few samples only)")
    args = parser.parse_args()

    with open(os.path.join(args.dataset, "samples", f"{args.split}.jsonl")) as f:
        records = [json.loads(line) for line in f if line.strip()]
    paths = [{k: os.path.join(args.dataset, v["path"]) for k, v in r["files"].items()} for r in records]
    n = len(paths)
    readers = {
        "reader, full sample": PDHumanDataset(args.dataset, args.split),
        "reader, RGB + annotations": PDHumanDataset(args.dataset, args.split, fields=["rgb"]),
        "reader, annotations only": PDHumanDataset(args.dataset, args.split, fields=[]),
        **{f"reader, {f} + annotations": PDHumanDataset(args.dataset, args.split, fields=[f]) for f in IMAGE_FIELDS if f != "rgb"},
    }
    variants = {"bare loop (OpenCV PNGs, OpenEXR)": lambda i: bare_sample(paths[i])}
    variants.update({name: ds.__getitem__ for name, ds in readers.items()})
    if args.steps:
        variants.update(reader_steps(paths, records))
    if args.candidates:
        for name, decode in candidate_decoders().items():
            variants[f"candidate: {name}"] = lambda i, decode=decode: decode(paths[i])

    times = {name: [] for name in variants}
    cpus = {name: [] for name in variants}
    faults = {name: [] for name in variants}
    loads = [os.getloadavg()[0]]
    for _ in range(args.rounds):
        for name, run in variants.items():
            count = min(n, 3) if "pypng" in name else n
            run(0)
            seconds, cpu, page_faults = time_per_sample(run, count)
            times[name].append(seconds)
            cpus[name].append(cpu)
            faults[name].append(page_faults)
        loads.append(os.getloadavg()[0])

    bare = times["bare loop (OpenCV PNGs, OpenEXR)"]
    full = times["reader, full sample"]
    print(f"{n} samples of {args.dataset} ({args.split}), {records[0]['image_size'][0]}x{records[0]['image_size'][1]}, median of {args.rounds} rounds")
    print(f"1-minute load average during the run: {min(loads):.2f} to {max(loads):.2f}\n")
    print("| variant | ms per sample | samples/s | CPU ms per sample | page faults per sample |")
    print("|---|---:|---:|---:|---:|")
    for name, ts in times.items():
        t = statistics.median(ts)
        print(f"| {name} | {t * 1e3:.2f} | {1 / t:.0f} | {statistics.median(cpus[name]) * 1e3:.2f} | {statistics.median(faults[name]):.0f} |")
    ratio = statistics.median(f / b for f, b in zip(full, bare))
    bare_cpu, full_cpu = cpus["bare loop (OpenCV PNGs, OpenEXR)"], cpus["reader, full sample"]
    cpu_ratio = statistics.median(f / b for f, b in zip(full_cpu, bare_cpu))
    print(f"\nreader full sample / bare loop, median of the per-round ratios: {ratio:.3f} wall, {cpu_ratio:.3f} CPU")


if __name__ == "__main__":
    main()
