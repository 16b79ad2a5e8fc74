#!/usr/bin/env python3
"""pdhuman against its peers, side by side in one run on one machine (issue 18, item 2).

What runs, in turns within each round (pdhuman default, peer, pdhuman without AA, peer, ...) so
that load from other processes falls on all alike; the table gives the median over rounds:
  pdhuman default   `pdhuman generate` of manifests/pdhuman.toml, --split train --count N, every
                    output (RGB, IUV, depth, distortion, records, protocols, HumanData).
  pdhuman no AA     the same with a copy of the recipe whose [image] antialiasing = "none".
  pyrender peer     scripts/peers/pyrender_peer.py under OSMesa (llvmpipe): per sample the same four
                    image files (8-bit RGB PNG, 16-bit IUV PNG, float32 depth and distortion EXRs)
                    of the open body's rest mesh under a random dolly-zoom camera, flat (baked)
                    lighting, no antialiasing, approximate IUV from vertex colours, no records.
  Blender Cycles    scripts/peers/cycles_peer.py, K frames of the rest mesh under a CC0 HDRI at
                    16 spp, CPU, 512x512 RGB only; seconds per frame around bpy.ops.render.render
                    alone (Blender's start and the PNG write excluded); median over frames.
Three figures per run: "end to end" = N / the process's wall time, startup included (pdhuman:
body load, device, shaders, the finish step; the peer: Python imports, OSMesa context); "loop
only" = pdhuman's own final progress rate, and the peer's timed render-and-write loop; "CPU
s/sample" = the process's user + system CPU seconds over N (Cycles: CPU seconds of the render
call), which holds still when other load takes cores away and wall-time rates do not. Verdicts
use end to end; the loop-only and CPU-time ratios are printed beside them, and below them the
paired ratios: per round, each pdhuman run over the peer run right after it, which a drift of the
machine's speed during the run moves less than it moves two medians taken apart.
Targets: pdhuman default >= 3x the peer, no AA >= 4x, Blender's s/frame >= 700x pdhuman's s/sample.

Installs what the peers need first, idempotently, and says what: Debian packages libosmesa6,
blender and python3-numpy (Blender's Python reads the body's .npz) with apt-get, and pinned Python
packages (pyrender and its dependencies, OpenEXR, OpenCV) into WORK/venv. The first install takes
about 2.5 minutes (apt 1.5, pip 1) and 1.2 GB (658 MB Debian packages, 513 MB venv); later runs
check it in about a second. Each run's outputs stay in WORK (about 0.7 MB a pdhuman sample, 0.4 MB
a peer sample, each run replacing the last: about 550 MB at N=300).

Time on a quiet 2-core machine, default options (from the rates in docs/PERFORMANCE.md): per
round about 25 s (pdhuman default) + 12 s (no AA) + 2 x 20 s (peer), plus the read-back checks;
Blender about 5 s to start and 10-15 s a frame.

    python3 scripts/bench_peers.py                       # N=300, 1 round, 3 Blender frames
    python3 scripts/bench_peers.py --count 100 --rounds 3 --blender-frames 2 --json peers.json
"""

import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PEERS = REPO / "scripts" / "peers"
DEBIAN_FOR_PYRENDER = ["libosmesa6"]
DEBIAN_FOR_CYCLES = ["blender", "python3-numpy"]
# Versions that work together. pyrender 0.1.45 pins PyOpenGL 3.1.0, whose OpenGL.osmesa lacks the
# OSMesaCreateContextAttribs that pyrender's OSMesa platform imports, so pyrender is installed
# without its pins and its dependencies are named here; pyglet stays on 1.5, the series pyrender
# was written for (it imports its pyglet viewer even off screen).
PYRENDER = "pyrender==0.1.45"
PYTHON_PACKAGES = [
    "numpy==2.4.6",
    "PyOpenGL==3.1.10",
    "pyglet==1.5.31",
    "trimesh==5.2.5",
    "networkx==3.6.1",
    "scipy==1.17.1",
    "pillow==13.0.0",
    "imageio==2.38.2",
    "freetype-py==2.5.1",
    "six==1.17.0",
    "OpenEXR==3.5.3",
    "opencv-python-headless==5.1.0.95",
]
HDRI_FOLDERS = [Path("/usr/share/blender/datafiles/studiolights/world")]
HDRI_NAME = "courtyard.exr"
# pdhuman's default recipe covers 8.2 % of the frame on average (its first 300 training samples), the peer about 14 %.
MIN_MEAN_COVERAGE = 0.05
TARGETS = {"default_over_peer": 3.0, "none_over_peer": 4.0, "cycles_over_default": 700.0}


class BenchError(Exception):
    """A step of the benchmark failed; the message names the step and what was found."""


def parse_arguments(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pdhuman", default=str(REPO / "target" / "release" / "pdhuman"), help="the pdhuman binary (default: target/release/pdhuman)")
    parser.add_argument("--recipe", default=str(REPO / "manifests" / "pdhuman.toml"), help="pdhuman's recipe (default: manifests/pdhuman.toml)")
    parser.add_argument("--count", type=int, default=300, help="samples per pdhuman and peer run (default 300)")
    parser.add_argument("--rounds", type=int, default=1, help="alternated rounds; the table gives medians (default 1)")
    parser.add_argument("--blender-frames", type=int, default=3, help="Cycles frames (default 3)")
    parser.add_argument("--blender-samples", type=int, default=16, help="Cycles samples per pixel (default 16)")
    parser.add_argument("--skip-blender", action="store_true", help="no Cycles run, and no blender install")
    parser.add_argument("--skip-install", action="store_true", help="use what is installed, install nothing")
    parser.add_argument("--work", default="/tmp/pdhuman-peers", help="venv and outputs (default /tmp/pdhuman-peers)")
    parser.add_argument("--json", metavar="FILE", help="also write every figure as JSON")
    args = parser.parse_args(argv)
    if args.count < 1 or args.rounds < 1 or args.blender_frames < 1:
        parser.error("--count, --rounds and --blender-frames must be at least 1")
    return args


def derive_no_aa_recipe(text):
    """The recipe's text with its one `antialiasing = ...` line set to "none"."""
    pattern = re.compile(r'^antialiasing\s*=\s*"[^"]*"', re.MULTILINE)
    found = pattern.findall(text)
    if len(found) != 1:
        raise BenchError(f'the recipe should set antialiasing exactly once in [image], found {len(found)} lines: {found}')
    return pattern.sub('antialiasing = "none"', text)


def ratio_rows(rates, cycles_s_per_frame=None):
    """(name, measured ratio, target, met) per target from median samples/s; Cycles if it ran."""
    rows = [
        ("pdhuman default / pyrender peer", rates["pdhuman_default"] / rates["peer"], TARGETS["default_over_peer"]),
        ("pdhuman no AA / pyrender peer", rates["pdhuman_none"] / rates["peer"], TARGETS["none_over_peer"]),
    ]
    if cycles_s_per_frame is not None:
        # Seconds per Cycles frame over seconds per pdhuman sample.
        rows.append(("Cycles s/frame / pdhuman default s/sample", cycles_s_per_frame * rates["pdhuman_default"], TARGETS["cycles_over_default"]))
    return [(name, ratio, target, ratio >= target) for name, ratio, target in rows]


def paired_ratios(runs):
    """Per round, each pdhuman run's end-to-end rate over that of the peer run right after it.
    The runs go in turns (default, peer, no AA, peer), so a drift of the machine's speed falls on
    both sides of a pair alike, where it can move the medians of two columns apart."""
    peers = runs["peer"]
    def ratios(variant, after):
        return [run["end_to_end"] / peer["end_to_end"] for run, peer in zip(runs[variant], after)]
    return {"pdhuman_default": ratios("pdhuman_default", peers[0::2]), "pdhuman_none": ratios("pdhuman_none", peers[1::2])}


def format_pairs(pairs):
    """One line per variant: its paired ratios, round by round, and their median."""
    labels = {"pdhuman_default": "pdhuman default / the peer after it", "pdhuman_none": "pdhuman no AA / the peer after it"}
    return "\n".join(
        f"{labels[variant]:<44}{statistics.median(ratios):>10.1f}x  (rounds: {', '.join(f'{r:.2f}' for r in ratios)})"
        for variant, ratios in pairs.items()
    )


def format_table(figures):
    """The rates, then the ratios: verdicts on end to end; loop only and CPU time beside them."""
    end, loop, cpu = figures["end_to_end"], figures["loop"], figures["cpu_s_per_sample"]
    cycles, cycles_cpu = figures.get("cycles_s_per_frame"), figures.get("cycles_cpu_s_per_frame")
    lines = [f"{'samples/s':<34}{'end to end':>12}{'loop only':>12}{'CPU s/sample':>14}"]
    for key, label in (("pdhuman_default", "pdhuman default recipe"), ("pdhuman_none", "pdhuman no AA"), ("peer", "pyrender peer (OSMesa)")):
        lines.append(f"{label:<34}{end[key]:>12.2f}{loop[key]:>12.2f}{cpu[key]:>14.3f}")
    if cycles is not None:
        lines.append(f"{'Blender Cycles, s/frame':<34}{'':>12}{cycles:>12.2f}{cycles_cpu:>14.3f}")
    # Samples per CPU-second compare work done, whatever share of the cores each run was given.
    per_cpu_second = {key: 1.0 / seconds for key, seconds in cpu.items()}
    lines += ["", f"{'ratio':<44}{'end to end':>11}{'loop only':>11}{'CPU time':>10}{'target':>8}  verdict (end to end)"]
    columns = zip(ratio_rows(end, cycles), ratio_rows(loop, cycles), ratio_rows(per_cpu_second, cycles_cpu))
    for (name, ratio, target, met), (_, loop_ratio, _, _), (_, cpu_ratio, _, _) in columns:
        lines.append(f"{name:<44}{ratio:>10.1f}x{loop_ratio:>10.1f}x{cpu_ratio:>9.1f}x{target:>7.0f}x  {'met' if met else 'missed'}")
    return "\n".join(lines)


def say(message):
    print(f"[bench_peers] {message}", flush=True)


def run(command, env=None, capture=True):
    """The finished process (stdout and stderr as text when captured); a failure is a BenchError."""
    result = subprocess.run(command, env=env, capture_output=capture, text=True)
    if result.returncode != 0:
        tail = ((result.stdout or "")[-1500:] + (result.stderr or "")[-1500:]) if capture else ""
        raise BenchError(f"{' '.join(map(str, command))} exited with {result.returncode}\n{tail}")
    return result


def progress_rate(stderr):
    """pdhuman's own samples/s from its last progress line ("train: 100/100 samples, 12.9/s, ...")."""
    rates = re.findall(r"(\d+)/(\d+) samples, ([0-9.]+)/s", stderr)
    if not rates or rates[-1][0] != rates[-1][1]:
        raise BenchError(f"pdhuman generate printed no final progress line; its stderr ends: {stderr[-500:]!r}")
    return float(rates[-1][2])


def missing_debian(packages):
    missing = []
    for package in packages:
        status = subprocess.run(["dpkg-query", "-W", "-f=${Status}", package], capture_output=True, text=True)
        if status.stdout.strip() != "install ok installed":
            missing.append(package)
    return missing


def install_debian(packages):
    missing = missing_debian(packages)
    if not missing:
        say(f"Debian packages present: {' '.join(packages)}")
        return
    say(f"installing Debian packages: {' '.join(missing)} (apt-get update, then apt-get install -y)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    run(["apt-get", "update", "-qq"], env=env)
    run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", *missing], env=env)


def install_venv(venv):
    """WORK/venv with the pinned packages; a marker naming them makes the second run a no-op."""
    wanted = "\n".join([PYRENDER, *PYTHON_PACKAGES])
    marker = venv / "bench-peers-packages.txt"
    if marker.is_file() and marker.read_text() == wanted:
        say(f"venv present: {venv}")
        return
    say(f"creating {venv} and installing {PYRENDER} (without its pins) and {' '.join(PYTHON_PACKAGES)}")
    run([sys.executable, "-m", "venv", str(venv)])
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    run([*pip, "--no-deps", PYRENDER])
    run([*pip, *PYTHON_PACKAGES])
    marker.write_text(wanted)


def body_file(pdhuman):
    """The open body the default recipe renders, built into pdhuman's cache if not there yet."""
    if os.environ.get("PDHUMAN_CACHE_DIR"):
        cache = Path(os.environ["PDHUMAN_CACHE_DIR"])
    else:
        cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "pdhuman"
    body = cache / "open_body_v2.npz"
    if not body.is_file():
        say(f"building the open body into {cache}")
        run([pdhuman, "body", "build-open"], capture=False)
    return body


def hdri_file():
    for folder in HDRI_FOLDERS:
        if (folder / HDRI_NAME).is_file():
            return folder / HDRI_NAME
    raise BenchError(f"no {HDRI_NAME} in {', '.join(map(str, HDRI_FOLDERS))}: install blender-data (blender depends on it)")


class Runners:
    """One timed run of each renderer; each returns samples/s and checks its output is not empty."""

    def __init__(self, args, work):
        self.args, self.work = args, work
        self.python = str(work / "venv" / "bin" / "python")
        self.render_env = dict(os.environ, XDG_RUNTIME_DIR=os.environ.get("XDG_RUNTIME_DIR", "/tmp"))
        self.peer_env = dict(self.render_env, PYOPENGL_PLATFORM="osmesa")
        self.body = body_file(args.pdhuman)
        recipe_text = Path(args.recipe).read_text()
        self.recipes = {"default": Path(args.recipe), "none": work / "pdhuman-none.toml"}
        self.recipes["none"].write_text(derive_no_aa_recipe(recipe_text))

    def coverage(self, depth_folder):
        """The body's share of each written depth image; an empty frame or a tiny mean is an error."""
        coverage = json.loads(run([self.python, str(PEERS / "depth_coverage.py"), str(depth_folder)], env=self.peer_env).stdout)
        if coverage["files"] != self.args.count or coverage["min"] == 0.0 or coverage["mean"] < MIN_MEAN_COVERAGE:
            raise BenchError(f"{depth_folder}: expected {self.args.count} depth images, none empty, the body covering at least {MIN_MEAN_COVERAGE:.0%} on average; found {coverage}")
        return coverage

    def pdhuman(self, variant):
        out = self.work / f"pdhuman-{variant}"
        shutil.rmtree(out, ignore_errors=True)
        command = [self.args.pdhuman, "generate", "--recipe", str(self.recipes[variant]), "--out", str(out), "--split", "train", "--count", str(self.args.count)]
        result, seconds, cpu_seconds = timed_run(command, self.render_env)
        return figures_of_run(self.args.count, seconds, cpu_seconds, progress_rate(result.stderr), self.coverage(out / "images" / "train" / "depth"))

    def peer(self):
        out = self.work / "pyrender-peer"
        shutil.rmtree(out, ignore_errors=True)
        command = [self.python, str(PEERS / "pyrender_peer.py"), "--body", str(self.body), "--out", str(out), "--count", str(self.args.count)]
        result, seconds, cpu_seconds = timed_run(command, self.peer_env)
        loop = json.loads(result.stdout.strip().splitlines()[-1])
        return figures_of_run(self.args.count, seconds, cpu_seconds, loop["samples_per_s"], self.coverage(out / "depth"))

    def cycles(self):
        out = self.work / "cycles"
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        command = ["blender", "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(PEERS / "cycles_peer.py"), "--"]
        command += ["--body", str(self.body), "--hdri", str(hdri_file()), "--out", str(out), "--frames", str(self.args.blender_frames), "--samples", str(self.args.blender_samples)]
        lines = [line for line in run(command, env=blender_env()).stdout.splitlines() if line.startswith("CYCLES_RESULT ")]
        if not lines:
            raise BenchError("blender printed no CYCLES_RESULT line")
        return json.loads(lines[-1].split(" ", 1)[1])


def blender_env():
    """Blender's folder first on PATH: its embedded Python takes its prefix (and so numpy) from the
    first python3 on PATH, which under pyenv or a venv is not the one Blender was built against."""
    blender = shutil.which("blender")
    if blender is None:
        raise BenchError("no blender on PATH: run without --skip-install, or pass --skip-blender")
    return dict(os.environ, PATH=os.path.dirname(os.path.realpath(blender)) + os.pathsep + os.environ.get("PATH", ""))


def timed_run(command, env):
    """The finished process, its wall seconds and the CPU seconds (user + system) it used."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    result = run(command, env=env)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return result, seconds, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def figures_of_run(count, seconds, cpu_seconds, loop_rate, mask_coverage):
    """One run's figures: end to end from wall and CPU time, loop only as the run reports it."""
    return {"end_to_end": count / seconds, "loop": loop_rate, "cpu_s_per_sample": cpu_seconds / count, "seconds": seconds, "mask_coverage": mask_coverage}


def load_average():
    return os.getloadavg() if hasattr(os, "getloadavg") else None


def measure(args):
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    if not args.skip_install:
        install_debian(DEBIAN_FOR_PYRENDER + ([] if args.skip_blender else DEBIAN_FOR_CYCLES))
        install_venv(work / "venv")
    runners = Runners(args, work)
    runs = {"pdhuman_default": [], "pdhuman_none": [], "peer": []}
    for round_index in range(args.rounds):
        for name, step in (("pdhuman_default", lambda: runners.pdhuman("default")), ("peer", runners.peer), ("pdhuman_none", lambda: runners.pdhuman("none")), ("peer", runners.peer)):
            result = step()
            runs[name].append(result)
            say(
                f"round {round_index + 1}/{args.rounds} {name}: {result['end_to_end']:.2f} samples/s end to end, {result['loop']:.2f} loop only,"
                f" {result['cpu_s_per_sample']:.3f} CPU s/sample"
                f" ({result['seconds']:.1f} s; body covers {result['mask_coverage']['mean']:.0%} of the frame on average), load {load_average()[0]:.1f}"
            )
    figures = {kind: {name: statistics.median(r[kind] for r in results) for name, results in runs.items()} for kind in ("end_to_end", "loop", "cpu_s_per_sample")}
    cycles = None
    if not args.skip_blender:
        cycles = runners.cycles()
        figures["cycles_s_per_frame"] = statistics.median(cycles["seconds"])
        figures["cycles_cpu_s_per_frame"] = statistics.median(cycles["cpu_seconds"])
        say(f"Cycles: {', '.join(f'{s:.1f}' for s in cycles['seconds'])} s per frame ({', '.join(f'{s:.1f}' for s in cycles['cpu_seconds'])} CPU s), load {load_average()[0]:.1f}")
    return figures, {"runs": runs, "cycles": cycles}


def main():
    args = parse_arguments()
    load_before = load_average()
    figures, details = measure(args)
    rows = ratio_rows(figures["end_to_end"], figures.get("cycles_s_per_frame"))
    pairs = paired_ratios(details["runs"])
    print()
    print(format_table(figures))
    print("\npaired, end to end (median of rounds)")
    print(format_pairs(pairs))
    load_after = load_average()
    print(f"\n{args.count} samples per run, {args.rounds} round(s), medians; load average before {load_before[0]:.2f}, after {load_after[0]:.2f} (1 min)")
    if args.json:
        report = {"count": args.count, "rounds": args.rounds, "figures": figures, "ratios": [{"name": n, "ratio": r, "target": t, "met": m} for n, r, t, m in rows], "paired_end_to_end": pairs, "load_average": {"before": load_before, "after": load_after}, **details}
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    try:
        main()
    except BenchError as error:
        sys.exit(f"bench_peers: {error}")
