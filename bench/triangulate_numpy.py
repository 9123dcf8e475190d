#!/usr/bin/env python3
"""Batched numpy DLT baseline for irmocap_bench_triangulate.

Reads DIR/rig_N.toml (irmocap.rig/1, written by Rig::Save) with tomllib and DIR/obs_N.csv
(x_mm,y_mm,z_mm,u0,v0,...; ideal pixels) written by `irmocap_bench_triangulate --export DIR`,
then triangulates every point with the linear DLT: per point the 2N x 4 system
  u * P[2] - P[0],  v * P[2] - P[1]   (one pair of rows per camera)
built with numpy broadcasting for all points at once, solved by one batched np.linalg.svd
(last right singular vector), dehomogenised. Timed: the whole batch (build + SVD +
dehomogenise), median / p90 over repetitions, divided by the number of points. Also times a
per-point Python loop (np.linalg.svd on one 2N x 4 matrix per call) on the first points.
Prints a markdown table.
"""
import argparse
import pathlib
import time
import tomllib

import numpy as np


def load_projections(path):
    rig = tomllib.loads(pathlib.Path(path).read_text())
    projections = []
    for cam in rig["camera"]:
        if any(float(k) != 0.0 for k in cam["distortion"]):
            raise SystemExit(f"{path}: camera {cam['name']} has distortion; the observations are ideal pixels")
        k = np.array([[cam["fx"], 0.0, cam["cx"]], [0.0, cam["fy"], cam["cy"]], [0.0, 0.0, 1.0]])
        rt = np.hstack([np.array(cam["rotation"], dtype=float), np.array(cam["translation"], dtype=float)[:, None]])
        projections.append(k @ rt)
    return np.stack(projections)  # (N, 3, 4)


def dlt_batched(projections, uv):
    """projections (N,3,4), uv (M,N,2) -> (M,3)."""
    m, n, _ = uv.shape
    a = uv[:, :, :, None] * projections[None, :, 2:3, :] - projections[None, :, 0:2, :]  # (M,N,2,4)
    a = a.reshape(m, 2 * n, 4)
    _, _, vt = np.linalg.svd(a)
    x = vt[:, -1, :]
    return x[:, :3] / x[:, 3:4]


def dlt_one(projections, uv):
    """projections (N,3,4), uv (N,2) -> (3,)."""
    a = (uv[:, :, None] * projections[:, 2:3, :] - projections[:, 0:2, :]).reshape(-1, 4)
    _, _, vt = np.linalg.svd(a)
    return vt[-1, :3] / vt[-1, 3]


def time_calls(fn, min_reps, min_seconds, warmup=2):
    for _ in range(warmup):
        fn()
    samples = []
    start = time.perf_counter()
    while len(samples) < min_reps or time.perf_counter() - start < min_seconds:
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return np.array(samples)


def quantile(samples, q):  # nearest rank, as the C++ benches
    s = np.sort(samples)
    k = max(1, int(np.ceil(q * len(s))))
    return s[min(len(s), k) - 1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", help="folder written by irmocap_bench_triangulate --export")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    folder = pathlib.Path(args.dir)
    seconds = 0.3 if args.quick else 1.5
    loop_points = 500

    print(f"numpy {np.__version__}: batched DLT (np.linalg.svd over all points at once), "
          f"and a per-point Python loop over the first {loop_points} points.\n")
    print("| cameras | points | numpy batched DLT median / p90 (us/point) | numpy per-point loop median (us/point) "
          "| 3D RMS error (mm) |")
    print("|---:|---:|---:|---:|---:|")
    for n in (2, 4, 8):
        rig_path, obs_path = folder / f"rig_{n}.toml", folder / f"obs_{n}.csv"
        if not rig_path.exists():
            continue
        projections = load_projections(rig_path)
        data = np.loadtxt(obs_path, delimiter=",", skiprows=1)
        truth = data[:, :3]
        uv = np.ascontiguousarray(data[:, 3:].reshape(len(data), n, 2))
        m = len(data)

        batched = time_calls(lambda: dlt_batched(projections, uv), 5, seconds) / m * 1e6
        sub = uv[:loop_points]
        looped = time_calls(lambda: [dlt_one(projections, p) for p in sub], 3, seconds / 3) / len(sub) * 1e6
        points = dlt_batched(projections, uv)
        rms = float(np.sqrt(np.mean(np.sum((points - truth) ** 2, axis=1))))
        print(f"| {n} | {m} | {quantile(batched, 0.5):.3f} / {quantile(batched, 0.9):.3f} | "
              f"{quantile(looped, 0.5):.2f} | {rms:.3f} |", flush=True)


if __name__ == "__main__":
    main()
