#!/usr/bin/python3
"""Plots the projected-CAD-corner error per frame from `recog-bench track --json` output.

usage: scripts/plot_track.py RESULT.json OUT.png

One panel per sequence (the dataset first, then the rendered ones), one line per pipeline; frames a
pipeline did not track are gaps. Errors are clipped at 50 px so the accurate lines stay readable.
"""
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")  # no display on the build machines
import matplotlib.pyplot as plt  # noqa: E402

CLIP_PX = 50


def main(argv):
    if len(argv) != 3:
        sys.exit(__doc__)
    with open(argv[1]) as f:
        sequences = json.load(f).get("sequences", [])
    if not sequences:
        sys.exit(f"{argv[1]}: no sequences (run recog-bench track --json FILE)")
    rows = math.ceil(len(sequences) / 2)
    fig, axes = plt.subplots(rows, 2, figsize=(11, 2.6 * rows), squeeze=False)
    for ax, seq in zip(axes.flat, sequences):
        for name, figures in sorted(seq["pipelines"].items()):
            errors = [min(e, CLIP_PX) if e is not None else float("nan")
                      for e in figures["corner_error_px"]]
            ax.plot(range(1, len(errors) + 1), errors, label=name, linewidth=1)
        ax.set_title(seq["name"], fontsize=9)
        ax.set_yscale("symlog", linthresh=1)
        ax.set_ylim(0, CLIP_PX)
        ax.set_xlabel("frame", fontsize=8)
        ax.set_ylabel("corner error (px)", fontsize=8)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(sequences):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=90)


if __name__ == "__main__":
    main(sys.argv)
