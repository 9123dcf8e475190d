"""Quality gates of the commands that write or stream results (export, label, replay, serve): how
often each model was found and the skeleton fitted and complete, a warning saying what is likely
wrong below the thresholds, and ``--min-complete P``'s exit code 3. Bad results are never written
silently: another actor's models give a BVH that repeats a few poses, with exit code 0 otherwise."""

from __future__ import annotations

from typing import Callable

import click
import numpy as np

from .. import _core
from .common import console

#: Below these shares of frames the summary warns.
MODEL_FOUND_WARN_PCT = 80.0
SKELETON_COMPLETE_WARN_PCT = 90.0
SKELETON_FITTED_WARN_PCT = 90.0
#: Exit code when the skeleton is complete in fewer frames than --min-complete asks (the outputs are kept).
EXIT_BELOW_MIN_COMPLETE = 3


def min_complete_option(command: Callable) -> Callable:
    return click.option(
        "--min-complete", "min_complete_pct", type=click.FloatRange(0.0, 100.0), default=None, metavar="P",
        help="Exit with code 3 when the skeleton is complete in fewer than P per cent of the frames (0-100); "
             "the outputs are still written and kept. Needs --mocap.")(command)


def model_hints(models, config) -> dict[str, str]:
    """Per model, a hint for its "found in only" warning: a chest that holds its shoulder markers
    rigid (a trunk with one thorax marker) was taught in the static's posture, which may not be how
    the shoulders sit in motion (a T-pose's acromia lie 60 mm closer than a runner's)."""
    if config is None or not config.chest_model:
        return {}
    hints = {}
    for model in models:
        if model.name != config.chest_model:
            continue
        names = list(model.marker_names)
        slack = list(model.marker_slack_mm) or [0.0] * len(names)
        rigid = [m for m in (config.left_shoulder_marker, config.right_shoulder_marker) if m in names and slack[names.index(m)] == 0.0]
        if rigid:
            hints[model.name] = (f" Its shoulder markers {', '.join(rigid)} are rigid on it: if the static's posture held them "
                                 "otherwise than the motion does (a T-pose), teach with a range of motion "
                                 "(irmocap teach ... --rom TRIAL) to learn the shape it moves in.")
    return hints


def joints_never_given(config) -> tuple[str, ...]:
    """The joints an actor's configuration cannot give: the skullbase without a head model (a
    marker set without head markers)."""
    return ("skullbase",) if config is not None and not config.head_model else ()


class QualityTally:
    """Per frame: which models were found, whether the skeleton was fitted, and whether all 20 of
    its joints were (a frame that is not fitted carries the last fitted skeleton, which does not
    count as complete)."""

    def __init__(self, has_skeleton: bool, model_names: list[str] | tuple[str, ...] = (),
                 without: tuple[str, ...] = ()) -> None:
        self.has_skeleton = has_skeleton
        # Joints the actor's set never gives (the skullbase of a set without head markers): a
        # skeleton with every other joint is complete.
        self.without = tuple(without)
        # Per model: what to add to its "found in only" warning (model_hints()).
        self.model_hints: dict[str, str] = {}
        self._counted = [i for i, name in enumerate(_core.JOINT_NAMES) if name not in self.without]
        self.frames = 0
        self.model_found: dict[str, int] = {name: 0 for name in model_names}
        self.fitted = 0
        self.complete = 0
        # Several actors (--actor): per actor, frames fitted and complete (fitted/complete: every actor's).
        self.actor_fitted: dict[str, int] = {}
        self.actor_complete: dict[str, int] = {}
        # A trial of several actors (add_actor_trial): per frame, every actor fitted / complete so far.
        self._every_fitted: np.ndarray | None = None
        self._every_complete: np.ndarray | None = None

    def add_frame(self, fc) -> None:
        """One frame of a session (a FrameContext)."""
        self.frames += 1
        for name, match in fc.models.items():
            self.model_found[name] = self.model_found.get(name, 0) + int(match.found)
        fits = fc.skeleton_fits
        if len(fits) > 1:
            # Several actors: a frame counts as fitted (complete) when every actor's skeleton is, so
            # the warnings and --min-complete judge the worst actor.
            every_fitted = every_complete = True
            for name, actor_fit in fits.items():
                complete = actor_fit.fitted and self._is_complete(actor_fit.skeleton)
                self.actor_fitted[name] = self.actor_fitted.get(name, 0) + int(actor_fit.fitted)
                self.actor_complete[name] = self.actor_complete.get(name, 0) + int(complete)
                every_fitted &= actor_fit.fitted
                every_complete &= complete
            self.fitted += int(every_fitted)
            self.complete += int(every_complete)
            return
        fit = fc.skeleton_fit
        if fit is not None and fit.fitted:
            self.fitted += 1
            self.complete += int(self._is_complete(fc.skeleton))

    def _is_complete(self, skeleton) -> bool:
        if not self.without:
            return skeleton.is_complete
        return all(skeleton[_core.JOINT_NAMES[i]] is not None for i in self._counted)

    @property
    def _complete_label(self) -> str:
        n = len(self._counted)
        return f"all {n} joints" + (f": no {', '.join(self.without)}" if self.without else "")

    def add_trial(self, fit: dict, model_names: list[str]) -> None:
        """Frames fitted by SkeletonFitter.fit_trial (status 0 = fitted, joints NaN where unset)."""
        fitted = np.asarray(fit["status"]) == 0
        complete = fitted & np.all(np.isfinite(np.asarray(fit["joints_mm"])[:, self._counted]), axis=(1, 2))
        self.frames += len(fitted)
        for m, name in enumerate(model_names):
            self.model_found[name] = self.model_found.get(name, 0) + int(np.sum(fit["models_found"][:, m]))
        self.fitted += int(np.sum(fitted))
        self.complete += int(np.sum(complete))

    def add_actor_trial(self, actor: str, fit: dict, model_names: list[str]) -> None:
        """One actor's frames of a trial of several (label --actor): as add_trial, per actor; a frame
        counts as fitted (complete) when every actor's skeleton is, as in add_frame. Call it for
        every actor over the same frames."""
        fitted = np.asarray(fit["status"]) == 0
        complete = fitted & np.all(np.isfinite(np.asarray(fit["joints_mm"])[:, self._counted]), axis=(1, 2))
        for m, name in enumerate(model_names):
            self.model_found[name] = self.model_found.get(name, 0) + int(np.sum(fit["models_found"][:, m]))
        self.actor_fitted[actor] = self.actor_fitted.get(actor, 0) + int(np.sum(fitted))
        self.actor_complete[actor] = self.actor_complete.get(actor, 0) + int(np.sum(complete))
        if self._every_fitted is None:
            self.frames += len(fitted)
            self._every_fitted, self._every_complete = fitted.copy(), complete.copy()
        else:
            self._every_fitted &= fitted
            self._every_complete &= complete
        self.fitted = int(np.sum(self._every_fitted))
        self.complete = int(np.sum(self._every_complete))

    def _pct(self, count: int) -> float:
        return 100.0 * count / self.frames if self.frames else 0.0

    def found_pct(self, name: str) -> float:
        return self._pct(self.model_found[name])

    @property
    def fitted_pct(self) -> float:
        return self._pct(self.fitted)

    @property
    def complete_pct(self) -> float:
        return self._pct(self.complete)

    def add_rows(self, t) -> None:
        """The summary's rows: each model's found %, the skeleton's fitted and complete %."""
        for name in self.model_found:
            t.add_row(f"model {name} found", f"{self.found_pct(name):.1f} %")
        if self.actor_fitted:
            for name in self.actor_fitted:
                t.add_row(f"skeleton {name} fitted", f"{self._pct(self.actor_fitted[name]):.1f} %")
                t.add_row(f"skeleton {name} complete ({self._complete_label})", f"{self._pct(self.actor_complete[name]):.1f} %")
        elif self.has_skeleton:
            t.add_row("skeleton fitted", f"{self.fitted_pct:.1f} %")
            t.add_row(f"skeleton complete ({self._complete_label})", f"{self.complete_pct:.1f} %")

    def warnings(self) -> list[str]:
        """What is likely wrong and what to do, one line per problem below the thresholds."""
        lines = []
        if self.has_skeleton and self.frames and self.complete_pct < SKELETON_COMPLETE_WARN_PCT:
            if self.fitted_pct < SKELETON_FITTED_WARN_PCT:
                lines.append(f"skeleton complete in only {self.complete_pct:.1f} % of frames (fitted in "
                             f"{self.fitted_pct:.1f} %): are --models and --mocap this actor's? Teach them from this "
                             "actor's T-pose (irmocap teach)")
            else:
                lines.append(f"skeleton complete in only {self.complete_pct:.1f} % of frames though fitted in "
                             f"{self.fitted_pct:.1f} %: limb markers are hidden or --mocap's limb distances are not "
                             "this actor's; check that the cameras see every limb marker, or teach the actor again")
        for name in self.model_found:
            if self.frames and self.found_pct(name) < MODEL_FOUND_WARN_PCT:
                lines.append(f"model {name} found in only {self.found_pct(name):.1f} % of frames: is it this actor's "
                             "(teach it from this actor), and are its markers seen (by at least two cameras)?"
                             + self.model_hints.get(name, ""))
        return lines

    def unfitted_note(self, bvh_poses: dict[str, int] | None = None) -> str | None:
        """What the outputs hold in frames without a fit: the engine repeats the last fitted
        skeleton (before the first fit the joints are gaps and a BVH shows its rest pose), so a BVH
        of a badly fitted take holds a few poses, each repeated."""
        unfitted = self.frames - self.fitted
        if not self.has_skeleton or unfitted == 0:
            return None
        text = (f"no skeleton fit in {unfitted} of {self.frames} frames: the outputs repeat the last fitted skeleton "
                "there (before the first fit, joints are gaps and a BVH shows its rest pose)")
        for name, poses in (bvh_poses or {}).items():
            text += f"; {name} holds {poses} distinct poses in {self.frames} frames"
        return text

    def report(self, min_complete_pct: float | None = None, kept: str = "",
               bvh_poses: dict[str, int] | None = None) -> None:
        """Prints the notes and warnings; exits with code 3 below --min-complete. `kept` says what
        stays written (e.g. "walk.bvh is written and kept")."""
        note = self.unfitted_note(bvh_poses)
        # One line each (no wrapping at the terminal's width), so that logs can be searched for them.
        if note:
            console.print(note, soft_wrap=True)
        for line in self.warnings():
            console.print(f"[yellow]warning: {line}", soft_wrap=True)
        if min_complete_pct is not None and self.complete_pct < min_complete_pct:
            console.print(f"[red]skeleton complete in {self.complete_pct:.1f} % of frames, below --min-complete "
                          f"{min_complete_pct:g}: exit code {EXIT_BELOW_MIN_COMPLETE} ({kept})", soft_wrap=True)
            raise SystemExit(EXIT_BELOW_MIN_COMPLETE)


def distinct_poses(joints_mm: np.ndarray, rotations: np.ndarray) -> int:
    """How many different poses a take (F, 20, 3) + (F, 20, 3, 3) holds: frames that repeat the
    previous one's joints and rotations exactly (a held skeleton) add none."""
    if len(joints_mm) == 0:
        return 0
    pose = np.concatenate([np.reshape(joints_mm, (len(joints_mm), -1)), np.reshape(rotations, (len(rotations), -1))],
                          axis=1)
    same = (pose[1:] == pose[:-1]) | (np.isnan(pose[1:]) & np.isnan(pose[:-1]))
    return 1 + int(np.sum(~np.all(same, axis=1)))


def require_skeleton_for_min_complete(min_complete_pct: float | None, mocap) -> None:
    if min_complete_pct is not None and mocap is None:
        raise click.UsageError("--min-complete gates the skeleton: give --models and --mocap")
