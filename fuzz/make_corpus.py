#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets (fuzz/corpus/<target>/): tiny synthetic valid
files and edge cases of every format. Run from anywhere: python3 fuzz/make_corpus.py"""
import os
import struct

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(target, name, data):
    os.makedirs(os.path.join(ROOT, target), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(ROOT, target, name), "wb") as f:
        f.write(data)


POINTS = [(1.0, 2.0, 3.0, 0.5), (-4.5, 0.25, 7.0, 1.0), (0.0, -1.0, 2.5, 0.0)]

# ---- KITTI .bin
put("fuzz_kitti_bin", "three_points.bin", b"".join(struct.pack("<4f", *p) for p in POINTS))
put("fuzz_kitti_bin", "empty.bin", b"")
put("fuzz_kitti_bin", "one_point.bin", struct.pack("<4f", 1, 2, 3, 4))
put("fuzz_kitti_bin", "odd_size.bin", struct.pack("<4f", 1, 2, 3, 4) + b"\x00")
put("fuzz_kitti_bin", "nan.bin", struct.pack("<4f", float("nan"), 0, 0, 0))
put("fuzz_kitti_bin", "inf_intensity.bin", struct.pack("<4f", 0, 0, 0, float("inf")))


# ---- PCD
def pcd_header(fields, sizes, types, counts, width, height, data, points=None):
    points = width * height if points is None else points
    return ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            f"FIELDS {' '.join(fields)}\nSIZE {' '.join(map(str, sizes))}\n"
            f"TYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
            f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\n"
            f"POINTS {points}\nDATA {data}\n").encode()


def lzf_literal(data):
    out = b""
    for i in range(0, len(data), 32):
        chunk = data[i:i + 32]
        out += bytes([len(chunk) - 1]) + chunk
    return out


XYZI = (["x", "y", "z", "intensity"], [4, 4, 4, 4], ["F"] * 4, [1] * 4)
ascii_body = "".join(" ".join(repr(v) for v in p) + "\n" for p in POINTS)
put("fuzz_pcd", "ascii.pcd", pcd_header(*XYZI, 3, 1, "ascii") + ascii_body.encode())
binary_body = b"".join(struct.pack("<4f", *p) for p in POINTS)
put("fuzz_pcd", "binary.pcd", pcd_header(*XYZI, 3, 1, "binary") + binary_body)
soa = b"".join(struct.pack("<3f", *[p[k] for p in POINTS]) for k in range(4))
comp = lzf_literal(soa)
put("fuzz_pcd", "binary_compressed.pcd",
    pcd_header(*XYZI, 3, 1, "binary_compressed") + struct.pack("<II", len(comp), len(soa)) + comp)
put("fuzz_pcd", "organized.pcd",
    pcd_header(*XYZI, 2, 2, "binary") + binary_body + struct.pack("<4f", 9, 9, 9, 9))
put("fuzz_pcd", "xyz_only.pcd",
    pcd_header(["x", "y", "z"], [4, 4, 4], ["F"] * 3, [1] * 3, 1, 1, "ascii") + b"1 2 3\n")
put("fuzz_pcd", "double_uint8.pcd",
    pcd_header(["x", "y", "z", "intensity"], [8, 8, 8, 1], ["F", "F", "F", "U"], [1] * 4, 1, 1,
               "binary") + struct.pack("<3dB", 1.5, -2.5, 3.5, 200))
put("fuzz_pcd", "count2.pcd",
    pcd_header(["x", "y", "z", "normal"], [4, 4, 4, 4], ["F"] * 4, [1, 1, 1, 2], 1, 1, "ascii")
    + b"1 2 3 0.5 0.5\n")
put("fuzz_pcd", "nan_point.pcd", pcd_header(*XYZI, 2, 1, "ascii") + b"nan nan nan 0\n1 2 3 4\n")
put("fuzz_pcd", "empty_cloud.pcd", pcd_header(*XYZI, 0, 1, "binary"))
put("fuzz_pcd", "truncated.pcd", pcd_header(*XYZI, 3, 1, "binary") + binary_body[:20])
put("fuzz_pcd", "no_data.pcd", pcd_header(*XYZI, 3, 1, "ascii")[:60])

# ---- poses
I = "1 0 0 0 0 1 0 0 0 0 1 0\n"
put("fuzz_kitti_poses", "two.txt", I + "1.000000000e+00 0 0 1.5 0 1 0 -2 0 0 1 0.25\n")
put("fuzz_kitti_poses", "trailing_blank.txt", I + I + "\n\n")
put("fuzz_kitti_poses", "crlf.txt", I.replace("\n", "\r\n") * 2)
put("fuzz_kitti_poses", "nan.txt", "1 0 0 nan 0 1 0 0 0 0 1 0\n")
put("fuzz_kitti_poses", "eleven.txt", "1 0 0 0 0 1 0 0 0 0 1\n")
put("fuzz_kitti_poses", "inner_blank.txt", I + "\n" + I)
put("fuzz_kitti_poses", "huge.txt", "1e308 0 0 0 0 1 0 0 0 0 1 -1.797693134e+308\n")
put("fuzz_kitti_poses", "empty.txt", "")

# ---- calibration
tr = "Tr: 4.2768e-04 -9.9997e-01 -8.0845e-03 -1.1985e-02 -7.2106e-03 8.0812e-03 " \
     "-9.9994e-01 -5.4040e-02 9.9997e-01 4.8595e-04 -7.2069e-03 -2.9220e-01\n"
put("fuzz_calibration", "odometry_calib.txt",
    "P0: 7.1e+02 0 6.0e+02 0 0 7.1e+02 1.8e+02 0 0 0 1 0\n" + tr)
put("fuzz_calibration", "velo_to_cam.txt",
    "calib_time: 15-Mar-2012 11:37:16\nR: 7.5e-03 -9.9e-01 -6.1e-04 1.4e-02 1.1e-03 -9.9e-01 "
    "9.9e-01 7.5e-03 1.4e-02\nT: -4.0e-03 -7.6e-02 -2.7e-01\ndelta_f: 0 0\ndelta_c: 0 0\n")
put("fuzz_calibration", "r_only.txt", "R: 1 0 0 0 1 0 0 0 1\n")
put("fuzz_calibration", "tr_short.txt", "Tr: 1 0 0 0 0 1 0 0 0 0 1\n")
put("fuzz_calibration", "tr_inf.txt", "Tr: 1 0 0 inf 0 1 0 0 0 0 1 0\n")

# ---- PLY
def ply(fmt, props, body, n):
    head = f"ply\nformat {fmt} 1.0\ncomment fuzz seed\nelement vertex {n}\n"
    head += "".join(f"property {t} {name}\n" for t, name in props)
    return head.encode() + b"end_header\n" + body


XYZI_PLY = [("float", "x"), ("float", "y"), ("float", "z"), ("float", "intensity")]
put("fuzz_ply", "ascii.ply", ply("ascii", XYZI_PLY, ascii_body.encode(), 3))
put("fuzz_ply", "binary_le.ply", ply("binary_little_endian", XYZI_PLY, binary_body, 3))
put("fuzz_ply", "binary_be.ply",
    ply("binary_big_endian", XYZI_PLY, b"".join(struct.pack(">4f", *p) for p in POINTS), 3))
put("fuzz_ply", "scalar_intensity.ply",
    ply("ascii", XYZI_PLY[:3] + [("float", "scalar_intensity")], b"1 2 3 4\n", 1))
put("fuzz_ply", "no_xyz.ply", ply("ascii", [("float", "a")], b"1\n", 1))
put("fuzz_ply", "double_uchar.ply",
    ply("ascii", [("double", "x"), ("double", "y"), ("double", "z"), ("uchar", "intensity")],
        b"1.5 2.5 3.5 7\n", 1))
put("fuzz_ply", "with_faces.ply",
    b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
    b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
put("fuzz_ply", "empty_vertex.ply", ply("ascii", XYZI_PLY, b"", 0))


# ---- model (.wgnn): D = 2, point layers [2], head layers [1]
def s(text):
    return struct.pack("<I", len(text)) + text.encode()


def model(description="tiny synthetic fuzz seed"):
    p = struct.pack("<IIIII", 2, 1, 2, 1, 1) + struct.pack("<Id", 1, 0.01) + struct.pack("<II", 1, 1)
    p += struct.pack("<I", 2) + s("a") + struct.pack("<dd", 0.5, 2.0) + s("b") + struct.pack("<dd", -1, 0.25)
    p += struct.pack("<I", 4)
    p += s("point.0.weight") + struct.pack("<IIII", 1, 2, 2, 2) + struct.pack("<4d", 0.1, -0.2, 0.3, 0.4)
    p += s("point.0.bias") + struct.pack("<III", 1, 1, 2) + struct.pack("<2d", 0.0, -0.5)
    p += s("head.0.weight") + struct.pack("<IIII", 1, 2, 1, 4) + struct.pack("<4d", 1, -1, 0.5, 2)
    p += s("head.0.bias") + struct.pack("<III", 1, 1, 1) + struct.pack("<d", 0.125)
    p += s(description)
    h = 0xcbf29ce484222325
    for b in p:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return b"WGICPNET" + struct.pack("<IIQQ", 1, 0, len(p), h) + p


m = model()
put("fuzz_model", "tiny.wgnn", m)
put("fuzz_model", "no_description.wgnn", model(""))
put("fuzz_model", "truncated.wgnn", m[:len(m) // 2])
put("fuzz_model", "header_only.wgnn", m[:32])
put("fuzz_model", "bad_magic.wgnn", b"WGICPNEX" + m[8:])
flipped = bytearray(m)
flipped[100] ^= 0x10
put("fuzz_model", "bit_flip.wgnn", bytes(flipped))
put("fuzz_model", "version2.wgnn", m[:8] + struct.pack("<I", 2) + m[12:])
