#!/usr/bin/python3
"""Plots recog-bench handeye's curves: error against pose noise and against the number of stations.

usage: /usr/bin/python3 scripts/plot_handeye.py RESULT.json OUT.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    with open(argv[1]) as f:
        result = json.load(f)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, x_key, x_label in (
        (axes[0], "noise_curve", "noise_rotation_deg",
         "target pose noise, deg per axis (and 5 mm per deg), 12 stations"),
        (axes[1], "station_curve", "stations", "stations (0.2 deg / 1 mm noise)"),
    ):
        points = result[key]
        xs = [p[x_key] for p in points]
        for name in sorted(points[0]["translation_error_mm"]):
            ys = [p["translation_error_mm"][name] for p in points]
            style = "-" if name.startswith("ours") else "--"
            ax.plot(xs, ys, style, marker="o", markersize=3, label=name)
        ax.set_xlabel(x_label)
        ax.set_ylabel("translation error, mm (mean of seeded rigs)")
        ax.grid(True, alpha=0.3)
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=110)


if __name__ == "__main__":
    main(sys.argv)
