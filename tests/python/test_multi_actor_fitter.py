"""MultiActorFitter (issue 20): several actors in one volume, each with its own models and config.

The real-data test places two walks of different subjects (bench/two_actors_real.py: the second
turned to walk against the first and time-shifted so that they pass, centres 450 or 300 mm apart
at the closest) in one cloud and scores each actor with ../shared/eval/labelling.py's JOINT_TRUTH
rule: within 0.5 points of its figure alone, and no joint or model marker taken from the other,
even where their ankles pass 17 mm apart."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import irmocap

BENCH = Path(__file__).resolve().parents[2] / "bench" / "two_actors_real.py"


def synthetic_pair():
    a = irmocap.SyntheticActor(start_mm=(-1500.0, 0.0, 0.0))
    b = irmocap.SyntheticActor(start_mm=(1500.0, 2000.0, 0.0), heading_deg=180.0)
    return a, b


def test_every_actor_gets_its_fit_with_indices_in_the_callers_rows():
    a, b = synthetic_pair()
    fitter = irmocap.MultiActorFitter(actors={"a": (a.models(), a.config()), "b": (b.models(), b.config())})
    assert fitter.names == ["a", "b"]
    pa, pb = a.pose("walking", 0.0), b.pose("walking", 0.0)
    n_a = len(pa["markers_mm"])
    # a NaN row first: indices still refer to the rows given
    points = np.vstack([np.full((1, 3), np.nan), pa["markers_mm"], pb["markers_mm"]])
    fits = fitter.fit(points)
    assert set(fits) == {"a", "b"}
    # The suits are identical, so which walker is "a" is the first frame's choice; each actor's
    # joints are one walker's markers, the two actors take different walkers, and the rows
    # count the NaN row given first.
    blocks = []
    for name in ("a", "b"):
        fit = fits[name]
        assert fit.fitted, name
        rows = {int(p) for p in fit.point_of_joint if p >= 0}
        assert len(rows) >= 14, name
        assert 0 not in rows
        in_a = {r for r in rows if 1 <= r < 1 + n_a}
        assert in_a in (set(), rows), (name, rows)
        blocks.append(bool(in_a))
        knee = fit.point_of_joint[irmocap.JOINT_NAMES.index("l_knee")]
        pose, first = (pa, 1) if in_a else (pb, 1 + n_a)
        assert knee == first + pose["labels"].index("l_knee"), name
    assert blocks[0] != blocks[1]
    # the two suits are identical: every model fits the other actor's
    assert fitter.problems and all(p.startswith("actor '") for p in fitter.problems)
    with pytest.raises(KeyError):
        fitter.matches("nobody")
    assert set(fitter.matches("a")) == {"head", "vest"}


def test_bad_actors_are_refused_with_a_sentence():
    a, _ = synthetic_pair()
    with pytest.raises(ValueError, match="no actor"):
        irmocap.MultiActorFitter(actors={})
    with pytest.raises(ValueError, match="models, config"):
        irmocap.MultiActorFitter(actors={"a": (a.models(),)})
    bad = a.config()
    bad.body_model = "no_such_model"
    with pytest.raises(ValueError, match="actor 'b'"):
        irmocap.MultiActorFitter(actors={"a": (a.models(), a.config()), "b": (a.models(), bad)})


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("two_actors_real", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    if not (module.EVAL / "labelling.py").is_file() or not all((module.REAL / t).is_file() for p in module.PAIR for t in p):
        pytest.skip(f"{module.SHARED} not present")
    pytest.importorskip("ezc3d")
    return module


# (centres apart at the closest, mm; the most joints or model markers an actor may take from the
# other's markers over the take). At 300 mm the two left legs brush (ankles 17 mm apart, passing
# in opposite directions): each ankle was nearer the other's last place, and the two swapped for a
# frame, until the reservation looked where each marker's last step takes it.
DISTANCES = [(450.0, 0), (300.0, 0)]
RUNS = [("clean", 0)] + [("hide10+5ghosts", seed) for seed in range(4)]


@pytest.mark.parametrize("apart_mm,most_foreign", DISTANCES)
def test_two_real_subjects_passing_keep_their_labelling(bench, apart_mm, most_foreign):
    scene = bench.make_scene(apart_mm=apart_mm)
    assert scene.closest_centre_mm < 500.0  # the scene does bring them within 0.5 m
    for condition, seed in RUNS:
        _, hide, ghosts = next(c for c in bench.CONDITIONS if c[0] == condition)
        frames = bench.perturbed_frames(scene, hide, ghosts, seed=seed)
        together = bench.run_together(scene, frames)
        for i, subject in enumerate(scene.subjects):
            alone = bench.run_single(scene, frames, i)
            where = (apart_mm, condition, seed, subject.name)
            assert together[i].limb_accuracy >= alone.limb_accuracy - 0.005, (
                where, alone.limb_accuracy, together[i].limb_accuracy)
            assert together[i].foreign <= most_foreign, (where, together[i].foreign)
