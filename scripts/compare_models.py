#!/usr/bin/env python3
"""Paired comparison of two weight models from two runs on the same frames.

  scripts/compare_models.py <run A>/per_frame.csv <run B>/per_frame.csv [--label-a A --label-b B]

The runs are two wgicp_evaluate outputs (-model A, -model B), or two scripts/traffic.sh
outputs (MODEL=A OUT=a, MODEL=B OUT=b; there every method but plain and pcl::GICP uses the
model).

For every data set and every method that uses the model (learned r, learned_rank r, adaptive
w < t), matched frame by frame: mean translational RPE of each run in cm, and the mean paired
difference B - A with its 95 % bootstrap interval (scripts/bootstrap.py); "better" or "worse"
only when the interval excludes zero. Methods that do not use the model (plain, random,
planarity, pcl) must agree between the runs and are listed as a check. Needs python3-numpy.
"""
import argparse
import csv
from collections import defaultdict

import numpy as np

import bootstrap

MODEL_KINDS = {"learned", "learned_rank", "adaptive"}


def load(path):
    """{(data set, method): {(sequence, frame): (RPE in m, kind)}} of either format."""
    rows = defaultdict(dict)
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if "scenario" in r:  # scripts/traffic.py
                kind = "plain" if r["method"] in ("plain", "pcl::GICP") else "learned"
                rows[(r["scenario"], r["method"])][(r["drive"], int(r["pair"]))] = (
                    float(r["rpe_t_cm"]) / 100.0, kind)
            else:  # wgicp_evaluate
                key = (r["dataset"], r["method"])
                rows[key][(r["sequence"], int(r["frame"]))] = (float(r["rpe_t_m"]), r["kind"])
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--label-a", default="A")
    parser.add_argument("--label-b", default="B")
    args = parser.parse_args()
    a, b = load(args.a), load(args.b)
    print(f"| data set | method | pairs | {args.label_a} (cm) | {args.label_b} (cm) "
          f"| {args.label_b} − {args.label_a} [95 %] | |")
    print("|---|---|---:|---:|---:|---|---|")
    for key in sorted(set(a) & set(b)):
        frames = sorted(set(a[key]) & set(b[key]))
        if not frames:
            continue
        kind = a[key][frames[0]][1]
        ea = np.array([a[key][f][0] for f in frames]) * 100.0
        eb = np.array([b[key][f][0] for f in frames]) * 100.0
        d = eb - ea
        if kind not in MODEL_KINDS:
            same = np.allclose(ea, eb, atol=1e-6)
            print(f"| {key[0]} | {key[1]} | {len(frames)} | {ea.mean():.3f} | {eb.mean():.3f} "
                  f"| {'same' if same else 'DIFFERENT'} (does not use the model) | |")
            continue
        lo, hi = bootstrap.interval(d)
        verdict = "better" if hi < 0 else ("worse" if lo > 0 else "")
        print(f"| {key[0]} | {key[1]} | {len(frames)} | {ea.mean():.3f} | {eb.mean():.3f} "
              f"| {d.mean():+.3f} [{lo:+.3f}, {hi:+.3f}] | {verdict} |")


if __name__ == "__main__":
    main()
