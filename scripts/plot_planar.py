#!/usr/bin/python3
"""Plots recognition rate per condition family from `recog-bench planar --json` output.

usage: scripts/plot_planar.py RESULT.json OUT.png

One panel per family (scale, rotation, tilt, illumination, occlusion), one line per pipeline
(ours, paper and the two SIFT peers; ablation pipelines are left out). Reads only
the contract keys ("conditions" -> name -> pipeline -> rate), so any run of the tool can be plotted.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")  # no display on the build machines
import matplotlib.pyplot as plt  # noqa: E402

# (condition prefix, axis label, how a value is shown on the axis)
FAMILIES = [
    ("scale_", "scale factor", float),
    ("rotation_", "in-plane rotation (deg)", float),
    ("tilt_", "out-of-plane tilt (deg)", float),
    ("illumination_", "illumination gain", float),
    ("occlusion_", "object area occluded (%)", float),
]
# Ours is drawn last and the peer dashed, so coinciding lines stay visible.
STYLE = {
    "ours": ("tab:blue", "o", "-"),
    "paper": ("tab:orange", "s", "-"),
    "sift": ("tab:green", "^", "--"),
    "sift_per_model": ("tab:gray", "v", ":"),
}
DRAW_ORDER = ["sift_per_model", "sift", "paper", "ours"]


def family_points(conditions, prefix, parse):
    """[(value, {pipeline: rate})] for conditions named prefix<value>, sorted by value."""
    points = []
    for name, rates in conditions.items():
        if name.startswith(prefix):
            try:
                points.append((parse(name[len(prefix):]), rates))
            except ValueError:
                continue
    return sorted(points, key=lambda p: p[0])


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    with open(argv[1]) as f:
        result = json.load(f)
    conditions = result["conditions"]
    pipelines = [p for p in result["pipelines"] if p in STYLE]
    panels = [(f, family_points(conditions, f[0], f[2])) for f in FAMILIES]
    panels = [(f, pts) for f, pts in panels if pts]
    if not panels:
        sys.exit("no scale/rotation/tilt/illumination/occlusion conditions in " + argv[1])

    cols = 3 if len(panels) > 4 else min(2, len(panels))
    rows = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 3.8 * rows), squeeze=False)
    flat = [ax for row in axes for ax in row]
    for ax in flat[len(panels):]:
        ax.set_visible(False)
    for ax, ((prefix, label, _), points) in zip(flat, panels):
        xs = [p[0] for p in points]
        ordered = sorted(pipelines, key=lambda p: DRAW_ORDER.index(p) if p in DRAW_ORDER else -1)
        for pipeline in ordered:
            color, marker, line = STYLE.get(pipeline, (None, "x", ":"))
            ys = [100 * p[1][pipeline] if p[1].get(pipeline) is not None else float("nan")
                  for p in points]
            ax.plot(xs, ys, marker=marker, color=color, linestyle=line, label=pipeline)
        if prefix == "scale_":
            ax.set_xscale("log")
            ax.set_xticks(xs)
            ax.set_xticklabels([f"{x:g}" for x in xs])
            ax.minorticks_off()
        ax.set_xlabel(label)
        ax.set_ylabel("recognition rate (%)")
        ax.set_ylim(-5, 105)
        ax.grid(True, alpha=0.3)
    flat[0].legend(loc="lower left")
    fig.suptitle("Planar recognition, synthetic scenes (20-object catalogue, 5 px)")
    fig.tight_layout()
    fig.savefig(argv[2], dpi=110)


if __name__ == "__main__":
    main(sys.argv)
