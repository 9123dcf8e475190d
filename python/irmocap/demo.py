"""Demo: replay a built-in sample session end to end and print per-frame 3D markers and timings.

    python -m irmocap.demo [--cameras 2] [--every 10] [--session DIR] [--actor]

The sample session is rendered by the simulator from a real Vicon walking trial (BTKData,
see irmocap/data/README.md) as seen by the thesis' two VGA cameras, then replayed through the
pipeline (detect -> reconstruct) exactly as a recorded session would be.

With --actor it is instead the simulator's actor in the thesis' suit (cap, vest, limb bands)
walking in front of the same cameras, with its rigid models (models.toml) and its MoCap
configuration (actor.mocap) written beside the take, and replayed with model recognition and
the skeleton: everything `irmocap ui` and `irmocap export --out walk.bvh` need.

With --wand it renders the calibration takes (a wand wave, an L-frame, an empty volume with
reflections, each with the rig a user starts from) and with --tpose a T-pose of the actor to teach
from; both print the commands that use them (irmocap.sample_takes).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import _core, sample_takes, simulate


def _match_errors(confirmed: np.ndarray, truth: np.ndarray, max_mm: float = 5.0) -> np.ndarray:
    """Distance of each confirmed 3D marker to the nearest true marker (those within max_mm)."""
    valid = truth[np.all(np.isfinite(truth), axis=1)]
    if confirmed.size == 0 or valid.size == 0:
        return np.empty(0)
    d = np.linalg.norm(confirmed[:, None, :] - valid[None, :, :], axis=2).min(axis=1)
    return d[d <= max_mm]


ACTOR_FPS = 120.0
ACTOR_FRAMES = 216  # 1.8 s of walking: the stride the thesis pair sees whole


def run(cameras: int, every: int, session: Path | None, out=sys.stdout, actor: bool = False) -> int:
    replay = _run_actor if actor else _run
    if session is None:
        with tempfile.TemporaryDirectory(prefix="irmocap-demo-") as work:
            return replay(cameras, every, Path(work) / f"{'actor' if actor else 'walk'}_{cameras}cam", out)
    return replay(cameras, every, session, out)


def _refuse_existing(folder: Path, what: str) -> None:
    if folder.exists() and any(folder.iterdir()):
        raise ValueError(f"{folder} exists and is not empty: give --session a new folder for the {what}")


def render_calibration(folder: Path, cameras: int = 4, out=sys.stdout) -> int:
    """`irmocap demo --wand`: the calibration takes and the commands that calibrate from them."""
    _refuse_existing(folder, "calibration takes")
    print(f"rendering the calibration takes ({cameras} VGA cameras in a ring) into {folder} ...", file=out)
    t0 = time.perf_counter()
    takes = sample_takes.render_calibration_takes(folder, cameras)
    print(f"  rendered in {time.perf_counter() - t0:.1f} s:", file=out)
    print(f"  {takes['wand']}    a {sample_takes.WAND_MM:.0f} mm wand waved through the volume "
          f"({sample_takes.WAND_FRAMES} frames)", file=out)
    print(f"  {takes['lframe']}  an L-frame on the floor (markers {sample_takes.LFRAME_MARKER_HEIGHT_MM:.0f} mm "
          "above it)", file=out)
    print(f"  {takes['empty']}   the empty volume with static reflections (for the mask)", file=out)
    print(f"  each take's rig.toml is the rig measured by hand ({sample_takes.NOMINAL_CENTRE_OFF_MM:.0f} mm, "
          f"{sample_takes.NOMINAL_ROTATION_OFF_DEG:.0f} degrees off); the true one: {takes['truth_rig']}", file=out)
    rig = folder / "rig.toml"
    print("next", file=out)
    print(f"  irmocap calibrate wand {takes['wand']} --wand-mm {sample_takes.WAND_MM:.0f} --out {rig}", file=out)
    print(f"  irmocap calibrate floor {takes['lframe']} --rig {rig} --marker-height-mm "
          f"{sample_takes.LFRAME_MARKER_HEIGHT_MM:.0f}", file=out)
    print(f"  irmocap calibrate check {takes['wand']} --rig {rig} --wand-mm {sample_takes.WAND_MM:.0f}", file=out)
    print(f"  irmocap mask {takes['empty']} --rig {rig} --out {rig} --overwrite", file=out)
    return 0


def render_tpose(folder: Path, out=sys.stdout) -> int:
    """`irmocap demo --tpose`: a T-pose take and the command that teaches the actor from it."""
    _refuse_existing(folder, "T-pose take")
    print(f"rendering the actor in the thesis' suit in a T-pose ({sample_takes.TPOSE_FRAMES} frames, 4 VGA "
          f"cameras) into {folder} ...", file=out)
    t0 = time.perf_counter()
    sample_takes.render_tpose_take(folder)
    print(f"  rendered in {time.perf_counter() - t0:.1f} s", file=out)
    models, mocap = folder.parent / "me" / "models.toml", folder.parent / "me" / "me.mocap"
    print("next: teach the actor's models and limb distances from it, then use them on the actor's walk", file=out)
    print(f"  irmocap teach {folder} --models {models} --mocap {mocap}", file=out)
    print(f"  irmocap demo --actor --session {folder.parent / 'actor'}", file=out)
    print(f"  irmocap replay {folder.parent / 'actor'} --models {models} --mocap {mocap}", file=out)
    return 0


def _run_actor(cameras: int, every: int, folder: Path, out) -> int:
    """The simulated actor in the thesis' suit: render (once), then replay with models and skeleton,
    printing per frame the models found, the skeleton's state and its joints' error."""
    actor = _core.SyntheticActor()
    models, mocap = folder / "models.toml", folder / "actor.mocap"
    if (folder / "session.toml").exists() and not (models.exists() and mocap.exists()):
        raise ValueError(f"{folder} is a session but not the actor demo's (no models.toml and actor.mocap in it): "
                         "give --session a new folder")
    if not (folder / "session.toml").exists():
        print(f"rendering the actor in the thesis' suit walking ({ACTOR_FRAMES / ACTOR_FPS:.1f} s at "
              f"{ACTOR_FPS:.0f} frames/s, {cameras} VGA cameras) into {folder} ...", file=out)
        t0 = time.perf_counter()
        poses = [actor.pose("walking", f / ACTOR_FPS) for f in range(ACTOR_FRAMES)]
        _core.render_session(folder, simulate.thesis_rig(cameras), np.stack([p["markers_mm"] for p in poses]),
                             ACTOR_FPS, marker_names=poses[0]["labels"])
        _core.save_models(models, actor.models())
        actor.config().save(mocap)
        print(f"  rendered in {time.perf_counter() - t0:.1f} s; the actor's rigid models: {models}, "
              f"its MoCap configuration: {mocap}", file=out)

    print(f"replaying {folder} with the models and the skeleton", file=out)
    print(f"{'frame':>5} {'t_ms':>7} {'3D':>4} {'models':>11} {'skeleton':>9} {'joints':>6} {'joint_err_mm':>12} "
          f"{'pipeline_ms':>11}", file=out)
    joint_errors: list[np.ndarray] = []
    pipeline_ms: list[float] = []
    frames = complete = 0
    with _core.Session(source=f"replay:{folder}", models=models, mocap=mocap) as s:
        for fc in s:
            frames += 1
            skeleton = fc.skeleton
            truth = actor.pose("walking", fc.index / ACTOR_FPS)["truth_mm"]
            error = np.linalg.norm(skeleton.positions_mm - truth, axis=1)
            error = error[np.isfinite(error)]
            joint_errors.append(error)
            complete += skeleton.is_complete
            pipeline_ms.append(fc.pipeline_ms)
            if fc.index % every == 0:
                found = ",".join(name for name, match in fc.models.items() if match.found) or "-"
                rms = f"{np.sqrt(np.mean(error**2)):.1f}" if error.size else "-"
                print(f"{fc.index:5d} {fc.timestamps_ns[0] / 1e6:7.1f} {len(fc.markers3d):4d} {found:>11} "
                      f"{fc.skeleton_fit.status:>9} {skeleton.num_set:6d} {rms:>12} {fc.pipeline_ms:11.3f}", file=out)
        stats = s.stats
    all_errors = np.concatenate(joint_errors) if joint_errors else np.empty(0)
    print("", file=out)
    print("summary", file=out)
    print(f"  frames replayed          {frames}", file=out)
    print(f"  complete skeletons       {complete} ({100.0 * complete / max(frames, 1):.0f} %)", file=out)
    if all_errors.size:
        print(f"  joints vs truth          RMS {np.sqrt(np.mean(all_errors**2)):.1f} mm, median "
              f"{np.median(all_errors):.1f} mm over {all_errors.size} joints (the fitter's joint centres against "
              "the simulated body's)", file=out)
    print(f"  pipeline per frame       median {np.median(pipeline_ms):.3f} ms, max {np.max(pipeline_ms):.3f} ms", file=out)
    print(f"  dropped frames           {stats['source_dropped']}", file=out)
    print("next", file=out)
    if activation_hint():
        print(f"  {activation_hint()}", file=out)
    print(f"  irmocap ui {folder} --models {models} --mocap {mocap}", file=out)
    print(f"  irmocap export {folder} --models {models} --mocap {mocap} --out walk.bvh", file=out)
    return 0 if frames > 0 and complete > 0 else 1


def _run(cameras: int, every: int, folder: Path, out) -> int:
    if not (folder / "session.toml").exists():
        print(f"rendering the sample session (real walking trial, {cameras} VGA cameras) into {folder} ...", file=out)
        t0 = time.perf_counter()
        simulate.render_walking_session(folder, num_cameras=cameras)
        print(f"  rendered in {time.perf_counter() - t0:.1f} s", file=out)
    truth = simulate.load_truth(folder) if (folder / "truth").exists() else None

    print(f"replaying {folder}", file=out)
    header = f"{'frame':>5} {'t_ms':>7} {'2D/cam':>9} {'3D ok':>5} {'ghost?':>6} {'err_mm':>7} {'detect_ms':>9} {'recon_ms':>8}"
    print(header, file=out)
    errors: list[np.ndarray] = []
    pipeline_ms: list[float] = []
    frames = 0
    t_start = time.perf_counter()
    # The sample sessions' capture volume: candidates outside it are ghosts geometry rules out.
    with _core.Session(source=f"replay:{folder}", reconstructor=simulate.walking_volume_options()) as s:
        for fc in s:
            frames += 1
            rec = fc.reconstruction
            confirmed = rec["positions"][rec["status"] == _core.MARKER_CONFIRMED]
            ambiguous = int(np.sum(rec["status"] == _core.MARKER_AMBIGUOUS))
            err = _match_errors(confirmed, truth.positions_mm[fc.index]) if truth is not None else np.empty(0)
            errors.append(err)
            pipeline_ms.append(fc.pipeline_ms)
            if fc.index % every == 0:
                counts = "/".join(str(len(m)) for m in fc.markers2d)
                t = fc.timings_ms
                rms = f"{np.sqrt(np.mean(err**2)):.3f}" if err.size else "-"
                print(
                    f"{fc.index:5d} {fc.timestamps_ns[0] / 1e6:7.1f} {counts:>9} {len(confirmed):5d} {ambiguous:6d} "
                    f"{rms:>7} {t.get('detect', 0):9.3f} {t.get('reconstruct', 0):8.3f}",
                    file=out,
                )
        stats = s.stats
    wall = time.perf_counter() - t_start
    all_err = np.concatenate(errors) if errors else np.empty(0)
    print("", file=out)
    print("summary", file=out)
    print(f"  frames replayed          {frames}", file=out)
    print(f"  replay rate              {frames / wall:.0f} frames/s (PNG decoding included)", file=out)
    print(f"  pipeline per frame       median {np.median(pipeline_ms):.3f} ms, max {np.max(pipeline_ms):.3f} ms", file=out)
    if all_err.size:
        print(f"  3D error vs truth        RMS {np.sqrt(np.mean(all_err**2)):.3f} mm over {all_err.size} markers", file=out)
    print(f"  dropped frames           {stats['source_dropped']}", file=out)
    print_next_steps(folder, out)
    return 0 if frames > 0 else 1


def activation_hint() -> str | None:
    """`source .venv/bin/activate` when this Python is a virtual environment's (where `irmocap` is)."""
    if sys.prefix == sys.base_prefix:
        return None
    return f"source {Path(sys.prefix) / 'bin' / 'activate'}"


def print_next_steps(folder: Path, out) -> None:
    """What to try after the plain demo: the command line on a kept session, the studio, the actor."""
    kept = folder if not str(folder).startswith(tempfile.gettempdir() + "/irmocap-demo-") else Path("/tmp/walk")
    print("next (irmocap --help lists every command; the README walks through them all)", file=out)
    hint = activation_hint()
    if hint:
        print(f"  {hint}    # first: puts irmocap on the PATH of this shell", file=out)
    if kept != folder:
        print(f"  irmocap demo --session {kept}    # keep the sample session this time", file=out)
    print(f"  irmocap replay {kept}", file=out)
    print(f"  irmocap ui {kept}    # watch it in the browser", file=out)
    print("  irmocap demo --actor --session /tmp/actor    # an actor with models and a skeleton", file=out)
    print("  irmocap demo --wand --session /tmp/calibration    # calibration takes to calibrate from", file=out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m irmocap.demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cameras", type=int, default=2, help="number of simulated cameras (default 2, the thesis)")
    parser.add_argument("--every", type=int, default=10, help="print every N-th frame (default 10)")
    parser.add_argument("--session", type=Path, default=None,
                        help="replay this session folder instead (rendered there first if it does not exist)")
    parser.add_argument("--actor", action="store_true",
                        help="the simulated actor in the thesis' suit, with its models and MoCap configuration")
    args = parser.parse_args(argv)
    if args.cameras < 2:
        parser.error("--cameras must be at least 2 (3D needs two views)")
    if args.every < 1:
        parser.error("--every must be at least 1")
    try:
        return run(args.cameras, args.every, args.session, actor=args.actor)
    except (ValueError, OSError) as e:
        print(f"irmocap demo: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
