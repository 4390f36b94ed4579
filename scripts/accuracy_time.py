#!/usr/bin/env python3
"""Accuracy per millisecond: reads the runs of scripts/accuracy_time.sh and writes
runs.csv (one line per configuration), summary.md (the table and paired differences
against pcl::GICP at 0.5 m) and accuracy_time.svg (mean translational RPE against the
mean frame time, one line per method and deskewing, one dot per voxel size).

    python3 scripts/accuracy_time.py <runs folder> <output folder>
    python3 scripts/accuracy_time.py --redraw <output folder>    (the picture from runs.csv)
"""
import csv
import math
import os
import sys

import numpy as np

import bootstrap

METHODS = [  # (file in the run, run, label)
    ("wgicp_unweighted", "r25", "ours, plain"),
    ("wgicp_weighted", "r25", "ours, learned 25 %"),
    ("wgicp_weighted", "r50", "ours, learned 50 %"),
    ("pcl_gicp", "r25", "pcl::GICP"),
]
COLOURS = {"ours, plain": "#1f5fd6", "ours, learned 25 %": "#d65f1f",
           "ours, learned 50 %": "#2a9d3a", "pcl::GICP": "#7a1fa0"}


def read_frames(path):
    rpe, ms = [], []
    with open(path) as f:
        for row in csv.DictReader(f):
            if row["frame"] == "0":
                continue
            rpe.append(float(row["rpe_t_m"]) * 100.0)
            ms.append(float(row["ms_preprocessing"]) + float(row["ms_inference"])
                      + float(row["ms_alignment"]))
    return np.array(rpe), np.array(ms)



def nice_ticks(lo, hi, n=6, log=False):
    if log:
        ticks = []
        for e in range(int(math.floor(math.log10(lo))), int(math.ceil(math.log10(hi))) + 1):
            for m in (1, 2, 5):
                v = m * 10 ** e
                if lo <= v <= hi:
                    ticks.append(v)
        return ticks
    step = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(step))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= step))
    start = math.ceil(lo / step) * step
    return [start + k * step for k in range(int((hi - start) / step + 1e-9) + 1)]


def svg(runs, path):
    W, H, L, R, T, B = 980, 580, 80, 300, 50, 60
    xs = [r["ms"] for r in runs]
    ys = [r["rpe_mean"] for r in runs]
    x_lo, x_hi = min(xs) / 1.3, max(xs) * 1.3
    y_lo, y_hi = 0.0, max(ys) * 1.1

    def X(v):
        return L + (math.log10(v) - math.log10(x_lo)) / (math.log10(x_hi) - math.log10(x_lo)) * (W - L - R)

    def Y(v):
        return H - B - (v - y_lo) / (y_hi - y_lo) * (H - T - B)

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
           f'font-family="sans-serif" font-size="13">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<text x="{L}" y="28" font-size="16">Accuracy per millisecond, kitti_raw_0005_even '
           f'test frames [55, 77)</text>']
    for t in nice_ticks(x_lo, x_hi, log=True):
        out.append(f'<line x1="{X(t):.1f}" y1="{T}" x2="{X(t):.1f}" y2="{H - B}" stroke="#e4e4e4"/>')
        out.append(f'<text x="{X(t):.1f}" y="{H - B + 18}" text-anchor="middle">{t:g}</text>')
    for t in nice_ticks(y_lo, y_hi):
        out.append(f'<line x1="{L}" y1="{Y(t):.1f}" x2="{W - R}" y2="{Y(t):.1f}" stroke="#e4e4e4"/>')
        out.append(f'<text x="{L - 8}" y="{Y(t) + 4:.1f}" text-anchor="end">{t:g}</text>')
    out.append(f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" stroke="black"/>')
    out.append(f'<text x="{(L + W - R) / 2}" y="{H - 18}" text-anchor="middle">'
               f'median time per frame (ms, log scale; deskew + downsample + weights + align, 2 threads)</text>')
    out.append(f'<text transform="translate(22,{(T + H - B) / 2}) rotate(-90)" text-anchor="middle">'
               f'mean translational RPE (cm)</text>')
    # The target region: at most 0.3x pcl::GICP's time at 0.5 m (raw scans) and
    # at most 0.4x its mean error there.
    base = next(r for r in runs if r["method"] == "pcl::GICP" and r["deskew"] == "off"
                and r["voxel"] == 0.5)
    tx, ty = X(0.3 * base["ms"]), Y(0.4 * base["rpe_mean"])
    out.append(f'<rect x="{L}" y="{ty:.1f}" width="{tx - L:.1f}" height="{H - B - ty:.1f}" '
               f'fill="#2a9d3a" fill-opacity="0.08" stroke="#2a9d3a" stroke-dasharray="3,3"/>')
    out.append(f'<text x="{L + 6}" y="{ty - 6:.1f}" font-size="11" fill="#2a7d3a">target: '
               f'&#8804; 0.3&#215; the time and &#8804; 0.4&#215; the error of pcl::GICP at 0.5 m</text>')
    out.append(f'<circle cx="{X(base["ms"]):.1f}" cy="{Y(base["rpe_mean"]):.1f}" r="8" fill="none" '
               f'stroke="#7a1fa0" stroke-width="1"/>')
    legend_y = T + 10
    for label in COLOURS:
        for deskew in ("on", "off"):
            pts = sorted((r for r in runs if r["method"] == label and r["deskew"] == deskew),
                         key=lambda r: r["voxel"])
            if not pts:
                continue
            dash = '' if deskew == "on" else ' stroke-dasharray="6,4"'
            poly = " ".join(f'{X(r["ms"]):.1f},{Y(r["rpe_mean"]):.1f}' for r in pts)
            out.append(f'<polyline points="{poly}" fill="none" stroke="{COLOURS[label]}" stroke-width="2"{dash}/>')
            for r in pts:
                fill = COLOURS[label] if deskew == "on" else "white"
                out.append(f'<circle cx="{X(r["ms"]):.1f}" cy="{Y(r["rpe_mean"]):.1f}" r="4" '
                           f'fill="{fill}" stroke="{COLOURS[label]}" stroke-width="1.5"/>')
                if label == "pcl::GICP" and deskew == "off":
                    out.append(f'<text x="{X(r["ms"]) + 6:.1f}" y="{Y(r["rpe_mean"]) - 6:.1f}" '
                               f'font-size="11" fill="#444">{r["voxel"]:g} m</text>')
            lx = W - R + 15
            out.append(f'<line x1="{lx}" y1="{legend_y}" x2="{lx + 30}" y2="{legend_y}" '
                       f'stroke="{COLOURS[label]}" stroke-width="2"{dash}/>')
            out.append(f'<text x="{lx + 38}" y="{legend_y + 4}">{label}, '
                       f'{"deskewed" if deskew == "on" else "raw"}</text>')
            legend_y += 20
    out.append(f'<text x="{W - R + 15}" y="{legend_y + 14}" font-size="11" fill="#444">'
               f'dots: voxel 0.2, 0.25, 0.35, 0.5, 0.75, 1 m</text>')
    out.append('</svg>')
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def redraw(out_dir):
    """The picture again from runs.csv (no runs needed)."""
    runs = []
    with open(os.path.join(out_dir, "runs.csv")) as f:
        for row in csv.DictReader(f):
            runs.append({"method": row["method"], "deskew": row["deskew"],
                         "voxel": float(row["voxel"]), "rpe_mean": float(row["rpe_mean"]),
                         "ms": float(row["ms"])})
    svg(runs, os.path.join(out_dir, "accuracy_time.svg"))


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--redraw":
        redraw(sys.argv[2])
        return
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    runs_dir, out_dir = sys.argv[1], sys.argv[2]
    os.makedirs(out_dir, exist_ok=True)
    runs, per_frame, frame_rows = [], {}, []
    for name in sorted(os.listdir(runs_dir)):
        deskew, voxel = name.split("_")
        for file, run, label in METHODS:
            path = os.path.join(runs_dir, name, run, file + "_frames.csv")
            if not os.path.exists(path):
                continue
            rpe, ms = read_frames(path)
            key = (label, deskew, float(voxel))
            per_frame[key] = rpe
            for k, (e, t) in enumerate(zip(rpe, ms)):
                frame_rows.append(f'"{label}",{deskew},{voxel},{k + 1},{e:.4f},{t:.2f}')
            runs.append({"method": label, "deskew": deskew, "voxel": float(voxel),
                         "pairs": len(rpe), "rpe_mean": rpe.mean(),
                         "rpe_median": float(np.median(rpe)), "gross": int((rpe > 10).sum()),
                         "ms": float(np.median(ms)), "ms_mean": ms.mean()})
    with open(os.path.join(out_dir, "per_frame.csv"), "w") as f:
        f.write("method,deskew,voxel,pair,rpe_t_cm,ms\n" + "\n".join(frame_rows) + "\n")
    with open(os.path.join(out_dir, "runs.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(runs[0].keys()))
        w.writeheader()
        w.writerows(runs)
    base = {d: next(r for r in runs if r["method"] == "pcl::GICP" and r["deskew"] == d
                    and r["voxel"] == 0.5) for d in ("off", "on")}
    lines = ["| method | scans | voxel (m) | mean RPE (cm) | median (cm) | > 10 cm | "
             "median ms/frame | RPE / pcl 0.5 m raw | time / pcl 0.5 m raw | "
             "paired diff. to pcl 0.5 m raw (cm) [95 %] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    ref = per_frame[("pcl::GICP", "off", 0.5)]
    for r in sorted(runs, key=lambda r: (r["method"], r["deskew"], r["voxel"])):
        d = per_frame[(r["method"], r["deskew"], r["voxel"])] - ref
        lo, hi = bootstrap.interval(d)
        lines.append(
            f'| {r["method"]} | {"deskewed" if r["deskew"] == "on" else "raw"} | {r["voxel"]:g} | '
            f'{r["rpe_mean"]:.3f} | {r["rpe_median"]:.3f} | {r["gross"]} | {r["ms"]:.1f} | '
            f'{r["rpe_mean"] / base["off"]["rpe_mean"]:.2f} | {r["ms"] / base["off"]["ms"]:.2f} | '
            f'{d.mean():+.3f} [{lo:+.3f}, {hi:+.3f}] |')
    with open(os.path.join(out_dir, "summary.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    svg(runs, os.path.join(out_dir, "accuracy_time.svg"))
    print("\n".join(lines))
    print(f"wrote {out_dir}/runs.csv, summary.md, accuracy_time.svg")


if __name__ == "__main__":
    main()
