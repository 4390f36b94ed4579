#!/usr/bin/env python3
"""Summarises scripts/traffic.sh: per method and scenario (with and without traffic), the
mean and median translational RPE over the frame pairs of the three drives, the pairs off by
more than 10 cm, the estimated over the true motion per frame, and the paired differences
against plain GICP with 95 % bootstrap intervals.

    python3 scripts/traffic.py <runs folder> <output folder>
"""
import csv
import os
import sys

import numpy as np

import bootstrap

METHODS = [("plain", "r25", "wgicp_unweighted"), ("learned 25 %", "r25", "wgicp_weighted"),
           ("learned 50 %", "r50", "wgicp_weighted"),
           ("adaptive w<0.45", "adaptive", "wgicp_weighted"), ("pcl::GICP", "r25", "pcl_gicp")]


def frames(path):
    rows = list(csv.DictReader(open(path)))
    rpe = np.array([float(r["rpe_t_m"]) for r in rows[1:]]) * 100.0
    xyz = np.array([[float(r["tx"]), float(r["ty"]), float(r["tz"])] for r in rows])
    return rpe, np.linalg.norm(np.diff(xyz, axis=0), axis=1)


def truth_steps(seq):
    poses = np.loadtxt(os.path.join(seq, "poses.txt"), ndmin=2)[:, [3, 7, 11]]
    return np.linalg.norm(np.diff(poses, axis=0), axis=1)



def main():
    runs, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    lines = []
    per_frame = open(os.path.join(out, "per_frame.csv"), "w")
    per_frame.write("scenario,drive,method,pair,rpe_t_cm,step_est_m,step_true_m\n")
    for traffic in ("0", "8"):
        name = "dense traffic (8 vehicles alongside)" if traffic == "8" else "no traffic"
        rpe, ratio = {}, {}
        for label, run, file in METHODS:
            r_all, s_all, t_all = [], [], []
            for seq in sorted(d for d in os.listdir(runs) if d.endswith("_traffic" + traffic)):
                r, s = frames(os.path.join(runs, seq, run, file + "_frames.csv"))
                t = truth_steps(os.path.join(runs, seq))[: len(s)]
                for k in range(len(r)):
                    per_frame.write(f"{name},{seq},{label},{k + 1},{r[k]:.4f},{s[k]:.4f},{t[k]:.4f}\n")
                r_all.append(r), s_all.append(s), t_all.append(t)
            rpe[label] = np.concatenate(r_all)
            ratio[label] = np.concatenate(s_all).sum() / np.concatenate(t_all).sum()
        lines += [f"\n### {name}\n", "| method | pairs | mean RPE (cm) | median (cm) | > 10 cm | "
                  "estimated / true motion | / plain | paired diff. to plain (cm) [95 %] |",
                  "|---|---|---|---|---|---|---|---|"]
        plain = rpe["plain"]
        for label, _, _ in METHODS:
            d = rpe[label] - plain
            lo, hi = bootstrap.interval(d)
            lines.append(f"| {label} | {len(d)} | {rpe[label].mean():.3f} | {np.median(rpe[label]):.3f} | "
                         f"{int((rpe[label] > 10).sum())} | {ratio[label]:.3f} | "
                         f"{rpe[label].mean() / plain.mean():.2f} | "
                         + ("—" if label == "plain" else f"{d.mean():+.3f} [{lo:+.3f}, {hi:+.3f}]")
                         + " |")
    text = "\n".join(lines).lstrip() + "\n"
    open(os.path.join(out, "summary.md"), "w").write(text)
    print(text)


if __name__ == "__main__":
    main()
