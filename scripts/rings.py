#!/usr/bin/env python3
"""The ring pattern of a spinning lidar's ground (docs/RESULTS.md, "Ground rings"). On flat
ground, the k = 20 covariances of one scan's ground rings are line-like and fixed to the sensor
at fine voxels, and they pull GICP towards zero motion.

The run: one simulated drive (KITTI 07, frames 100-139, seed 404, instantaneous scans, flat
ground, no moving objects). Frame-to-frame odometry with our registration on the whole scans
and on their ground points only (z below -1.45 m in the sensor frame, within 40 m; the sensor
rides 1.73 m above the road), at several voxel sizes. It prints, for each, the estimated over
the true motion per frame and the mean translational RPE, and writes summary.md.

    python3 scripts/rings.py [data folder] [output folder]
"""
import csv
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
BIN = os.path.join(ROOT, "build", "examples")


def run(args):
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def ground_only(seq, out):
    os.makedirs(os.path.join(out, "velodyne"), exist_ok=True)
    for name in sorted(os.listdir(os.path.join(seq, "velodyne"))):
        p = np.fromfile(os.path.join(seq, "velodyne", name), dtype=np.float32).reshape(-1, 4)
        keep = (p[:, 2] < -1.45) & (np.hypot(p[:, 0], p[:, 1]) < 40.0)
        p[keep].tofile(os.path.join(out, "velodyne", name))
    for f in ("poses.txt", "times.txt"):
        with open(os.path.join(seq, f)) as src, open(os.path.join(out, f), "w") as dst:
            dst.write(src.read())


def odometry(seq, voxel, work):
    out = os.path.join(work, "odo")
    run([os.path.join(BIN, "wgicp_odometry"), os.path.join(seq, "velodyne"), "-voxel", str(voxel),
         "-deskew", "off", "-threads", "2", "-out", out])
    rows = list(csv.DictReader(open(os.path.join(out, "wgicp_frames.csv"))))
    xyz = np.array([[float(r["tx"]), float(r["ty"]), float(r["tz"])] for r in rows])
    truth = np.loadtxt(os.path.join(seq, "poses.txt"), ndmin=2)[:, [3, 7, 11]]
    est = np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum()
    true = np.linalg.norm(np.diff(truth[: len(xyz)], axis=0), axis=1).sum()
    rpe = np.array([float(r["rpe_t_m"]) for r in rows[1:]]) * 100.0
    points = np.median([float(r["points_voxel"]) for r in rows])
    return est / true, rpe.mean(), points


def main():
    data = sys.argv[1] if len(sys.argv) > 1 else os.environ.get(
        "PCL_WGICP_DATA_DIR", os.path.join(ROOT, "..", "shared", "data"))
    out_dir = sys.argv[2] if len(sys.argv) > 2 else os.path.join(ROOT, "docs", "results", "rings")
    os.makedirs(out_dir, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        seq = os.path.join(work, "sim")
        run([os.path.join(BIN, "wgicp_simulate"), "-out", seq, "-frames", "40", "-start", "100",
             "-trajectory", os.path.join(data, "kitti_odometry_poses", "07.txt"), "-seed", "404",
             "-sweep", "0", "-slope", "0", "-static"])
        ground = os.path.join(work, "ground")
        ground_only(seq, ground)
        lines = ["| points | voxel (m) | points per scan (median) | estimated / true motion | "
                 "mean RPE (cm) |", "|---|---|---|---|---|"]
        for voxel in (0.1, 0.25, 0.5, 1.0):
            for label, s in (("whole scan", seq), ("ground only", ground)):
                ratio, rpe, n = odometry(s, voxel, work)
                lines.append(f"| {label} | {voxel:g} | {n:.0f} | {ratio:.3f} | {rpe:.2f} |")
                print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    open(os.path.join(out_dir, "summary.md"), "w").write(text)
    print(f"wrote {out_dir}/summary.md")


if __name__ == "__main__":
    main()
