#!/usr/bin/env python3
"""Fits PDHuman's camera densities to the Zolly paper's statistics table, reproducibly.

One base camera distribution serves both splits, as in the paper: train keeps tau < 5, test keeps
1.4 <= tau < 5, and protocol k of the test split keeps tau >= 1.4, 1.8, 2.2, 2.6, 3.0. So one set
of training-split records (tau < 5) holds every column: p_k is its subset with tau >= threshold.

The fit has three steps (docs/CAMERA_DISTRIBUTION.md explains the choices):

1. propose: one records-only dataset (`pdhuman generate --records-only`, recipe seed 0) with
   `framing = "distance"`, the FoV uniform over [10, 140], the distance uniform over [0.5, 4] m
   and the elevation uniform over [-40, 70] degrees; the fill filter is the one the fit keeps (it
   cannot be reweighted: records do not carry the fill).
2. search: importance reweighting of those records. A candidate is a piecewise-linear density on
   fixed knots for each of FoV, distance and elevation; a record's weight p(fov) q(r) e(el) /
   p0 q0 e0 is a product of three linear forms in the knot weights, and Adam (torch autograd)
   with random restarts minimises how far the cells fall outside their tolerances.
3. confirm: real draws of the fitted recipe (recipe seed 1, not the proposal's), both splits,
   read from the jsonl records.

Usage (from the repository root, after `cargo build --release`):
    python3 scripts/fit_camera_distribution.py --work /tmp/pdhuman-fit --restarts 2 --confirm 2000
    python3 scripts/fit_camera_distribution.py --work /tmp/pdhuman-fit --confirm-only 4000
The first prints the proposal's fit and the confirmation table; the second only confirms
manifests/pdhuman.toml as it is. Needs numpy and torch.
"""

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

torch.set_num_threads(1)  # the search's tensors are small; threads only contend

ROOT = Path(__file__).resolve().parent.parent

# The paper's table (Zolly Sup. Mat.): label -> (tau >=, mean f at 512 px, mean FoV, mean T_z).
PAPER = {
    "train": (1.0, 245.0, 98.6, 1.30),
    "p1": (1.4, 230.0, 102.0, 1.10),
    "p2": (1.8, 191.0, 110.0, 0.90),
    "p3": (2.2, 180.0, 112.0, 0.80),
    "p4": (2.6, 176.0, 112.0, 0.80),
    "p5": (3.0, 174.0, 113.7, 0.80),
}
# Share of the test split (p1) in p2..p5, percent.
PAPER_SHARES = {"p2": 44.5, "p3": 24.0, "p4": 15.2, "p5": 10.3}
MEAN_TOLERANCE = 0.05  # relative
SHARE_TOLERANCE = 2.0  # percentage points

FOV_RANGE = (10.0, 140.0)


def recipe_with(camera, train, test, name, seed):
    """manifests/pdhuman.toml with the given [camera] keys replaced, the split counts and the seed
    set."""
    text = (ROOT / "manifests" / "pdhuman.toml").read_text()
    for key, value in camera.items():
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
        if n == 0:  # a key the manifest leaves at its default
            text, n = re.subn(r"(?m)^\[camera\]$", f"[camera]\n{key} = {value}", text)
        if n != 1:
            sys.exit(f"manifests/pdhuman.toml: expected one `{key} = ` line, found {n}")
    text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text)
    text = re.sub(r"(?m)^seed = \d+$", f"seed = {seed}", text)
    text = re.sub(r"(?m)^count = 126198$", f"count = {train}", text)
    text = re.sub(r"(?m)^count = 27448$", f"count = {test}", text)
    return text


def generate(pdhuman, recipe_text, out):
    """Records-only generation into `out` (kept, so a rerun reuses it)."""
    if (out / "dataset.json").exists() and json.loads((out / "dataset.json").read_text())["complete"]:
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    recipe = out.parent / f"{out.name}.toml"
    recipe.write_text(recipe_text)
    subprocess.run(
        [pdhuman, "generate", "--recipe", recipe, "--records-only", "--out", out, "--quiet"],
        check=True,
    )


def load(dataset, split):
    """Columns of one split's records: fov, f at 512 px, T_z, tau, camera distance, elevation."""
    rows = []
    with open(dataset / "samples" / f"{split}.jsonl") as lines:
        for line in lines:
            r = json.loads(line)
            c = r["camera"]
            tau = r["tau"] if r["tau"] is not None else r["tau_vertices"]
            rows.append((c["fov_deg"], c["focal_px"] * 512 / r["image_size"][0], r["T_z"], tau, c["distance_m"], c["elevation_deg"]))
    return np.array(rows)


def columns(train, test):
    """The table's cells from real draws: {label: (mean f, mean FoV, mean T_z, records)} (train
    from `train`, p1..p5 from `test`) and p2..p5's shares of p1, percent."""
    out = {}
    for label, (tau_min, *_) in PAPER.items():
        rows = train if label == "train" else test
        kept = rows[rows[:, 3] >= tau_min]
        out[label] = (kept[:, 1].mean(), kept[:, 0].mean(), kept[:, 2].mean(), len(kept))
    shares = {k: 100.0 * out[k][3] / out["p1"][3] for k in PAPER_SHARES}
    return out, shares


def deviations(cells, shares):
    """Each cell's deviation in units of its tolerance (> 1 is outside)."""
    dev = {}
    for label, (_, f, fov, t_z) in PAPER.items():
        ours = cells[label]
        for name, mine, theirs in (("f", ours[0], f), ("fov", ours[1], fov), ("T_z", ours[2], t_z)):
            dev[(label, name)] = abs(mine / theirs - 1.0) / MEAN_TOLERANCE
    for label, theirs in PAPER_SHARES.items():
        dev[(label, "share")] = abs(shares[label] - theirs) / SHARE_TOLERANCE
    return dev


def print_table(cells, shares, samples):
    cells = {k: tuple(float(v) for v in c) for k, c in cells.items()}
    shares = {k: float(v) for k, v in shares.items()}
    print(f"{'':18}" + "".join(f"{k:>16}" for k in PAPER))
    rows = (("mean f, px at 512", 0, 1, "{:.0f}"), ("mean FoV, deg", 1, 2, "{:.1f}"), ("mean T_z, m", 2, 3, "{:.2f}"))
    for name, i, j, fmt in rows:
        cells_text = [f"{fmt.format(cells[k][i])} ({fmt.format(PAPER[k][j])})" for k in PAPER]
        print(f"{name:18}" + "".join(f"{c:>16}" for c in cells_text))
    share_text = [""] * 2 + [f"{shares[k]:.1f} ({PAPER_SHARES[k]:.1f})" for k in PAPER_SHARES]
    print(f"{'share of test, %':18}" + "".join(f"{c:>16}" for c in share_text))
    print(f"{'samples':18}" + "".join(f"{samples[k]:>16.0f}" for k in PAPER))


FOV_KNOTS = np.arange(10.0, 141.0, 10.0)
# Finer where the test protocols live (0.5 to 1.25 m), coarse in the far tail.
DISTANCE_KNOTS = np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 3.5, 4.0])
# The elevation is fitted too: how far the body reaches toward the camera (and so tau at a given
# T_z) depends on it (docs/CAMERA_DISTRIBUTION.md, "Why the shares and the T_z means conflict").
ELEVATION_KNOTS = np.arange(-40.0, 71.0, 10.0)
PROPOSAL_CAMERA = {
    "fov_deg": "[10.0, 140.0]",
    "distance_m": f"[{DISTANCE_KNOTS[0]}, {DISTANCE_KNOTS[-1]}]",
    "elevation_deg": f"[{ELEVATION_KNOTS[0]}, {ELEVATION_KNOTS[-1]}]",
    "fill": "[0.35, 1.5]",
    "framing": '"distance"',
}


def hats(values, knots):
    """Row i: the piecewise-linear basis functions on `knots` at values[i]."""
    return np.stack([np.interp(values, knots, np.eye(len(knots))[j]) for j in range(len(knots))], 1)


class Proposal:
    """Records drawn with FoV, distance and elevation uniform, and the sums reweighting needs.

    A candidate density is piecewise linear on the knots in each of the three, so a record's
    weight p(fov) q(r) e(elevation) / p0 q0 e0 is a product of three linear forms in the knot
    weights, and every cell is a ratio of weighted sums over the records."""

    def __init__(self, records):
        self.hats = [torch.tensor(hats(records[:, c], k)) for c, k in ((0, FOV_KNOTS), (4, DISTANCE_KNOTS), (5, ELEVATION_KNOTS))]
        sums = []
        for tau_min, *_ in PAPER.values():
            kept = (records[:, 3] >= tau_min).astype(float)
            sums += [kept, kept * records[:, 1], kept * records[:, 0], kept * records[:, 2]]
        self.sums = torch.tensor(np.stack(sums, 1))

    def cells(self, knot_weights):
        """The table's cells and p2..p5's shares (as `columns`) under the given knot weights."""
        weights = torch.ones(self.sums.shape[0], dtype=torch.float64)
        for hat, w in zip(self.hats, knot_weights):
            weights = weights * (hat @ w)
        totals = (weights @ self.sums).view(len(PAPER), 4)
        cells = {label: (*(totals[i, 1:] / totals[i, 0]), totals[i, 0]) for i, label in enumerate(PAPER)}
        shares = {k: 100.0 * cells[k][3] / cells["p1"][3] for k in PAPER_SHARES}
        return cells, shares, weights.sum() ** 2 / (weights**2).sum() / len(weights)


def search(proposal, restarts, seed):
    """Knot weights (log-parametrised) minimising a soft count of the cells outside 0.8 of their
    tolerance (a softplus hinge, so that many cells are pulled inside rather than all cells spread
    evenly), plus a curvature penalty that keeps the densities smooth and a penalty once the
    reweighted records' effective sample size falls under a tenth of the proposal: a density that
    leans on few records fits their noise, and the real draws then miss what the reweighting
    promised. Adam on autograd gradients, from `restarts` random starts; the best end point wins."""
    sizes = [len(FOV_KNOTS), len(DISTANCE_KNOTS), len(ELEVATION_KNOTS)]

    def loss(logs):
        cells, shares, ess_fraction = proposal.cells([torch.exp(x) for x in logs])
        dev = torch.stack(list(deviations(cells, shares).values()))
        hinge = torch.nn.functional.softplus(8.0 * (dev - 0.8)).sum() / 8.0 + 0.005 * (dev**2).sum()
        ess = 50.0 * torch.relu(0.1 - ess_fraction)
        return hinge + ess + 0.2 * sum((torch.diff(x, 2) ** 2).sum() for x in logs)

    generator = torch.Generator().manual_seed(seed)
    best = None
    for _ in range(restarts):
        logs = [(0.3 * torch.randn(n, generator=generator, dtype=torch.float64)).requires_grad_() for n in sizes]
        optimiser = torch.optim.Adam(logs, lr=0.05)
        for _ in range(1500):
            optimiser.zero_grad()
            value = loss(logs)
            value.backward()
            optimiser.step()
        if best is None or value.item() < best[0]:
            best = (value.item(), [x.detach() for x in logs])
    return [np.round(np.exp(x.numpy() - x.numpy().max()), 3) for x in best[1]]


def points(knots, weights):
    return "[" + ", ".join(f"[{x:g}, {w:g}]" for x, w in zip(knots, weights)) + "]"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pdhuman", default=str(ROOT / "target" / "release" / "pdhuman"))
    parser.add_argument("--work", type=Path, required=True, help="folder for the generated datasets")
    parser.add_argument("--proposal", type=int, default=40000, help="proposal records")
    parser.add_argument("--restarts", type=int, default=3, help="random restarts of the search")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search's starting points")
    parser.add_argument("--confirm", type=int, default=4000, help="records per split to confirm with")
    parser.add_argument("--confirm-seed", type=int, default=1, help="recipe seed of the confirmation (the proposal uses 0)")
    parser.add_argument("--confirm-only", type=int, metavar="N", help="only confirm manifests/pdhuman.toml")
    parser.add_argument("--fill", type=float, nargs=2, metavar=("LO", "HI"), default=(0.35, 1.5),
                        help="the fill filter, kept fixed: records cannot be reweighted through it")
    args = parser.parse_args()
    PROPOSAL_CAMERA["fill"] = f"[{args.fill[0]}, {args.fill[1]}]"

    if args.confirm_only is None:
        out = args.work / f"proposal-{args.proposal}-fill{args.fill[0]}-{args.fill[1]}"
        generate(args.pdhuman, recipe_with(PROPOSAL_CAMERA, args.proposal, 1, "proposal", 0), out)
        records = load(out, "train")
        proposal = Proposal(records)
        weights = search(proposal, args.restarts, args.seed)
        with torch.no_grad():
            cells, shares, ess_fraction = proposal.cells([torch.tensor(w) for w in weights])
        print(f"reweighted proposal ({len(records)} records, FoV, distance and elevation uniform;")
        print(f"effective sample size {ess_fraction:.1%} of them):")
        print_table(cells, shares, {k: cells[k][3] / cells["train"][3] * len(records) for k in PAPER})
        camera = dict(PROPOSAL_CAMERA)
        for key, knots, w in zip(("fov_deg", "distance_m", "elevation_deg"), (FOV_KNOTS, DISTANCE_KNOTS, ELEVATION_KNOTS), weights):
            camera[key] = f'{{ density = "piecewise_linear", points = {points(knots, w)} }}'
        print("fitted [camera] lines for manifests/pdhuman.toml:")
        for key, value in camera.items():
            print(f"{key} = {value}")
        text = recipe_with(camera, args.confirm, args.confirm, "fitted", args.confirm_seed)
        out = args.work / f"confirm-fitted-{args.confirm}-seed{args.confirm_seed}-fill{args.fill[0]}-{args.fill[1]}"
    else:
        text = recipe_with({}, args.confirm_only, args.confirm_only, "confirm", args.confirm_seed)
        out = args.work / f"confirm-manifest-{args.confirm_only}-seed{args.confirm_seed}"
    generate(args.pdhuman, text, out)
    train, test = load(out, "train"), load(out, "test")
    cells, shares = columns(train, test)
    print(f"real draws ({len(train)} train, {len(test)} test records):")
    print_table(cells, shares, {k: cells[k][3] for k in PAPER})
    dev = deviations(cells, shares)
    outside = [f"{label} {name}" for (label, name), d in dev.items() if d > 1.0]
    print("every cell within tolerance" if not outside else f"outside tolerance: {', '.join(outside)}")
    return 1 if outside else 0


if __name__ == "__main__":
    sys.exit(main())
