#!/usr/bin/env python3
"""Fits PDHuman's camera densities to the Zolly paper's statistics table, reproducibly.

One base camera distribution serves both splits, as in the paper: train keeps tau < 5, test keeps
1.4 <= tau < 5, and protocol k of the test split keeps tau >= 1.4, 1.8, 2.2, 2.6, 3.0. So one set
of training-split records (tau < 5) holds every column: p_k is its subset with tau >= threshold.

The fit has three steps (docs/CAMERA_DISTRIBUTION.md explains the choices):

1. propose: one records-only dataset (`pdhuman generate --records-only`, about 300 samples/s)
   with `framing = "distance"`, the FoV uniform over [10, 140] and the distance uniform over
   [0.5, 4] m; the fill filter is the one the fit keeps (it cannot be reweighted: records do not
   carry the fill).
2. search: importance reweighting of those records. A candidate is a piecewise-linear FoV density
   and a piecewise-linear distance density on fixed knots; a record's weight p(fov) q(r) / p0 q0
   is bilinear in the knot weights, so each cell's weighted sums are one tensor contraction, and
   a Nelder-Mead search with random restarts minimises how far the cells fall outside their
   tolerances.
3. confirm: real draws of the fitted recipe, both splits, read from the jsonl records.

Usage (from the repository root, after `cargo build --release`):
    python3 scripts/fit_camera_distribution.py --work /tmp/pdhuman-fit
    python3 scripts/fit_camera_distribution.py --work /tmp/pdhuman-fit --confirm-only 4000
The first prints the proposal's fit and the confirmation table; the second only confirms
manifests/pdhuman.toml as it is. Needs numpy.
"""

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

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


def recipe_with(camera, train, test, name):
    """manifests/pdhuman.toml with the given [camera] keys replaced and the split counts set."""
    text = (ROOT / "manifests" / "pdhuman.toml").read_text()
    for key, value in camera.items():
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
        if n == 0:  # a key the manifest leaves at its default
            text, n = re.subn(r"(?m)^\[camera\]$", f"[camera]\n{key} = {value}", text)
        if n != 1:
            sys.exit(f"manifests/pdhuman.toml: expected one `{key} = ` line, found {n}")
    text = re.sub(r'(?m)^name = ".*"$', f'name = "{name}"', text)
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
    """Columns of one split's records: fov, f at 512 px, T_z, tau, camera distance."""
    rows = []
    with open(dataset / "samples" / f"{split}.jsonl") as lines:
        for line in lines:
            r = json.loads(line)
            c = r["camera"]
            tau = r["tau"] if r["tau"] is not None else r["tau_vertices"]
            rows.append((c["fov_deg"], c["focal_px"] * 512 / r["image_size"][0], r["T_z"], tau, c["distance_m"]))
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
    print(f"{'':18}" + "".join(f"{k:>16}" for k in PAPER))
    rows = (("mean f, px at 512", 0, 1, "{:.0f}"), ("mean FoV, deg", 1, 2, "{:.1f}"), ("mean T_z, m", 2, 3, "{:.2f}"))
    for name, i, j, fmt in rows:
        cells_text = [f"{fmt.format(cells[k][i])} ({fmt.format(PAPER[k][j])})" for k in PAPER]
        print(f"{name:18}" + "".join(f"{c:>16}" for c in cells_text))
    share_text = [""] * 2 + [f"{shares[k]:.1f} ({PAPER_SHARES[k]:.1f})" for k in PAPER_SHARES]
    print(f"{'share of test, %':18}" + "".join(f"{c:>16}" for c in share_text))
    print(f"{'samples':18}" + "".join(f"{samples[k]:>16.0f}" for k in PAPER))


FOV_KNOTS = np.arange(10.0, 141.0, 10.0)
DISTANCE_KNOTS = np.array([0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0])
PROPOSAL_CAMERA = {
    "fov_deg": "[10.0, 140.0]",
    "distance_m": f"[{DISTANCE_KNOTS[0]}, {DISTANCE_KNOTS[-1]}]",
    "fill": "[0.35, 1.5]",
    "framing": '"distance"',
}


def hats(values, knots):
    """Row i: the piecewise-linear basis functions on `knots` at values[i]."""
    return np.stack([np.interp(values, knots, np.eye(len(knots))[j]) for j in range(len(knots))], 1)


class Proposal:
    """Records drawn with FoV and distance uniform, and the sums reweighting needs of them.

    A candidate density is piecewise linear on the knots in both FoV and distance, so a record's
    weight p(fov) q(r) / p0 q0 is bilinear in the knot weights, and every cell's weighted sums
    are one contraction of a precomputed (fov knot, distance knot, sum) tensor."""

    def __init__(self, records, distances):
        fov_hats, distance_hats = hats(records[:, 0], FOV_KNOTS), hats(distances, DISTANCE_KNOTS)
        sums = []
        for tau_min, *_ in PAPER.values():
            kept = (records[:, 3] >= tau_min).astype(float)
            sums += [kept, kept * records[:, 1], kept * records[:, 0], kept * records[:, 2]]
        sums = np.stack(sums, 1)
        self.tensor = np.einsum("ij,ik,is->jks", fov_hats, distance_hats, sums)

    def cells(self, fov_weights, distance_weights):
        totals = np.einsum("j,k,jks->s", fov_weights, distance_weights, self.tensor)
        cells = {}
        for i, label in enumerate(PAPER):
            n, f, fov, t_z = totals[4 * i : 4 * i + 4]
            cells[label] = (f / n, fov / n, t_z / n, n)
        return cells, {k: 100.0 * cells[k][3] / cells["p1"][3] for k in PAPER_SHARES}


def nelder_mead(f, x, step, iterations):
    """The downhill simplex: enough for a smooth loss in ~25 dimensions without scipy."""
    simplex = [x] + [x + step * e for e in np.eye(len(x))]
    values = [f(v) for v in simplex]
    for _ in range(iterations):
        order = np.argsort(values)
        simplex, values = [simplex[i] for i in order], [values[i] for i in order]
        centre = np.mean(simplex[:-1], axis=0)
        reflected = centre + (centre - simplex[-1])
        value = f(reflected)
        if value < values[0]:
            expanded = centre + 2.0 * (centre - simplex[-1])
            expanded_value = f(expanded)
            simplex[-1], values[-1] = (expanded, expanded_value) if expanded_value < value else (reflected, value)
        elif value < values[-2]:
            simplex[-1], values[-1] = reflected, value
        else:
            contracted = centre + 0.5 * (simplex[-1] - centre)
            contracted_value = f(contracted)
            if contracted_value < values[-1]:
                simplex[-1], values[-1] = contracted, contracted_value
            else:
                simplex = [simplex[0] + 0.5 * (v - simplex[0]) for v in simplex]
                values = [f(v) for v in simplex]
    best = int(np.argmin(values))
    return simplex[best], values[best]


def search(proposal, restarts, seed):
    """Knot weights (log-parametrised) minimising how far the cells fall outside 0.9 of their
    tolerance (a square-root hinge, so that many cells are pulled inside rather than all cells
    spread evenly), plus a small curvature penalty that keeps the densities smooth."""
    split = len(FOV_KNOTS)

    def loss(p):
        cells, shares = proposal.cells(np.exp(p[:split]), np.exp(p[split:]))
        dev = np.array(list(deviations(cells, shares).values()))
        curvature = (np.diff(p[:split], 2) ** 2).sum() + (np.diff(p[split:], 2) ** 2).sum()
        return np.sqrt(np.maximum(dev - 0.9, 0.0)).sum() + 0.02 * curvature

    rng = np.random.default_rng(seed)
    best = None
    for _ in range(restarts):
        x, value = nelder_mead(loss, rng.normal(0.0, 1.0, split + len(DISTANCE_KNOTS)), 1.0, 6000)
        x, value = nelder_mead(loss, x, 0.2, 4000)
        if best is None or value < best[1]:
            best = (x, value)
    weights = np.exp(best[0])
    fov_weights, distance_weights = weights[:split], weights[split:]
    return np.round(fov_weights / fov_weights.max(), 3), np.round(distance_weights / distance_weights.max(), 3)


def points(knots, weights):
    return "[" + ", ".join(f"[{x:g}, {w:g}]" for x, w in zip(knots, weights)) + "]"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pdhuman", default=str(ROOT / "target" / "release" / "pdhuman"))
    parser.add_argument("--work", type=Path, required=True, help="folder for the generated datasets")
    parser.add_argument("--proposal", type=int, default=30000, help="proposal records")
    parser.add_argument("--restarts", type=int, default=3, help="random restarts of the search")
    parser.add_argument("--seed", type=int, default=0, help="seed of the search's starting points")
    parser.add_argument("--confirm", type=int, default=4000, help="records per split to confirm with")
    parser.add_argument("--confirm-only", type=int, metavar="N", help="only confirm manifests/pdhuman.toml")
    args = parser.parse_args()

    if args.confirm_only is None:
        out = args.work / f"proposal-{args.proposal}"
        generate(args.pdhuman, recipe_with(PROPOSAL_CAMERA, args.proposal, 1, "proposal"), out)
        records = load(out, "train")
        proposal = Proposal(records, records[:, 4])
        fov_weights, distance_weights = search(proposal, args.restarts, args.seed)
        cells, shares = proposal.cells(fov_weights, distance_weights)
        print(f"reweighted proposal ({len(records)} records, FoV and distance uniform):")
        print_table(cells, shares, {k: cells[k][3] / cells["train"][3] * len(records) for k in PAPER})
        camera = dict(PROPOSAL_CAMERA)
        camera["fov_deg"] = f'{{ density = "piecewise_linear", points = {points(FOV_KNOTS, fov_weights)} }}'
        camera["distance_m"] = f'{{ density = "piecewise_linear", points = {points(DISTANCE_KNOTS, distance_weights)} }}'
        print("fitted [camera] lines for manifests/pdhuman.toml:")
        for key, value in camera.items():
            print(f"{key} = {value}")
        text = recipe_with(camera, args.confirm, args.confirm, "fitted")
        out = args.work / f"confirm-fitted-{args.confirm}"
    else:
        text = recipe_with({}, args.confirm_only, args.confirm_only, "confirm")
        out = args.work / f"confirm-manifest-{args.confirm_only}"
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
