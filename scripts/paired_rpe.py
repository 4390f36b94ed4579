#!/usr/bin/env python3
"""Paired comparison of two trajectories against reference poses (KITTI format).

  scripts/paired_rpe.py reference.txt a_poses.txt b_poses.txt [--label-a A --label-b B]
                        [--from-frame N]

Per consecutive frame pair: the translational relative pose error of each estimate; prints
the mean and median of each, and the mean paired difference b - a with a 95 % bootstrap
interval (10 000 resamples over frame pairs, seed 1). "Better" only when the interval excludes
zero. --from-frame N keeps the pairs (i - 1, i) with i - 1 >= N only (e.g. a model's
held-out test frames). Needs python3-numpy.
"""
import argparse
import numpy as np

import bootstrap


def load(path):
    rows = np.loadtxt(path, ndmin=2).reshape(-1, 3, 4)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows
    return poses


def rpe(reference, estimate):
    n = min(len(reference), len(estimate))
    ref = [np.linalg.inv(reference[0]) @ T for T in reference[:n]]
    est = [np.linalg.inv(estimate[0]) @ T for T in estimate[:n]]
    out = []
    for i in range(1, n):
        dr = np.linalg.inv(ref[i - 1]) @ ref[i]
        de = np.linalg.inv(est[i - 1]) @ est[i]
        out.append(np.linalg.norm((np.linalg.inv(dr) @ de)[:3, 3]))
    return np.array(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference")
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--label-a", default="a")
    parser.add_argument("--label-b", default="b")
    parser.add_argument("--from-frame", type=int, default=0)
    args = parser.parse_args()
    reference = load(args.reference)
    ea, eb = rpe(reference, load(args.a)), rpe(reference, load(args.b))
    n = min(len(ea), len(eb))
    ea, eb = ea[args.from_frame:n], eb[args.from_frame:n]  # pair k is (k, k + 1)
    n = len(ea)
    d = eb - ea
    lo, hi = bootstrap.interval(d)
    print("%d pairs%s; RPE mean / median (cm): %s %.3f / %.3f, %s %.3f / %.3f" % (
        n, " from frame %d" % args.from_frame if args.from_frame else "", args.label_a, 100 * ea.mean(), 100 * np.median(ea), args.label_b,
        100 * eb.mean(), 100 * np.median(eb)))
    print("%s - %s = %+.3f cm [%+.3f, %+.3f] (95 %% bootstrap)%s" % (
        args.label_b, args.label_a, 100 * d.mean(), 100 * lo, 100 * hi,
        "" if lo <= 0 <= hi else "  (interval excludes zero)"))


if __name__ == "__main__":
    main()
