#!/usr/bin/env bash
# The bad-input matrix of the example programs: runs each program on broken files and bad flags
# (all generated here, synthetic and tiny) and prints one table row per case: the exit code and
# the last line the program printed. Run by hand after a build (not part of CI):
#   bash scripts/bad_input_matrix.sh [build-dir=build]
# A case is "ok" when the program exits non-zero with one readable line (or exits 0 for the
# controls); "CRASH" marks a signal (exit >= 128), "TIMEOUT" a run over 120 s.
set -uo pipefail
cd "$(dirname "$0")/.."
build="$(cd "${1:-build}" && pwd)"
bin="$build/examples"
for p in wgicp_align wgicp_weights wgicp_odometry wgicp_mapping wgicp_simulate wgicp_train wgicp_evaluate; do
  [[ -x "$bin/$p" ]] || { echo "missing $bin/$p: build the examples first" >&2; exit 2; }
done
tmp="$(mktemp -d /tmp/pcl_wgicp_badinput.XXXXXX)"
trap 'rm -rf "$tmp"' EXIT
cp models/wgicp_default.wgnn "$tmp/good.wgnn"
python3 - "$tmp" <<'PY'
import os, random, struct, sys
d = sys.argv[1]
rnd = random.Random(5)
def w(name, data):
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
# A small synthetic scene: ground, two walls, a pole (about 3000 points).
pts = []
for i in range(3000):
    k = i % 4
    u, v = rnd.uniform(-10, 10), rnd.uniform(0, 3)
    if k < 2: pts.append((u, rnd.uniform(-10, 10), rnd.gauss(0, 0.01), 0.5))
    elif k == 2: pts.append((8 + rnd.gauss(0, 0.01), u, v, 0.3))
    else: pts.append((u, 9 + rnd.gauss(0, 0.01), v, 0.7))
def pcd(points, data="binary"):
    head = ("VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
            f"WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\nDATA {data}\n")
    if data == "ascii":
        return (head + "".join("%g %g %g %g\n" % p for p in points)).encode()
    return head.encode() + b"".join(struct.pack("<4f", *p) for p in points)
good = pcd(pts)
w("good.pcd", good)
w("moved.pcd", pcd([(x + 0.1, y - 0.05, z, i) for x, y, z, i in pts]))
w("empty.pcd", b"")
w("random.pcd", bytes(rnd.randrange(256) for _ in range(4096)))
w("truncated.pcd", good[:len(good) // 2])
w("header_only.pcd", good[:good.index(b"DATA")])
w("ascii_nonnumber.pcd", pcd(pts[:40], "ascii").replace(b"\n0.5", b"\nabc", 1) if b"\n0.5" in pcd(pts[:40], "ascii") else pcd(pts[:40], "ascii").rsplit(b"\n", 2)[0] + b"\n1 2 x 4\n")
w("all_nan.pcd", pcd([(float("nan"),) * 3 + (0.0,)] * 100))
w("tiny.pcd", pcd(pts[:10]))
w("bad_header.pcd", good.replace(b"SIZE 4 4 4 4", b"SIZE 4 4 4"))
w("huge_points.pcd", good.replace(b"WIDTH 3000", b"WIDTH 4000000000").replace(b"POINTS 3000", b"POINTS 4000000000"))
w("odd.bin", struct.pack("<4f", 1, 2, 3, 4) * 3 + b"\x01")
w("empty.bin", b"")
w("nan.bin", b"".join(struct.pack("<4f", *p) for p in pts[:100]) + struct.pack("<4f", float("nan"), 0, 0, 0))
w("good.bin", b"".join(struct.pack("<4f", *p) for p in pts))
w("cloud.xyz", "1 2 3\n")
w("random.ply", bytes(rnd.randrange(256) for _ in range(2048)))
w("noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float a\nend_header\n1\n")
w("header_only.ply", "ply\nformat ascii 1.0\nelement vertex 1000\nproperty float x\nproperty float y\nproperty float z\nend_header\n")
w("guess_nan.txt", "1 0 0 nan 0 1 0 0 0 0 1 0\n")
w("guess_11.txt", "1 0 0 0 0 1 0 0 0 0 1\n")
m = open(os.path.join(d, "good.wgnn"), "rb").read()
w("truncated.wgnn", m[:len(m) // 2])
f = bytearray(m); f[5000] ^= 0x04; w("flipped.wgnn", bytes(f))
w("zero.wgnn", b"")
w("random.wgnn", bytes(rnd.randrange(256) for _ in range(200)))
w("version2.wgnn", m[:8] + struct.pack("<I", 2) + m[12:])
# Sequences: good (3 frames + poses), odd-size frame, mixed, empty, NaN in poses.
def seq(name, frames, poses=None, extra=None):
    os.makedirs(os.path.join(d, name, "velodyne"), exist_ok=True)
    for i, data in enumerate(frames):
        w(os.path.join(name, "velodyne", "%06d.bin" % i), data)
    if poses is not None: w(os.path.join(name, "poses.txt"), poses)
    for fname, data in (extra or {}).items(): w(os.path.join(name, "velodyne", fname), data)
frame = lambda dx: b"".join(struct.pack("<4f", x + dx, y, z, i) for x, y, z, i in pts)
ident = lambda t: "1 0 0 %g 0 1 0 0 0 0 1 0\n" % t
seq("seq_good", [frame(0), frame(-0.1), frame(-0.2)], ident(0) + ident(0.1) + ident(0.2))
seq("seq_odd", [frame(0), frame(-0.1)[:-3]])
seq("seq_mixed", [frame(0)], extra={"000001.pcd": good})
os.makedirs(os.path.join(d, "seq_empty"), exist_ok=True)
seq("seq_nanpose", [frame(0), frame(-0.1)], ident(0) + "1 0 0 nan 0 1 0 0 0 0 1 0\n")
seq("seq_blankpose", [frame(0), frame(-0.1)], ident(0) + "\n" + ident(0.1))
seq("seq_shortpose", [frame(0), frame(-0.1), frame(-0.2)], ident(0))
# PCD frames with a per-point time field t: one sweep (ns), and one spanning 3 s.
def timed(dx, span):
    head = ("VERSION 0.7\nFIELDS x y z intensity t\nSIZE 4 4 4 4 8\nTYPE F F F F F\n"
            f"COUNT 1 1 1 1 1\nWIDTH {len(pts)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
            f"POINTS {len(pts)}\nDATA binary\n")
    return head.encode() + b"".join(struct.pack("<4fd", x + dx, y, z, i, span * k / len(pts))
                                    for k, (x, y, z, i) in enumerate(pts))
for name, span in (("seq_timed", 1e8), ("seq_timed_long", 3.0)):
    os.makedirs(os.path.join(d, name), exist_ok=True)
    for k in range(3):
        w(os.path.join(name, "%06d.pcd" % k), timed(-0.1 * k, span))
PY

printf '| # | program | case | exit | last line printed |\n|---:|---|---|---:|---|\n'
n=0
ok_count=0
bad_count=0
run() { # expected(0|1) program case args...
  local expected="$1" prog="$2" name="$3"
  shift 3
  n=$((n + 1))
  local out rc line verdict
  out="$(cd "$tmp" && timeout 120 "$bin/$prog" "$@" 2>&1)"
  rc=$?
  line="$(printf '%s\n' "$out" | sed '/^[[:space:]]*$/d' | tail -1 | cut -c1-160 | sed 's/|/\\|/g')"
  if [[ $rc -eq 124 ]]; then verdict=TIMEOUT
  elif [[ $rc -ge 128 ]]; then verdict=CRASH
  elif [[ $expected -eq 0 && $rc -eq 0 ]] || [[ $expected -ne 0 && $rc -ne 0 && $rc -lt 128 ]]; then verdict=ok
  else verdict=UNEXPECTED
  fi
  [[ $verdict == ok ]] && ok_count=$((ok_count + 1)) || bad_count=$((bad_count + 1))
  printf '| %d | %s | %s | %d %s | `%s` |\n' "$n" "$prog" "$name" "$rc" \
         "$([[ $verdict == ok ]] || echo "**$verdict**")" "$line"
}
A=wgicp_align
run 0 $A "control: good pair" good.pcd moved.pcd -out ''
run 1 $A "no arguments"
run 1 $A "missing source file" nothere.pcd good.pcd -out ''
run 1 $A "source is a folder" seq_empty good.pcd -out ''
run 1 $A "empty .pcd (0 bytes)" empty.pcd good.pcd -out ''
run 1 $A "random bytes .pcd" random.pcd good.pcd -out ''
run 1 $A "truncated binary .pcd" truncated.pcd good.pcd -out ''
run 1 $A "PCD header without DATA" header_only.pcd good.pcd -out ''
run 1 $A "PCD SIZE/FIELDS disagree" bad_header.pcd good.pcd -out ''
run 1 $A "PCD claims 4e9 points" huge_points.pcd good.pcd -out ''
run 1 $A "ascii PCD with a non-number" ascii_nonnumber.pcd good.pcd -out ''
run 1 $A "PCD of NaN points only" all_nan.pcd good.pcd -out ''
run 1 $A "10-point cloud" tiny.pcd good.pcd -out ''
run 1 $A "odd-size .bin (49 bytes)" odd.bin good.pcd -out ''
run 1 $A "empty .bin" empty.bin good.pcd -out ''
run 1 $A ".bin with a NaN record" nan.bin good.pcd -out ''
run 1 $A "unknown extension .xyz" cloud.xyz good.pcd -out ''
run 1 $A "random bytes .ply" random.ply good.pcd -out ''
run 1 $A "PLY without x y z" noxyz.ply good.pcd -out ''
run 1 $A "PLY header, no vertex data" header_only.ply good.pcd -out ''
run 1 $A "-voxel -1" good.pcd moved.pcd -voxel -1 -out ''
run 1 $A "-voxel abc (not a number)" good.pcd moved.pcd -voxel abc -out ''
run 1 $A "-voxel nan" good.pcd moved.pcd -voxel nan -out ''
run 1 $A "-max_corr 0" good.pcd moved.pcd -max_corr 0 -out ''
run 1 $A "-kd 0" good.pcd moved.pcd -kd 0 -out ''
run 1 $A "-kd 1000" good.pcd moved.pcd -kd 1000 -out ''
run 1 $A "-threads -1" good.pcd moved.pcd -threads -1 -out ''
run 1 $A "-rejection 1.5" good.pcd moved.pcd -model good.wgnn -rejection 1.5 -out ''
run 1 $A "-rejection without -model" good.pcd moved.pcd -rejection 0.5 -out ''
run 1 $A "-guess with a NaN" good.pcd moved.pcd -guess guess_nan.txt -out ''
run 1 $A "-guess with 11 numbers" good.pcd moved.pcd -guess guess_11.txt -out ''
run 1 $A "-guess missing file" good.pcd moved.pcd -guess nothere.txt -out ''
run 1 $A "-model missing file" good.pcd moved.pcd -model nothere.wgnn -out ''
run 1 $A "-model truncated" good.pcd moved.pcd -model truncated.wgnn -out ''
run 1 $A "-model one bit flipped" good.pcd moved.pcd -model flipped.wgnn -out ''
run 1 $A "-model 0 bytes" good.pcd moved.pcd -model zero.wgnn -out ''
run 1 $A "-model 200 random bytes" good.pcd moved.pcd -model random.wgnn -out ''
run 1 $A "-model format version 2" good.pcd moved.pcd -model version2.wgnn -out ''
run 1 $A "-out into a missing folder" good.pcd moved.pcd -out no/such/dir/a.pcd
W=wgicp_weights
run 0 $W "control: -geometric" good.pcd -geometric -out '' -png ''
run 1 $W "neither -model nor -geometric" good.pcd
run 1 $W "-model truncated" good.pcd -model truncated.wgnn -out '' -png ''
run 1 $W "-k 1" good.pcd -geometric -k 1 -out '' -png ''
run 1 $W "-k 1000 on a 10-point cloud" tiny.pcd -geometric -k 1000 -out '' -png ''
run 1 $W "empty .bin" empty.bin -geometric -out '' -png ''
run 1 $W "random bytes .pcd" random.pcd -geometric -out '' -png ''
O=wgicp_odometry
run 0 $O "control: 3-frame KITTI folder" seq_good -voxel 0.3
run 1 $O "missing folder" nothere
run 1 $O "empty folder" seq_empty
run 1 $O "odd-size .bin frame" seq_odd -voxel 0.3
run 1 $O "mixed .pcd and .bin" seq_mixed
run 1 $O "NaN in the pose file" seq_nanpose -voxel 0.3
run 1 $O "blank line inside the pose file" seq_blankpose -voxel 0.3
run 1 $O "pose file shorter than the sequence" seq_shortpose -voxel 0.3
run 1 $O "-voxel 0" seq_good -voxel 0
run 1 $O "-max_frames -1" seq_good -max_frames -1
run 1 $O "-model bit-flipped" seq_good -model flipped.wgnn
run 0 $O "control: PCD frames with a time field (ns)" seq_timed -voxel 0.3
run 1 $O "time field spanning 3 s" seq_timed_long -voxel 0.3
run 1 $O "-deskew sometimes" seq_good -deskew sometimes
run 1 $O "-motion_prior -1" seq_good -motion_prior -1
run 1 $O "-rejection_threshold without -model" seq_good -rejection_threshold 0.4
run 1 $O "-first past the end" seq_good -first 5
M=wgicp_mapping
run 0 $M "control: 3-frame KITTI folder" seq_good -voxel 0.3 -out map
run 1 $M "no -out" seq_good
run 1 $M "missing folder" nothere -out map
run 1 $M "odd-size .bin frame" seq_odd -voxel 0.3 -out map
run 1 $M "NaN in the pose file" seq_nanpose -voxel 0.3 -out map
run 1 $M "-map_voxel 0" seq_good -out map -map_voxel 0
run 1 $M "-loop_overlap 2" seq_good -out map -loop_overlap 2
run 1 $M "-rejection without -model" seq_good -out map -rejection 0.3
run 1 $M "-frame_period lots" seq_good -out map -frame_period lots
run 1 $M "-model bit-flipped" seq_good -out map -model flipped.wgnn
S=wgicp_simulate
run 1 $S "no -out" -frames 2
run 1 $S "-frames 0" -out sim -frames 0
run 1 $S "-azimuth_step 0" -out sim -frames 2 -azimuth_step 0
run 1 $S "-sweep 0.5" -out sim -frames 2 -sweep 0.5
run 1 $S "-traffic -1" -out sim -frames 2 -traffic -1
run 1 $S "-trajectory with a NaN" -out sim -frames 2 -trajectory guess_nan.txt
run 1 $S "-calib missing file" -out sim -frames 2 -calib nothere.txt
T=wgicp_train
run 1 $T "no -out" -epochs 1
run 1 $T "-data missing folder" -out m.wgnn -data nothere -epochs 1
run 1 $T "-lr 2" -out m.wgnn -lr 2
E=wgicp_evaluate
run 1 $E "no -out"
run 1 $E "-model missing file" -out ev -model nothere.wgnn -data nothere
run 1 $E "-voxel 0" -out ev -voxel 0
echo
echo "$n cases: $ok_count as expected, $bad_count not"
