#!/usr/bin/env python3
"""Markdown tables for docs/results.md from a `recog-bench planar --json FILE` result.

usage: scripts/results_tables.py RESULT.json
"""
import json
import sys


def pct(x):
    return "-" if x is None else f"{100 * x:.1f} %"


def main(path):
    result = json.load(open(path))
    pipelines = list(result["pipelines"])
    overall = result["pipelines"]
    print("| metric | " + " | ".join(pipelines) + " |")
    print("|---|" + "---|" * len(pipelines))
    rows = [
        ("recognition rate", lambda p: f"{pct(p['recognition_rate'])} ({p['recognised']}/{p['objects']})"),
        ("false-positive rate", lambda p: f"{100 * p['false_positive_rate']:.2f} % ({p['false_positives']})"),
        ("... plausible outlines only", lambda p: f"{100 * p['plausible_false_positive_rate']:.2f} % ({p['plausible_false_positives']})"),
        ("wrong pose", lambda p: str(p["wrong_pose"])),
        ("mean corner error, px", lambda p: f"{p['mean_corner_error_px']:.2f}"),
        ("ms per image (wall)", lambda p: f"{p['ms_per_image']:.1f}"),
        ("features / match / verify ms",
         lambda p: "{features:.1f} / {match:.1f} / {verify:.1f}".format(**p["stage_ms_per_image"])),
    ]
    for label, cell in rows:
        print(f"| {label} | " + " | ".join(cell(overall[p]) for p in pipelines) + " |")
    sift = overall["sift"]
    print()
    print("| ratio to sift | " + " | ".join(p for p in pipelines if p != "sift") + " |")
    print("|---|" + "---|" * (len(pipelines) - 1))
    print("| recognition rate | " + " | ".join(
        f"{overall[p]['recognition_rate'] / sift['recognition_rate']:.3f}" for p in pipelines if p != "sift") + " |")
    print("| ms per image | " + " | ".join(
        f"{overall[p]['ms_per_image'] / sift['ms_per_image']:.3f}" for p in pipelines if p != "sift") + " |")
    print()
    print("| condition | " + " | ".join(pipelines) + " | ours ms | sift ms |")
    print("|---|" + "---|" * (len(pipelines) + 2))
    for name, detail in result["condition_details"].items():
        cells = [pct(detail[p]["recognition_rate"]) if detail[p]["objects"] else
                 f"FP {detail[p]['false_positives']}/{detail[p]['absent_decisions']}" for p in pipelines]
        print(f"| {name} | " + " | ".join(cells) +
              f" | {detail['ours']['ms_per_image']:.1f} | {detail['sift']['ms_per_image']:.1f} |")

    if "splits" in result:
        print()
        print("| split | " + " | ".join(pipelines) + " |")
        print("|---|" + "---|" * len(pipelines))
        for split, rates in result["splits"].items():
            print(f"| {split} | " + " | ".join(pct(rates[p]) for p in pipelines) + " |")

    if "calibration" in result:
        cal = result["calibration"]
        print()
        print(f"Score calibration ({cal['pipeline']}): ECE {cal['ece']:.3f}")
        print()
        print("| score | n | precision | mean score |")
        print("|---|---|---|---|")
        for b in cal["bins"]:
            mean = "-" if b["mean_score"] is None else f"{b['mean_score']:.3f}"
            print(f"| [{b['score_lo']:.1f}, {b['score_hi']:.1f}) | {b['n']} | {pct(b['precision'])} | {mean} |")

    if result.get("catalogue_scaling"):
        scaling = result["catalogue_scaling"]
        names = [p for p in pipelines if p in next(iter(scaling.values()))]
        print()
        print("| catalogue | " + " | ".join(f"{p} rate | {p} FP | {p} ms | {p} verify ms" for p in names) + " |")
        print("|---|" + "---|---|---|---|" * len(names))
        for size, row in scaling.items():
            cells = []
            for p in names:
                t = row[p]
                cells += [pct(t["recognition_rate"]), f"{100 * t['false_positive_rate']:.2f} %",
                          f"{t['ms_per_image']:.1f}", f"{t['stage_ms_per_image']['verify']:.1f}"]
            print(f"| {size} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
