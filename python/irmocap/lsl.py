"""Lab Streaming Layer outlets for a session (research labs record everything with LSL).

Three streams, each sample carrying the frame number and the mid-exposure time:

* ``irmocap skeleton`` (type ``MoCap``): frame, mid-exposure s, then per joint in ``JOINT_NAMES``
  order x y z (mm, world, Z up) and the world_from_joint quaternion qw qx qy qz (NaN where unknown);
* ``irmocap models`` (type ``MoCap``): frame, mid-exposure s, then per rigid model tracked (0/1),
  x y z (mm) and qw qx qy qz;
* ``irmocap markers`` (type ``MoCap``): frame, mid-exposure s, the marker count, then
  ``max_markers`` x y z triples (NaN padding).

Several actors (``Session(actors=...)``): one skeleton stream per actor, ``irmocap skeleton <name>``
(its description names the actor: ``<desc><actor>name</actor>``), in the actors' order; the models
stream carries every actor's models (``name:model``) and the props. One actor: the one stream
``irmocap skeleton`` as always.

Use it as a session callback, off the pipeline's thread: ``session.add_module(LslOutlet(models))``.
The liblsl inside the ``pylsl`` wheel does the networking; set ``LSLAPICFG`` (see
``loopback_config``) to keep discovery on this machine.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _core

SKELETON_STREAM = "irmocap skeleton"
MODELS_STREAM = "irmocap models"
MARKERS_STREAM = "irmocap markers"


def loopback_config(path: str | Path) -> Path:
    """Writes an LSL api config that keeps discovery on this machine (no broadcast on the network);
    point the ``LSLAPICFG`` environment variable at it before importing pylsl."""
    path = Path(path)
    path.write_text("[ports]\nIPv6 = disable\n\n[multicast]\nResolveScope = machine\n\n[lab]\nKnownPeers = {127.0.0.1}\n")
    return path


def _quaternion(r: np.ndarray) -> np.ndarray:
    """3x3 rotation -> (w, x, y, z), w >= 0; NaN in, NaN out."""
    if not np.all(np.isfinite(r)):
        return np.full(4, np.nan)
    w = np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
    x = np.copysign(np.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2.0, r[2, 1] - r[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2.0, r[0, 2] - r[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2.0, r[1, 0] - r[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


class LslOutlet:
    """The three outlets; call it with each FrameContext (a session callback)."""

    def __init__(self, model_names: list[str], *, actors: list[str] | None = None, source_id: str = "irmocap",
                 max_markers: int = 64, nominal_rate_hz: float = 0.0):
        import pylsl  # the wheel's liblsl; imported here so the rest of irmocap does not need it

        if max_markers < 1:
            raise ValueError(f"max_markers must be >= 1, got {max_markers}")
        self._pylsl = pylsl
        self.model_names = list(model_names)
        self.actors = list(actors) if actors else []
        if len(set(self.actors)) != len(self.actors):
            raise ValueError(f"two actors share a name in {self.actors}: name each actor once")
        self.max_markers = max_markers

        def outlet(name, labels, units, actor=None):
            info = pylsl.StreamInfo(name, "MoCap", len(labels), nominal_rate_hz, pylsl.cf_double64, f"{source_id}-{name}")
            channels = info.desc().append_child("channels")
            for label, unit in zip(labels, units):
                c = channels.append_child("channel")
                c.append_child_value("label", label)
                c.append_child_value("unit", unit)
            info.desc().append_child_value("manufacturer", "irmocap")
            if actor is not None:
                info.desc().append_child_value("actor", actor)
            return pylsl.StreamOutlet(info)

        head, head_units = ["frame", "mid_exposure"], ["count", "s"]
        joint_labels, joint_units = [], []
        for j in _core.JOINT_NAMES:
            joint_labels += [f"{j}_{a}" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")]
            joint_units += ["mm"] * 3 + ["normalized"] * 4
        if self.actors:  # one stream per actor
            self.skeletons = [outlet(f"{SKELETON_STREAM} {a}", head + joint_labels, head_units + joint_units, a)
                              for a in self.actors]
        else:
            self.skeletons = [outlet(SKELETON_STREAM, head + joint_labels, head_units + joint_units)]
        self.skeleton = self.skeletons[0]
        model_labels, model_units = [], []
        for m in self.model_names:
            model_labels += [f"{m}_{a}" for a in ("tracked", "x", "y", "z", "qw", "qx", "qy", "qz")]
            model_units += ["bool"] + ["mm"] * 3 + ["normalized"] * 4
        self.models = outlet(MODELS_STREAM, head + model_labels, head_units + model_units)
        marker_labels = [f"m{i}_{a}" for i in range(max_markers) for a in "xyz"]
        self.markers = outlet(MARKERS_STREAM, head + ["count"] + marker_labels,
                              head_units + ["count"] + ["mm"] * 3 * max_markers)

    def skeleton_samples(self, fc) -> list[np.ndarray]:
        """Each skeleton stream's sample of a frame (one per actor; NaN where not fitted)."""
        t = fc.timestamps_ns[0] * 1e-9 if len(fc.timestamps_ns) else np.nan
        fits = fc.skeleton_fits
        names = self.actors or ["actor"]
        out = []
        for name in names:
            skeleton = np.full(2 + 7 * 20, np.nan)
            skeleton[:2] = [float(fc.index), t]
            fit = fits.get(name) if self.actors else fc.skeleton_fit
            if fit is not None:
                positions = fit.skeleton.positions_mm
                rotations = fit.rotations
                for j in range(20):
                    skeleton[2 + 7 * j: 5 + 7 * j] = positions[j]
                    skeleton[5 + 7 * j: 9 + 7 * j] = _quaternion(rotations[j])
            out.append(skeleton)
        return out

    def samples(self, fc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The three samples of a frame (what __call__ pushes; several actors: the first's skeleton)."""
        t = fc.timestamps_ns[0] * 1e-9 if len(fc.timestamps_ns) else np.nan
        head = [float(fc.index), t]
        skeleton = self.skeleton_samples(fc)[0]
        models = np.full(2 + 8 * len(self.model_names), np.nan)
        models[:2] = head
        matches = fc.models
        for i, name in enumerate(self.model_names):
            m = matches.get(name) if matches else None
            if m is None:
                continue
            models[2 + 8 * i] = 1.0 if m.found else 0.0
            models[3 + 8 * i: 6 + 8 * i] = m.position_mm
            models[6 + 8 * i: 10 + 8 * i] = _quaternion(np.asarray(m.world_from_model[0]))
        points = np.asarray(fc.markers3d, dtype=float).reshape(-1, 3)[: self.max_markers]
        markers = np.full(3 + 3 * self.max_markers, np.nan)
        markers[:3] = head + [float(len(points))]
        markers[3: 3 + points.size] = points.ravel()
        return skeleton, models, markers

    def __call__(self, fc) -> None:
        _, models, markers = self.samples(fc)
        for outlet, sample in zip(self.skeletons, self.skeleton_samples(fc)):
            outlet.push_sample(sample)
        self.models.push_sample(models)
        self.markers.push_sample(markers)
