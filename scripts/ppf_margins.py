#!/usr/bin/env python3
"""How near `recog-bench ppf --json` runs came to wrong decisions, from the margin of every
hypothesis ours returned (ShapeDetection::margin: >= 0 passes the presence test; ours returns the
present ones, or else the best-scoring rejected one, which need not be the one nearest to
passing): per set, the spurious ones (not on an instance of the object: a false positive or an
extra instance when present) and the true ones (on an instance: a miss when not present).

usage: scripts/ppf_margins.py RUN.json [RUN.json ...]
"""
import json
import sys


def summary(cases):
    hyps = [h for c in cases for h in c["hypotheses"] if h["margin"] is not None]
    spurious = sorted(h["margin"] for h in hyps if not h["on_instance"])
    true = sorted(h["margin"] for h in hyps if h["on_instance"])
    out = (f"spurious {len(spurious):3d} (present {sum(m >= 0 for m in spurious)}"
           f", within 0.05 below {sum(-0.05 <= m < 0 for m in spurious)}"
           f", highest {spurious[-1]:+.3f})" if spurious else "spurious   0")
    if true:
        out += (f" | true {len(true):3d} (absent {sum(m < 0 for m in true)}"
                f", within 0.05 above {sum(0 <= m < 0.05 for m in true)}"
                f", lowest present {min((m for m in true if m >= 0), default=float('nan')):+.3f})")
    return out


def main(paths):
    for path in paths:
        with open(path) as f:
            cases = [c for c in json.load(f)["cases"] if c["pipeline"] == "ours"]
        for name in sorted({c["set"] for c in cases}):
            print(f"{path}: {name:12s} {summary([c for c in cases if c['set'] == name])}")
        print(f"{path}: {'all':12s} {summary(cases)}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
