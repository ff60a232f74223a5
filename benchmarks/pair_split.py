"""Image errors of a saved ``eval_real_depth.py`` run split by half-vector: mirror pairs and the rest.

Reads ``OUT/SCENE-METHOD.npz`` (the images of every pair and whether it is lit) and prints, per
method, the median relative L1 and mean brightness ratio display / target of the lit pairs whose
half-vector ``|l + v| / 2`` is below ``--mirror`` Ω_M (the mirror pairs) and of the others, for
the geometric display and, where the run has them, the wave display.

    PYTHONPATH=src python benchmarks/pair_split.py out/real-depth --scene step-edge-logos \\
        --methods refined refined:tear=1
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from passive3d.scene import gallery


def split(path: Path, omega: float, mirror: float) -> dict:
    """``{estimator: {"mirror" | "off-mirror": (pairs, median rel. L1, median ratio)}}`` of one saved unit."""
    z = np.load(path)
    facts = json.loads(str(z["facts"]))
    out: dict = {}
    for est in ("geometric", "wave"):
        groups: dict = {"mirror": [], "off-mirror": []}
        for i, f in enumerate(facts):
            key = f"{est}_{i}"
            if not f["lit"] or key not in z.files:
                continue
            t, d = z[f"target_{i}"], z[key]
            h = float(np.hypot(*(np.asarray(f["light"]) + np.asarray(f["view"])))) / 2 / omega
            groups["mirror" if h < mirror else "off-mirror"].append(
                (float(np.abs(d - t).sum() / np.abs(t).sum()), float(d.mean() / t.mean())))
        if any(groups.values()):
            out[est] = {g: (len(v), *(np.median(np.array(v), axis=0).tolist() if v else (np.nan, np.nan)))
                        for g, v in groups.items()}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="the --out folder of an eval_real_depth.py run")
    ap.add_argument("--scene", default="step-edge-logos")
    ap.add_argument("--methods", nargs="+", default=["refined"])
    ap.add_argument("--mirror", type=float, default=0.01, help="half-vector bound of a mirror pair, fraction of Omega_M")
    args = ap.parse_args()
    _, geo = gallery.load(args.scene)
    for m in args.methods:
        for est, groups in split(Path(args.out) / f"{args.scene}-{m}.npz", geo.angular_range, args.mirror).items():
            print(f"{m:32s} {est:9s} " + "; ".join(f"{g}: {n} pairs, rel. L1 {l1:.3f}, ratio {r:.3f}"
                                                   for g, (n, l1, r) in groups.items()))


if __name__ == "__main__":
    main()
