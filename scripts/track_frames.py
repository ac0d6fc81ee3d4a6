#!/usr/bin/env python3
"""Frames of `recog-bench track --json` files, ours: per sequence, how many are reported TRACKING,
how many of those lie within 2 px of the truth (mean CAD-corner error) and how many more than
5 px off; then the totals over the files' rendered sequences (the teabox left out).

usage: scripts/track_frames.py RUN.json [RUN.json ...]
"""
import json
import math
import sys


def main(paths):
    totals = [0, 0, 0]
    for path in paths:
        with open(path) as f:
            run = json.load(f)
        for seq in run["sequences"]:
            errors = [e for e in seq["pipelines"]["ours"]["corner_error_px"]
                      if e is not None and math.isfinite(e)]
            row = [len(errors), sum(e <= 2 for e in errors), sum(e > 5 for e in errors)]
            print(f"{path}: {seq['name']:26s} tracked {row[0]:3d}  within 2 px {row[1]:3d}  "
                  f"> 5 px off {row[2]:3d}  recovery {seq['recovery_frames']}  "
                  f"hidden frames tracking {seq['tracking_while_hidden']}")
            if seq["name"] != "teabox_blender":
                totals = [t + r for t, r in zip(totals, row)]
    print(f"rendered sequences: tracked {totals[0]}, within 2 px {totals[1]}, > 5 px off {totals[2]}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
