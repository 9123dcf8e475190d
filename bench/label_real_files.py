#!/usr/bin/env python3
"""`irmocap label` on real lab files (issue 20, item 4): what it feeds, how fast, how much it fits,
and how well it follows the props the file names.

For each trial: `irmocap teach --markerset plug-in-gait` (from its static trial, or from the
trial's own frame 0 where there is none), then `irmocap label TRIAL --out labelled.c3d`, both
in this process through click's runner (run the script once with the tree before the change on
PYTHONPATH, once with the tree after). From the summary: markers fed per frame (max), skeleton
fitted %; ms per frame is the `label` command's wall time (reading, props, skeleton, writing; the
best of 3 runs) over the trial's frames. From the labelled C3D,
read with ezc3d against the trial's own labels: per prop marker, the share of the frames the file
sees it in which the output has it within 5 mm (a rigid prop's marker where its pose puts it).

  PYTHONPATH=python python3 bench/label_real_files.py [--data ../shared/data/real]
"""
import argparse
import pathlib
import tempfile
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parent.parent
# trial, the static to teach from (None: the trial's frame 0), the props' markers in the file
TRIALS = [
    ("hockey_ti003.c3d", None, {"Stick": [f"Stick {i}" for i in range(1, 7)], "Puck": ["Puck"]}),
    ("hockey_wrist_shot_009.c3d", None,
     {"Stick": [f"Stick:{i}" for i in range(1, 11)], "Puck": ["Puck:Puck1", "Puck:Puck2"]}),
    ("PiG_Motion-FlatFoot-One.c3d", "PiG_Calibration-FlatFoot-One.c3d", {}),
]


def points_of(path: pathlib.Path) -> dict:
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    labels = [label.strip() for label in c3d["parameters"]["POINT"]["LABELS"]["value"]]
    data = np.transpose(c3d["data"]["points"][:3], (2, 1, 0)).astype(float)
    residuals = c3d["data"]["meta_points"]["residuals"][0].T
    data[(residuals < 0) | np.all(data == 0.0, axis=2)] = np.nan
    return {label: data[:, i] for i, label in enumerate(labels)}


def row(output: str, name: str) -> str:
    for line in output.splitlines():
        if line.strip().startswith(name):
            return line.split(name, 1)[1].strip(" │|")
    return "-"


def cli(*args) -> str:
    from click.testing import CliRunner

    from irmocap.cli import main as irmocap_main

    result = CliRunner().invoke(irmocap_main, [str(a) for a in args], prog_name="irmocap", terminal_width=200)
    if result.exit_code not in (0, 3):
        raise SystemExit(f"{' '.join(map(str, args))}: exit {result.exit_code}\n{result.output}")
    return result.output


def prop_share(truth: dict, ours: dict, prop: str, names: list[str]) -> float:
    """Frames (of those the file sees the marker in) whose output has it within 5 mm, all markers pooled."""
    right = seen = 0
    for name in names:
        label = f"{prop}:{name.split(':')[-1]}"
        visible = np.isfinite(truth[name][:, 0])
        seen += int(visible.sum())
        if label in ours:
            right += int(np.sum(np.linalg.norm(ours[label] - truth[name], axis=1)[visible] < 5.0))
    return 100.0 * right / max(seen, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=pathlib.Path, default=REPO.parent / "shared/data/real")
    args = parser.parse_args()
    print("| trial | points in the file | markers fed per frame (max) | ms per frame | skeleton fitted | props followed |")
    print("|---|---|---|---|---|---|")
    for trial, static, props in TRIALS:
        with tempfile.TemporaryDirectory() as tmp:
            tmp = pathlib.Path(tmp)
            models, mocap, out = tmp / "models.toml", tmp / "subject.mocap", tmp / "labelled.c3d"
            source = args.data / (static or trial)
            frame = [] if static else ["--frame", 0]
            cli("teach", source, "--markerset", "plug-in-gait", *frame, "--models", models, "--mocap", mocap)
            took_s = []
            for _ in range(3):
                out.unlink(missing_ok=True)
                started = time.perf_counter()
                output = cli("label", args.data / trial, "--models", models, "--mocap", mocap, "--out", out)
                took_s.append(time.perf_counter() - started)
            truth, ours = points_of(args.data / trial), points_of(out)
            frames = len(next(iter(truth.values())))
            followed = ", ".join(f"{p} {prop_share(truth, ours, p, names):.1f} %" for p, names in props.items())
            fed = row(output, "markers fed per frame (max)")
            fed = fed if fed != "-" else row(output, "markers per frame (max)")  # the summary's name before
            print(f"| {trial} | {len(truth)} | {fed} | "
                  f"{1000.0 * min(took_s) / frames:.2f} | {row(output, 'skeleton fitted')} | {followed or '-'} |")


if __name__ == "__main__":
    main()
