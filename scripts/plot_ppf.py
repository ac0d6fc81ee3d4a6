#!/usr/bin/python3
"""Plots recognition rate against matching time from `recog-bench ppf --sweep --json` output.

usage: scripts/plot_ppf.py RESULT.json OUT.png

One line per pipeline and ddist (the model sampling distance, a fraction of the diameter), one
point per scene setting (ours: srp, every srp-th scene point a reference point; OpenCV: its
relative scene sample step). Reads only the "sweep" array, so any sweep run can be plotted.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")  # no display on the build machines
import matplotlib.pyplot as plt  # noqa: E402

SCENE_KEYS = ("srp", "relative_scene_sample_step")


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    with open(argv[1]) as f:
        points = json.load(f).get("sweep", [])
    if not points:
        sys.exit(f"{argv[1]}: no sweep (run recog-bench ppf --sweep --json FILE)")
    lines = {}
    for p in points:
        lines.setdefault((p["pipeline"], p["ddist"]), []).append(p)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for (pipeline, ddist), pts in sorted(lines.items()):
        pts.sort(key=lambda p: p["ms_per_object_scene"])
        key = next(k for k in SCENE_KEYS if k in pts[0])
        style = "-" if pipeline == "ours" else "--"
        ax.plot([p["ms_per_object_scene"] for p in pts], [100 * p["recognition_rate"] for p in pts],
                style, marker="o", label=f"{pipeline}, ddist {ddist:g}")
        for p in pts:
            ax.annotate(f"{key.split('_')[0]} {p[key]:g}",
                        (p["ms_per_object_scene"], 100 * p["recognition_rate"]),
                        textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("ms per object and scene (one thread, log scale)")
    ax.set_ylabel("recognition rate (%)")
    ax.set_title("recog-bench ppf --sweep: recall against time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=110)


if __name__ == "__main__":
    main(sys.argv)
