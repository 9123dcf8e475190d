#!/usr/bin/env python3
"""Bundle adjustment: irmocap (Ceres) vs aniposelib (scipy least_squares) on the same problem.

Issue: "4 cameras x 300 frames, time and final error side by side with aniposelib's bundle
adjustment (same 2D observations and the same initial guess): ours >= 10x faster with equal or
lower error."

Problem (identical for every row):
  * rig: irmocap.ring_rig(4, focal_px=1000, radius_mm=1800, height_mm=1600), VGA, no distortion;
  * observations: every wand-end centroid of irmocap.simulate_wand_session(300 frames, 500 mm wand,
    noise 0.1 px, seed 1), each blob paired with the wand end whose true projection is nearest;
    points seen by fewer than 2 cameras are left out;
  * initial guess: cameras 1-3 rotated by 1 degree about a random axis (about their own centre) and
    moved 20 mm in a random direction (numpy seed 7); camera 0 exact; points triangulated (linear
    DLT) with that perturbed rig.
  * intrinsics fixed in both (aniposelib only_extrinsics=True, irmocap refine_intrinsics=False);
    plain least squares in both (aniposelib loss='linear'; irmocap huber_px=1e6, i.e. never
    reached). Gauges differ: irmocap holds camera 0's pose and camera 1's distance, aniposelib
    leaves all cameras free (scipy's trf/lsmr copes with the rank deficiency).

Reported per row: wall time of the call (time.perf_counter, median over repeats after one
warm-up), final reprojection RMS computed here the same way for all rows from the returned cameras
and points (RMS of the 2D error length over all observations), and the camera-centre error against
the truth after a similarity (Umeyama) alignment of the four centres.

With --intrinsics (issue 19: "16 cameras x 1000 samples with intrinsics refined in <= 10 s"): the same
kind of data, ring_rig(16) and 1000 wand frames by default (--cameras, --frames), every camera's focal
length 10 % off (alternately long and short) in the initial guess besides the pose perturbation, and the
intrinsics refined in both: irmocap `bundle_adjust(refine_intrinsics=True)` (focal length with the aspect
held, principal point, k1, k2) and aniposelib `bundle_adjust(only_extrinsics=False)` with extra_dist=True
(focal length, k1, k2; it holds the principal point). Plus irmocap's whole `calibrate_wand(intrinsics=
'refine')` from the recording (initialization from scratch, association, staged adjustment, report) with
the nominal intrinsics (focal 10 % off, principal point at the image centre, no distortion). Each timed
once after a warm-up of irmocap (aniposelib's first call includes its numba/jax compilation: it is run twice
and the second call is reported).

Needs aniposelib (pip install -r bench/requirements.txt). Prints markdown; about 15 s on a 2-core machine (--quick: a few seconds).
  python3 bench/calibration_vs_aniposelib.py [--quick]
  python3 bench/calibration_vs_aniposelib.py --intrinsics [--cameras 16 --frames 1000]
"""
import argparse
import os
import statistics
import sys
import time
import types

import numpy as np

try:
    import aniposelib
    import aniposelib.cameras as acameras
    import cv2
except ImportError as e:  # pragma: no cover
    sys.exit(f"calibration_vs_aniposelib.py needs aniposelib ({e}); install it with "
             f"`pip install -r bench/requirements.txt` (benchmark-only dependency)")

import irmocap

NUM_CAMERAS = 4
NUM_FRAMES = 300
WAND_MM = 500.0
NOISE_PX = 0.1
PERTURB_DEG = 1.0
PERTURB_MM = 20.0
PERTURB_SEED = 7


# ----------------------------------------------------------------------------- geometry helpers

def rotation_about(axis, angle_rad):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * k + (1 - np.cos(angle_rad)) * (k @ k)


def intrinsic_matrix(model):
    return np.array([[model.fx, 0.0, model.cx], [0.0, model.fy, model.cy], [0.0, 0.0, 1.0]])


def project(K, R, t, points):
    """Pinhole projection (every model here has zero distortion; checked in build_problem)."""
    x = points @ R.T + t
    uv = x[:, :2] / x[:, 2:3]
    return uv @ K[:2, :2].T + K[:2, 2]


def reprojection_rms(Ks, Rs, ts, points, cam_of, pt_of, pixels):
    err = np.empty(len(cam_of))
    for c in range(len(Ks)):
        sel = cam_of == c
        err[sel] = np.linalg.norm(project(Ks[c], Rs[c], ts[c], points[pt_of[sel]]) - pixels[sel], axis=1)
    return float(np.sqrt(np.mean(err ** 2)))


def umeyama_residual(src, dst):
    """Similarity s, R, t minimising |s R src + t - dst|; returns (RMS and max residual in mm, s)."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    u, d, vt = np.linalg.svd(b.T @ a / len(src))
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1
    R = u @ sign @ vt
    s = np.trace(np.diag(d) @ sign) / (a ** 2).sum(1).mean()
    res = np.linalg.norm((s * a @ R.T) - b, axis=1)
    return float(np.sqrt(np.mean(res ** 2))), float(res.max()), float(s)


def triangulate_dlt(Ks, Rs, ts, cam_of, pt_of, pixels, num_points):
    X = np.zeros((num_points, 3))
    Ps = [np.hstack([R, t[:, None]]) for R, t in zip(Rs, ts)]  # normalised cameras
    Kinv = [np.linalg.inv(K) for K in Ks]
    order = np.argsort(pt_of, kind="stable")
    bounds = np.searchsorted(pt_of[order], np.arange(num_points + 1))
    for p in range(num_points):
        rows = []
        for i in order[bounds[p]:bounds[p + 1]]:
            c = cam_of[i]
            x = Kinv[c] @ np.array([pixels[i, 0], pixels[i, 1], 1.0])
            rows.append(x[0] * Ps[c][2] - Ps[c][0])
            rows.append(x[1] * Ps[c][2] - Ps[c][1])
        _, _, vt = np.linalg.svd(np.array(rows))
        X[p] = vt[-1, :3] / vt[-1, 3]
    return X


# ----------------------------------------------------------------------------- the problem

def build_problem():
    rig = irmocap.ring_rig(NUM_CAMERAS, focal_px=1000.0, radius_mm=1800.0, height_mm=1600.0)
    cams = list(rig.cameras)
    for c in cams:
        assert not np.any(np.asarray(c.model.distortion)), "this benchmark assumes zero distortion"
    recording, truth = irmocap.simulate_wand_session(
        rig, volume_half_size_mm=(500, 500, 400), num_frames=NUM_FRAMES, noise_px=NOISE_PX,
        wand_length_mm=WAND_MM, seed=1)
    cam_of, pt_of, pixels = [], [], []
    worst_pairing = 0.0
    for f in range(NUM_FRAMES):
        for c, cam in enumerate(cams):
            blobs = np.asarray(recording.blobs[f][c], float).reshape(-1, 2)
            if len(blobs) == 0:
                continue
            proj = np.asarray(cam.project(truth[f]))  # (2 ends, 2)
            d = np.linalg.norm(blobs[:, None, :] - proj[None, :, :], axis=2)  # (K blobs, 2 ends)
            if len(blobs) == 2:
                ends = [0, 1] if d[0, 0] + d[1, 1] <= d[0, 1] + d[1, 0] else [1, 0]
            elif len(blobs) == 1:
                ends = [int(np.argmin(d[0]))]
            else:
                raise RuntimeError(f"frame {f} camera {c}: {len(blobs)} blobs")
            for k, e in enumerate(ends):
                worst_pairing = max(worst_pairing, d[k, e])
                cam_of.append(c)
                pt_of.append(2 * f + e)
                pixels.append(blobs[k])
    cam_of, pt_of, pixels = np.array(cam_of, np.int64), np.array(pt_of, np.int64), np.array(pixels)
    assert worst_pairing < 2.0, f"blob/end pairing looks wrong ({worst_pairing:.2f} px)"
    # Keep points seen by >= 2 cameras, renumber them 0..N-1.
    views = np.bincount(pt_of, minlength=2 * NUM_FRAMES)
    keep = views >= 2
    new_index = np.full(2 * NUM_FRAMES, -1)
    new_index[keep] = np.arange(keep.sum())
    sel = keep[pt_of]
    cam_of, pt_of, pixels = cam_of[sel], new_index[pt_of[sel]], pixels[sel]
    original_point = np.flatnonzero(keep)  # new index -> 2 * frame + end
    truth_points = truth.reshape(-1, 3)[original_point]
    # Wand-length terms for frames whose both ends were kept.
    lengths = [(new_index[2 * f], new_index[2 * f + 1], WAND_MM)
               for f in range(NUM_FRAMES) if keep[2 * f] and keep[2 * f + 1]]

    Ks = [intrinsic_matrix(c.model) for c in cams]
    R_true = [np.asarray(c.rotation, float) for c in cams]
    t_true = [np.asarray(c.translation, float) for c in cams]
    centers_true = np.array([np.asarray(c.center, float) for c in cams])

    # Initial guess: cameras 1.. rotated 1 degree about a random axis and moved 20 mm.
    rng = np.random.default_rng(PERTURB_SEED)
    R0, t0 = [R_true[0].copy()], [t_true[0].copy()]
    for c in range(1, NUM_CAMERAS):
        axis = rng.normal(size=3)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        R = rotation_about(axis, np.radians(PERTURB_DEG)) @ R_true[c]
        center = centers_true[c] + PERTURB_MM * direction
        R0.append(R)
        t0.append(-R @ center)
    X0 = triangulate_dlt(Ks, R0, t0, cam_of, pt_of, pixels, len(original_point))
    return types.SimpleNamespace(
        cams=cams, Ks=Ks, R_true=R_true, t_true=t_true, centers_true=centers_true,
        R0=R0, t0=t0, X0=X0, cam_of=cam_of, pt_of=pt_of, pixels=pixels, truth_points=truth_points,
        lengths=np.array(lengths, float), num_frames_both=len(lengths))


def evaluate(prob, Rs, ts, points):
    rms = reprojection_rms(prob.Ks, Rs, ts, points, prob.cam_of, prob.pt_of, prob.pixels)
    centers = np.array([-R.T @ t for R, t in zip(Rs, ts)])
    c_rms, c_max, scale = umeyama_residual(centers, prob.centers_true)
    return rms, c_rms, c_max, scale


# ----------------------------------------------------------------------------- the solvers

def run_irmocap(prob, lengths, huber_px):
    cams = [irmocap.Camera(c.name, c.model, R, t) for c, R, t in zip(prob.cams, prob.R0, prob.t0)]
    X0 = prob.X0.copy()
    c_start, t_start = time.process_time(), time.perf_counter()
    out_cams, points, summary = irmocap.bundle_adjust(
        cams, X0, prob.cam_of, prob.pt_of, prob.pixels, lengths, fixed_camera=0,
        refine_intrinsics=False, huber_px=huber_px, max_iterations=100)
    elapsed, cpu = time.perf_counter() - t_start, time.process_time() - c_start
    Rs = [np.asarray(c.rotation, float) for c in out_cams]
    ts = [np.asarray(c.translation, float) for c in out_cams]
    info = f"{summary.iterations} iterations, converged={summary.converged}"
    return elapsed, Rs, ts, np.asarray(points, float), info, None, cpu


class _TimedOptimize:
    """Stands in for aniposelib.cameras.optimize: times scipy's least_squares and keeps its result
    (aniposelib's bundle_adjust() sets the cameras but does not return the refined points)."""

    def __init__(self, real):
        self.real = real
        self.result = None
        self.elapsed = None

    def least_squares(self, *args, **kwargs):
        t_start = time.perf_counter()
        self.result = self.real.least_squares(*args, **kwargs)
        self.elapsed = time.perf_counter() - t_start
        return self.result


def run_aniposelib(prob, ftol):
    acams = []
    for c, K, R, t in zip(prob.cams, prob.Ks, prob.R0, prob.t0):
        rvec, _ = cv2.Rodrigues(R)
        acams.append(acameras.Camera(matrix=K, dist=np.zeros(5), size=(c.model.width, c.model.height),
                                     rvec=rvec.ravel(), tvec=t, name=c.name))
    group = acameras.CameraGroup(acams)
    n = len(prob.X0)
    p2ds = np.full((NUM_CAMERAS, n, 2), np.nan)
    p2ds[prob.cam_of, prob.pt_of] = prob.pixels
    x0 = np.hstack([cam.get_params(only_extrinsics=True) for cam in acams] + [prob.X0.ravel()])
    timed = _TimedOptimize(acameras.optimize)
    acameras.optimize = timed
    try:
        c_start, t_start = time.process_time(), time.perf_counter()
        group.bundle_adjust(p2ds, loss="linear", ftol=ftol, max_nfev=1000, start_params=x0,
                            only_extrinsics=True, verbose=False)
        elapsed, cpu = time.perf_counter() - t_start, time.process_time() - c_start
    finally:
        acameras.optimize = timed.real
    opt = timed.result
    Rs, ts = [], []
    for i in range(NUM_CAMERAS):
        p = opt.x[6 * i: 6 * i + 6]
        Rs.append(cv2.Rodrigues(p[:3].reshape(3, 1))[0])
        ts.append(p[3:6].copy())
    points = opt.x[6 * NUM_CAMERAS: 6 * NUM_CAMERAS + 3 * n].reshape(n, 3)
    info = f"{opt.nfev} evaluations, status {opt.status}"
    return elapsed, Rs, ts, points, info, timed.elapsed, cpu


FOCAL_ERROR = 0.10


def nominal(model, factor):
    """The lens' nominal intrinsics: focal length off by `factor`, principal point at the centre, no distortion."""
    return irmocap.CameraModel(model.width, model.height, model.fx * factor, model.fy * factor,
                               0.5 * (model.width - 1), 0.5 * (model.height - 1))


def main_intrinsics(args):
    global NUM_CAMERAS, NUM_FRAMES
    NUM_CAMERAS, NUM_FRAMES = args.cameras, args.frames
    load_before = os.getloadavg()
    t_all = time.perf_counter()
    prob = build_problem()
    factors = [1.0 + FOCAL_ERROR if c % 2 == 0 else 1.0 - FOCAL_ERROR for c in range(NUM_CAMERAS)]
    start_models = [irmocap.CameraModel(c.model.width, c.model.height, c.model.fx * f, c.model.fy * f,
                                        c.model.cx, c.model.cy) for c, f in zip(prob.cams, factors)]
    Ks0 = [intrinsic_matrix(m) for m in start_models]
    X0 = triangulate_dlt(Ks0, prob.R0, prob.t0, prob.cam_of, prob.pt_of, prob.pixels, len(prob.X0))
    rows = []

    def focal_error(fs):
        return max(abs(f / c.model.fx - 1.0) for f, c in zip(fs, prob.cams))

    def add_row(label, elapsed, Ks, Rs, ts, points, info):
        rms = reprojection_rms(Ks, Rs, ts, points, prob.cam_of, prob.pt_of, prob.pixels) if points is not None else None
        centers = np.array([-R.T @ t for R, t in zip(Rs, ts)])
        c_rms, c_max, scale = umeyama_residual(centers, prob.centers_true)
        rows.append((label, elapsed, rms, c_rms, c_max, scale, focal_error([K[0, 0] for K in Ks]), info))

    add_row("initial guess (both)", None, Ks0, prob.R0, prob.t0, X0, "")

    def run_ours():
        cams = [irmocap.Camera(c.name, m, R, t) for c, m, R, t in zip(prob.cams, start_models, prob.R0, prob.t0)]
        t0 = time.perf_counter()
        out, points, summary = irmocap.bundle_adjust(cams, X0.copy(), prob.cam_of, prob.pt_of, prob.pixels,
                                                     prob.lengths, fixed_camera=0, refine_intrinsics=True,
                                                     huber_px=1e6, max_iterations=100)
        return time.perf_counter() - t0, out, np.asarray(points, float), summary

    run_ours()  # warm-up
    elapsed, out, points, summary = run_ours()
    # Distortion is refined too: the error is measured with each row's own model (projection with k1 k2).
    add_row(f"irmocap `bundle_adjust`, intrinsics refined, + {len(prob.lengths)} wand lengths", elapsed,
            [intrinsic_matrix(c.model) for c in out], [np.asarray(c.rotation) for c in out],
            [np.asarray(c.translation) for c in out], None,
            f"{summary.iterations} iterations, converged={summary.converged}, final RMS {summary.final_rms_px:.5f} px "
            f"(with its k1 k2: max |k1| {max(abs(c.model.distortion[0]) for c in out):.1e})")

    def run_anipose():
        acams = []
        for c, K, R, t in zip(prob.cams, Ks0, prob.R0, prob.t0):
            rvec, _ = cv2.Rodrigues(R)
            acams.append(acameras.Camera(matrix=K, dist=np.zeros(5), size=(c.model.width, c.model.height),
                                         rvec=rvec.ravel(), tvec=t, name=c.name, extra_dist=True))
        group = acameras.CameraGroup(acams)
        n = len(X0)
        p2ds = np.full((NUM_CAMERAS, n, 2), np.nan)
        p2ds[prob.cam_of, prob.pt_of] = prob.pixels
        x0 = np.hstack([cam.get_params() for cam in acams] + [X0.ravel()])
        timed = _TimedOptimize(acameras.optimize)
        acameras.optimize = timed
        try:
            t0 = time.perf_counter()
            group.bundle_adjust(p2ds, loss="linear", ftol=1e-4, max_nfev=1000, start_params=x0, only_extrinsics=False,
                                verbose=False)
            elapsed = time.perf_counter() - t0
        finally:
            acameras.optimize = timed.real
        return elapsed, acams, timed

    if not args.no_aniposelib:
        run_anipose()  # first call: numba / jax compilation
        elapsed, acams, timed = run_anipose()
        add_row("aniposelib `bundle_adjust(only_extrinsics=False)`, extra_dist, defaults (ftol=1e-4)", elapsed,
                [np.asarray(c.get_camera_matrix()) for c in acams],
                [cv2.Rodrigues(np.asarray(c.get_rotation()))[0] for c in acams],
                [np.asarray(c.get_translation()) for c in acams], None,
                f"{timed.result.nfev} evaluations, status {timed.result.status}; scipy least_squares alone "
                f"{timed.elapsed:.2f} s")

    # The whole calibration from the recording, with the nominal intrinsics.
    rig = irmocap.ring_rig(NUM_CAMERAS, focal_px=1000.0, radius_mm=1800.0, height_mm=1600.0)
    recording, _ = irmocap.simulate_wand_session(rig, volume_half_size_mm=(500, 500, 400), num_frames=NUM_FRAMES,
                                                  noise_px=NOISE_PX, wand_length_mm=WAND_MM, seed=1)
    blobs = recording.blobs
    nominal_models = [nominal(m, f) for m, f in zip(recording.intrinsics, factors)]
    nominal_recording = irmocap.WandRecording(list(recording.camera_names), nominal_models, blobs, WAND_MM)
    options = irmocap.WandCalibrationOptions()
    options.intrinsics = "refine"
    t0 = time.perf_counter()
    result = irmocap.calibrate_wand(nominal_recording, options)
    elapsed = time.perf_counter() - t0
    cams = list(result.rig.cameras)
    # Compared after a similarity alignment of the centres (the rig is in camera 0's frame).
    add_row("irmocap `calibrate_wand(intrinsics='refine')`, whole calibration from nominal intrinsics", elapsed,
            [intrinsic_matrix(c.model) for c in cams], [np.asarray(c.rotation) for c in cams],
            [np.asarray(c.translation) for c in cams], None,
            f"status {result.report.status}, {result.report.frames_used} frames used, final RMS "
            f"{result.report.adjustment.final_rms_px:.4f} px, wand RMS error {result.report.wand.rms_error_mm:.3f} mm")
    load_after = os.getloadavg()
    print(f"Intrinsics refined: {NUM_CAMERAS} VGA cameras (f = 1000 px, ring r = 1.8 m), {NUM_FRAMES} wand frames, "
          f"noise {NOISE_PX} px; {len(prob.X0)} points, {len(prob.cam_of)} observations; initial guess: focal lengths "
          f"{FOCAL_ERROR:.0%} off (alternately), cameras 1-{NUM_CAMERAS - 1} rotated {PERTURB_DEG:g} deg and moved "
          f"{PERTURB_MM:g} mm, points triangulated with that rig. Load average {load_before[0]:.2f} before, "
          f"{load_after[0]:.2f} after; total {time.perf_counter() - t_all:.0f} s.")
    print()
    print("| solver | wall (s) | camera-centre error RMS / max (mm) | scale | worst focal error | solver report |")
    print("|---|---:|---:|---:|---:|---|")
    for label, t, rms, c_rms, c_max, scale, ferr, info in rows:
        print(f"| {label} | {'' if t is None else f'{t:.2f}'} | {c_rms:.3f} / {c_max:.3f} | {scale:.5f} | "
              f"{100 * ferr:.3f} % | {info} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke test)")
    parser.add_argument("--intrinsics", action="store_true", help="intrinsics refined (issue 19), see above")
    parser.add_argument("--cameras", type=int, default=16, help="with --intrinsics")
    parser.add_argument("--frames", type=int, default=1000, help="with --intrinsics")
    parser.add_argument("--no-aniposelib", action="store_true", help="with --intrinsics: irmocap rows only")
    args = parser.parse_args()
    if args.intrinsics:
        return main_intrinsics(args)
    rounds = 1 if args.quick else 7
    t_all = time.perf_counter()
    load_before = os.getloadavg()

    prob = build_problem()
    rows = []  # (label, wall median s, wall range, least_squares median s, CPU median s, rms, c_rms, c_max, scale, info)

    rms, c_rms, c_max, scale = evaluate(prob, prob.R0, prob.t0, prob.X0)
    rows.append(("initial guess (both)", None, "", None, None, rms, c_rms, c_max, scale, ""))
    rms, c_rms, c_max, scale = evaluate(prob, prob.R_true, prob.t_true, prob.truth_points)
    rows.append(("truth (reference)", None, "", None, None, rms, c_rms, c_max, scale, ""))

    configs = [  # (label, function, calls per round)
        ("irmocap `bundle_adjust`, least squares (huber_px=1e6)", lambda: run_irmocap(prob, None, 1e6), 3),
        ("irmocap `bundle_adjust`, default Huber 1 px", lambda: run_irmocap(prob, None, 1.0), 3),
        (f"irmocap + {len(prob.lengths)} wand lengths (500 mm), least squares",
         lambda: run_irmocap(prob, prob.lengths, 1e6), 3),
        ("aniposelib `bundle_adjust`, defaults (ftol=1e-4)", lambda: run_aniposelib(prob, 1e-4), 1),
        ("aniposelib `bundle_adjust`, ftol=1e-10", lambda: run_aniposelib(prob, 1e-10), 1),
    ]
    for _, fn, _ in configs:
        fn()  # warm-up (numba/jax compilation in aniposelib, first-touch in both)
    # Rounds in which every configuration takes its turn, so that load from elsewhere on the
    # machine falls on all of them alike.
    runs = [[] for _ in configs]
    for _ in range(rounds):
        for k, (_, fn, per_round) in enumerate(configs):
            runs[k].extend(fn() for _ in range(per_round))
    for (label, _, _), rs in zip(configs, runs):
        times = [r[0] for r in rs]
        _, Rs, ts, points, info = rs[-1][:5]
        rms, c_rms, c_max, scale = evaluate(prob, Rs, ts, points)
        ls = statistics.median(r[5] for r in rs) if rs[-1][5] is not None else None
        rows.append((label, statistics.median(times), f"{min(times) * 1e3:.1f}-{max(times) * 1e3:.1f}", ls,
                     statistics.median(r[6] for r in rs), rms, c_rms, c_max, scale, info))
    load_after = os.getloadavg()

    n_obs, n_pts = len(prob.cam_of), len(prob.X0)
    print(f"Bundle adjustment: {NUM_CAMERAS} VGA cameras (f = 1000 px, ring r = 1.8 m), {NUM_FRAMES} wand frames, "
          f"noise {NOISE_PX} px; {n_pts} points (wand ends seen by >= 2 cameras), {n_obs} observations; "
          f"initial guess: cameras 1-{NUM_CAMERAS - 1} rotated {PERTURB_DEG:g} deg and moved {PERTURB_MM:g} mm "
          f"(seed {PERTURB_SEED}), points triangulated with that rig. Intrinsics fixed in all rows. "
          f"irmocap {getattr(irmocap, '__version__', '?')} (Ceres, 1 thread), aniposelib {aniposelib.__version__} "
          f"(scipy least_squares trf/lsmr, x_scale='jac'). Time: median over {rounds} rounds x "
          f"{configs[0][2]} (irmocap) / x {configs[-1][2]} (aniposelib) calls after one warm-up, configurations "
          f"taking turns; load average {load_before[0]:.2f} before, {load_after[0]:.2f} after.")
    print()
    print("| solver | wall median (ms) | wall min-max (ms) | CPU median (ms) | of which scipy least_squares, wall (ms) "
          "| final RMS (px) | camera-centre error RMS / max (mm) | scale | solver report |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for label, t, rng, ls, cpu, rms, c_rms, c_max, scale, info in rows:
        fmt = lambda v: f"{v * 1e3:.1f}" if v is not None else ""
        print(f"| {label} | {fmt(t)} | {rng} | {fmt(cpu)} | {fmt(ls)} | {rms:.5f} | {c_rms:.3f} / {c_max:.3f} "
              f"| {scale:.5f} | {info} |")
    print()
    ref = rows[2]
    for r in rows[5:]:
        verdict = "meets" if r[1] / ref[1] >= 10 and ref[5] <= r[5] * (1 + 1e-4) else "does NOT meet"
        print(f"- {r[0]}: **{r[1] / ref[1]:.1f}x** the wall time of irmocap least squares "
              f"(CPU {r[4] / ref[4]:.1f}x; scipy least_squares alone {r[3] / ref[1]:.1f}x); final RMS "
              f"{r[5]:.6f} px vs irmocap {ref[5]:.6f} px: {verdict} the issue's target (>= 10x faster, "
              f"equal or lower error).")
    print()
    print("Final RMS: over all observations, of the 2D error length, computed by this script for every row "
          "from the returned cameras and points (aniposelib's refined points are taken from scipy's result; its "
          "`bundle_adjust` returns only a mean error). Camera-centre error: the four estimated centres aligned to "
          "the true ones by a similarity (Umeyama), residual RMS / max; scale = that similarity's scale factor "
          "(1 = metric). The aniposelib call also triangulates twice with jax (start and end) and builds the "
          "Jacobian sparsity with a dok_matrix; 'of which scipy least_squares' is the solver alone. "
          f"Total run {time.perf_counter() - t_all:.0f} s.")

if __name__ == "__main__":
    main()
