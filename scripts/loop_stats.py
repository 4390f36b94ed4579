#!/usr/bin/env python3
"""Loops of a wgicp_mapping run against exact poses (a simulated sequence).

  scripts/loop_stats.py <sequence folder with poses.txt> <wgicp_mapping -out folder>

Revisits: frames i with an earlier frame j < i - 50 within 3 m (the reference poses); a
revisit segment is a run of consecutive revisit frames, and it is found when an accepted
loop has its query frame inside it. A loop is false when its relative pose T_match_query is
more than 0.5 m or 2 degrees from the truth. Needs python3-numpy.
"""
import csv
import sys

import numpy as np


def main():
    sequence, run = sys.argv[1], sys.argv[2]
    rows = np.loadtxt(sequence + "/poses.txt", ndmin=2).reshape(-1, 3, 4)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows
    position = poses[:, :3, 3]
    loops = list(csv.DictReader(open(run + "/loops.csv")))
    accepted = [r for r in loops if r["accepted"] == "1"]
    n = len(position)
    revisit = np.zeros(n, bool)
    for i in range(51, n):
        revisit[i] = np.linalg.norm(position[: i - 50] - position[i], axis=1).min() < 3.0
    segments, i = [], 0
    while i < n:
        if revisit[i]:
            j = i
            while j + 1 < n and revisit[j + 1]:
                j += 1
            segments.append((i, j))
            i = j + 1
        else:
            i += 1
    queries = [int(r["query"]) for r in accepted]
    found = [any(a <= q <= b for q in queries) for a, b in segments]
    errors = []
    for r in accepted:
        q, m = int(r["query"]), int(r["match"])
        T = np.eye(4)
        T[:3, :] = np.array([float(x) for x in r["T_match_query (row-major 3x4)"].split()]).reshape(3, 4)
        E = np.linalg.inv(np.linalg.inv(poses[m]) @ poses[q]) @ T
        angle = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
        errors.append((np.linalg.norm(E[:3, 3]), angle))
    errors = np.array(errors).reshape(-1, 2)
    false = int(((errors[:, 0] > 0.5) | (errors[:, 1] > 2.0)).sum()) if len(errors) else 0
    print("verified %d, accepted %d, false %d" % (len(loops), len(accepted), false))
    if len(errors):
        print("accepted loops' error against the truth: median %.3f m / %.3f deg, max %.3f m / %.3f deg"
              % (np.median(errors[:, 0]), np.median(errors[:, 1]), errors[:, 0].max(), errors[:, 1].max()))
    print("revisit segments (> 50 frames apart, < 3 m): %s; found %d of %d (recall %s)"
          % (segments, sum(found), len(segments), "%.2f" % np.mean(found) if segments else "n/a"))
    print("revisit frames %d, of them queries of an accepted loop %d"
          % (int(revisit.sum()), len(set(q for q in queries if revisit[q]))))


if __name__ == "__main__":
    main()
