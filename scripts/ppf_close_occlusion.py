#!/usr/bin/env python3
"""What the close-occlusion weight (PpfMatchOptions::close_occlusion_penalty) would decide, from a
`recog-bench ppf --pipeline ours-without-close-occlusion --json` run (margins without the term,
each hypothesis with its close occlusion): the range of close occlusion over the present true
detections (on an instance) and the spurious ones, then per weight k how many true detections
would fall below the threshold (margin - k * close occlusion < 0) and how many spurious ones stay.
The term only subtracts, so every hypothesis it could leave present is present in such a run.

usage: scripts/ppf_close_occlusion.py RUN.json
"""
import json
import sys

PIPELINE = "ours-without-close-occlusion"


def main(path):
    with open(path) as f:
        run = json.load(f)
    hyps = [h for c in run["cases"] if c["pipeline"] == PIPELINE
            for h in c["hypotheses"] if h["present"] and h["close_occlusion"] is not None]
    true = [h for h in hyps if h["on_instance"]]
    spurious = [h for h in hyps if not h["on_instance"]]
    for name, group in (("true", true), ("spurious", spurious)):
        values = sorted(h["close_occlusion"] for h in group)
        if values:
            print(f"{name:8s} {len(values):4d}: close occlusion {values[0]:.3f} to {values[-1]:.3f}"
                  f", 95 % <= {values[int(0.95 * (len(values) - 1))]:.3f}")
    for k in (0.5, 1, 1.5, 2, 3):
        lost = sum(h["margin"] - k * h["close_occlusion"] < 0 for h in true)
        kept = sum(h["margin"] - k * h["close_occlusion"] >= 0 for h in spurious)
        print(f"weight {k:3}: true lost {lost} of {len(true)}, spurious kept {kept} of "
              f"{len(spurious)}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
