"""The session behind the studio: one irmocap.Session, its transport and the latest frame.

The pipeline runs at full rate in C++. This class only hooks one on_frame callback onto it (on
the session's callback thread, off the hot path) that keeps a reference to the newest frame and
a few numbers; everything the UI shows is built later, from sampled frames, by whoever asks
(:mod:`irmocap.ui.frame_view`). A slow UI therefore skips frames; it never holds up the pipeline
(the callback queue is short and drops the oldest frame).
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import _core

# Frames whose pipeline time is kept for the statistics (ring buffer, no growth).
TIMING_WINDOW = 1024
# Events kept for the session bar (camera lost, module errors, warnings).
EVENT_HISTORY = 50


LIVE_SCHEMES = ("synthetic", "v4l2", "aravis", "dds")
# Camera nodes ("dds:") send their images only on request: the studio asks this many a second of
# each camera unless the source names its own rate (dds:...&images=N; 0 for none).
DDS_IMAGES_HZ = 2
RECORD_QUEUE_FRAMES = 16


@dataclass
class SessionSpec:
    """What `irmocap ui` opens: a source (a recorded session folder, "replay:<folder>", "synthetic[:...]"
    or "v4l2:/dev/video0,...") and optionally the actor (models + mocap) or several actors
    (`actors`: (name, models.toml, actor.mocap) each, as --actor gives them)."""

    source: str | Path
    rig: Path | None = None
    models: Path | None = None
    mocap: Path | None = None
    actors: tuple = ()
    paced: bool = True
    speed: float = 1.0
    loop: bool = True
    # Pool and queues sized so that the UI's frame references never starve the source, with room
    # for a recording's queue (a live source needs queue_size + RECORD_QUEUE_FRAMES + 4).
    source_pool: int = 28
    callback_queue: int = 4
    raw_budget_bytes: int | None = None  # RAW export memory budget (None: the engine's default)
    extra: dict = field(default_factory=dict)  # further Session arguments (detector=..., filter=...)


def source_spec(source: str | Path) -> tuple[str, Path | None]:
    """(the Session's source string, the replay folder or None for a live source); a replay folder
    is checked first (clear messages for the usual mistakes)."""
    text = str(source)
    scheme, sep, rest = text.partition(":")
    if scheme == "dds" and sep:
        if "images=" not in rest:
            text += f"{'&' if '?' in rest else '?'}images={DDS_IMAGES_HZ}"
        return text, None
    if text in LIVE_SCHEMES or (sep and scheme in LIVE_SCHEMES):
        return text, None
    if sep and scheme != "replay" and len(scheme) > 1:
        raise ValueError(f"unknown source '{text}': use a session folder, replay:<folder>, synthetic[:...], "
                         "v4l2:/dev/video0[,/dev/video1] or dds:domain=N?cameras=cam0,cam1 (camera nodes)")
    folder = Path(rest if sep and scheme == "replay" else text)
    check_session_folder(folder)
    return f"replay:{folder}", folder


def check_session_folder(folder: Path) -> None:
    """A clear message for the usual mistakes before the engine sees the folder."""
    if not folder.exists():
        raise FileNotFoundError(f"replay folder {folder} does not exist: give a recorded session folder "
                                "(with session.toml), e.g. one written by `irmocap record` or irmocap.render_session")
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} is not a folder: give a recorded session folder (with session.toml)")
    if not (folder / "session.toml").exists():
        raise FileNotFoundError(f"{folder} has no session.toml: it is not a recorded session folder")


class SessionRunner:
    """Owns the session; thread-safe transport (start, stop, pause, step, seek, speed) and config."""

    def __init__(self, spec: SessionSpec) -> None:
        self.source, self.folder = source_spec(spec.source)
        if self.source.startswith("dds:") and spec.rig is None:
            raise ValueError("a dds: source (camera nodes) needs --rig rig.toml with the cameras' calibration")
        for name, path in (("rig", spec.rig), ("models", spec.models), ("mocap", spec.mocap)):
            if path is not None and not Path(path).is_file():
                raise FileNotFoundError(f"--{name} {path} does not exist")
        if spec.mocap is not None and spec.models is None:
            raise ValueError("--mocap needs --models too: the actor is fitted to the rigid models (models.toml)")
        if spec.actors and (spec.models is not None or spec.mocap is not None):
            raise ValueError("give either --actor (each actor's models and .mocap) or --models/--mocap, not both")
        names = [name for name, _, _ in spec.actors]
        if len(set(names)) != len(names):
            twice = next(name for name in names if names.count(name) > 1)
            raise ValueError(f"two actors are called '{twice}': give each --actor its own name")
        for name, models, mocap in spec.actors:
            for path, what in ((models, "models"), (mocap, ".mocap")):
                if not Path(path).is_file():
                    raise FileNotFoundError(f"--actor {name}: its {what} {path} does not exist")
        # Several actors: each one's configuration, as its .mocap gives it and the MoCap panel
        # changes it (the session of several actors takes them when it is opened: see apply_config).
        self.actor_configs: dict[str, _core.MocapConfig] = {
            name: _core.MocapConfig.load(mocap) for name, _, mocap in spec.actors}
        self.spec = spec
        self.recording: _core.Recording | None = None
        self.raw_capture: _core.RawCapture | None = None
        self.session = self._open_session()
        self.rig = self.session.rig
        self.frame_count = self.session.frame_count
        self.has_actor = self.session.mocap_config is not None or bool(spec.actors)
        # The actors' names in their order: several (--actor), or the one actor as the engine names
        # it ("actor", fc.skeletons' key); none without an actor.
        self.actor_names: list[str] = names or (["actor"] if self.has_actor else [])
        self.default_config = _core.MocapConfig()
        self.loaded_config_path: Path | None = spec.mocap
        # The .mocap each actor's panel loads from and saves to (the one it was started with).
        self.config_paths: dict[str, Path | None] = (
            {name: Path(mocap) for name, _, mocap in spec.actors} if spec.actors else
            {name: spec.mocap for name in self.actor_names})
        self.config_version = 0  # counts apply_config calls
        self._lock = threading.Lock()  # the latest frame and the counters
        self._transport = threading.RLock()  # start/stop/seek from the UI and the loop watcher
        self._latest: _core.FrameContext | None = None
        self._latest_seq = 0  # bumps for every delivered frame (the samplers compare it)
        self._pipeline_ms = np.zeros(TIMING_WINDOW)
        self._timing_count = 0
        self._camera_drops = np.zeros(len(self.rig), dtype=np.int64)
        self._events: collections.deque = collections.deque(maxlen=EVENT_HISTORY)
        self._fps_window: collections.deque = collections.deque(maxlen=64)  # (wall s, frames processed)
        self._started = False
        self._stop_watch = threading.Event()
        self._watch_thread: threading.Thread | None = None
        self._frame_listener = None  # the calibration wizard's collector while it collects
        # Camera nodes send an image now and then (on request): the newest of each camera (a copy:
        # holding the frame's own would keep its set from the source's pool) is shown meanwhile.
        self.images_on_request = self.source.startswith("dds:")
        self._newest_images: list = [None] * len(self.rig)
        self.session.on_frame(self._on_frame)

    def _open_session(self, recording: _core.Recording | None = None) -> _core.Session:
        """A new session on the spec's source, with the RAW capture (with an actor) and optionally a
        recording; modules must be added before a session starts, hence a new one to record."""
        spec = self.spec
        actor_options = ({"actors": [(name, Path(models), self.actor_configs[name]) for name, models, _ in spec.actors]}
                         if spec.actors else {"models": spec.models, "mocap": spec.mocap})
        session = _core.Session(
            source=self.source,
            rig=str(spec.rig) if spec.rig else "",
            allow_nominal_rig=self.folder is None and spec.rig is None,
            paced=spec.paced,
            speed=spec.speed,
            callback_queue=spec.callback_queue,
            source_options=_source_options(spec.source_pool),
            **actor_options,
            **spec.extra,
        )
        raw_capture = None
        if session.mocap_config is not None:
            raw_capture = (_core.RawCapture() if spec.raw_budget_bytes is None
                           else _core.RawCapture(spec.raw_budget_bytes))
            session.add_module(raw_capture)
        if recording is not None:
            session.add_module(recording)  # creates <folder>.partial now (FileError if the folder exists)
        self.raw_capture = raw_capture  # only now: a refused reopening keeps the running session's
        return session

    # --- recording (the session bar's Rec) ----------------------------------------------------------
    def start_recording(self, folder: Path, frames: int | None = None, storage: str = "png",
                        overwrite: bool = False) -> None:
        """Records from the current frame on into a session folder. The session is reopened with a
        Recording module (position, pause state and the live MoCap configuration carried over)."""
        with self._transport:
            self.refuse_while_writing("record")
            recording = _core.Recording(folder, storage=storage, frames=frames, overwrite=overwrite,
                                        queue_frames=RECORD_QUEUE_FRAMES, wait_when_full=self.folder is not None)
            self._reopen(recording)
            self.recording = recording

    def use_rig(self, path: Path) -> None:
        """Runs the session on the rig in `path` from now on (the calibration wizard's "use it"):
        reopened like for a recording, at the frame it was at, paused or not as it was, with the
        live MoCap configuration. The rig must describe the source's cameras."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"the rig {path} does not exist")
        with self._transport:
            self.refuse_while_writing("use the new rig")
            previous = self.spec
            self.spec = replace(previous, rig=path)
            try:
                self._reopen(None)
            except Exception:
                self.spec = previous
                raise
            self.rig = self.session.rig

    def refuse_while_writing(self, then: str) -> None:
        """Reopening the session would cut a running recording or RAW export short."""
        if self.recording is not None and not self.recording.status.get("finished", False):
            raise ValueError(f"a recording is running: stop it first, then {then}")
        if self.raw_capture is not None and self.raw_capture.status["state"] in ("capturing", "writing"):
            raise ValueError(f"a RAW export is running: wait until it is written, then {then}")

    def _reopen(self, recording: _core.Recording | None) -> None:
        """Replaces the session with a new one on the current spec (modules must be added before a
        session starts): position, pause state, pacing and the live MoCap configuration carried
        over. If the new one cannot be opened, the old one carries on and the error is raised. The
        new session runs if the old one was running; a replay that had played to its end (without
        --loop) is left stopped there: the next Start plays the new session from frame 0
        (restarting it at its last frame would end it again at once, and a Start pressed meanwhile
        would find it still running and do nothing)."""
        at_end = self.frame_count is not None and not self.spec.loop and self.session.finished
        resume = self._started and not at_end
        _, latest = self.latest()
        frame = latest.index if latest is not None else 0
        del latest
        paused = self.session.paused
        config = self.session.mocap_config
        pacing = (self.session.paced, self.session.speed)
        old = self.session
        old.stop()
        with self._lock:
            self._latest = None  # holds the old session's frame set
        try:
            new = self._open_session(recording)
        except Exception:
            if resume:
                old.start()  # carry on as before; the error goes to the page
            raise
        old.close()
        new.on_frame(self._on_frame)
        if config is not None:
            new.mocap_config = config
        new.set_pacing(*pacing)
        if self.frame_count is not None and frame > 0 and not at_end:
            new.seek(frame)
        new.paused = paused
        self.session = new
        self._started = False
        if resume:
            self._start()

    def stop_recording(self) -> dict:
        """Writes what is queued and commits the folder; the session runs on."""
        if self.recording is None:
            raise ValueError("nothing is being recorded")
        return self.recording.finish()

    # --- the only per-frame Python work: runs on the session's callback thread -----------------
    def _on_frame(self, fc: _core.FrameContext) -> None:
        listener = self._frame_listener
        if listener is not None:
            listener(fc)  # sees every frame the callback queue delivers (a slow one makes it drop)
        events = fc.events
        fresh = ([(c, fc.image(c)) for c in range(min(fc.num_cameras, len(self._newest_images)))]
                 if self.images_on_request else [])
        fresh = [(c, image.copy()) for c, image in fresh if image is not None]
        with self._lock:
            for c, image in fresh:
                self._newest_images[c] = image
            self._latest = fc
            self._latest_seq += 1
            self._pipeline_ms[self._timing_count % TIMING_WINDOW] = fc.pipeline_ms
            self._timing_count += 1
            if events:
                for kind, camera, message in events:
                    if kind == _core.EventKind.CAMERA_DROPPED and 0 <= camera < len(self._camera_drops):
                        self._camera_drops[camera] += 1
                    self._events.append({"frame": fc.index, "kind": kind.name, "camera": camera, "message": message})

    def set_frame_listener(self, listener) -> None:
        """listener(fc) on the callback thread for every delivered frame, or None to stop."""
        self._frame_listener = listener

    # --- what the UI samples ----------------------------------------------------------------------
    def latest(self) -> tuple[int, _core.FrameContext | None]:
        with self._lock:
            return self._latest_seq, self._latest

    def newest_images(self) -> list | None:
        """Camera nodes: each camera's newest image (None before its first); other sources: None
        (every frame has its images)."""
        if not self.images_on_request:
            return None
        with self._lock:
            return list(self._newest_images)

    def pipeline_times_ms(self) -> np.ndarray:
        """The pipeline time (ms) of the last delivered frames, oldest first."""
        with self._lock:
            n = min(self._timing_count, TIMING_WINDOW)
            start = self._timing_count - n
            idx = np.arange(start, self._timing_count) % TIMING_WINDOW
            return self._pipeline_ms[idx].copy()

    def status(self) -> dict:
        """Session-bar numbers: state, rate, pipeline timing, drops, camera health, recent events."""
        stats = self.session.stats
        now = time.monotonic()
        processed = stats["frames_processed"]
        # Rate over the last one to two seconds of status calls (or since the previous call).
        while len(self._fps_window) > 1 and now - self._fps_window[1][0] >= 1.0:
            self._fps_window.popleft()
        fps = 0.0
        if self._fps_window:
            old_t, old_n = self._fps_window[0]
            if now - old_t > 1e-3:
                fps = max(0.0, (processed - old_n) / (now - old_t))
        self._fps_window.append((now, processed))
        times = self.pipeline_times_ms()
        with self._lock:
            events = list(self._events)[-10:]
            drops = self._camera_drops.tolist()
        state = "stopped"
        if self._started:
            # A looped replay at its end is restarted by the watcher within 50 ms: still playing.
            ended = self.session.finished and not self.spec.loop
            state = "finished" if ended else ("paused" if self.session.paused else "playing")
        capture = self.raw_capture.status if self.raw_capture else None
        recording = self.recording.status if self.recording else None
        return {
            "state": state,
            "fps": fps,
            "paced": self.session.paced,
            "speed": self.session.speed,
            "loop": self.spec.loop,
            "frames_processed": stats["frames_processed"],
            "source_dropped": stats["source_dropped"],
            "ui_skipped": stats["callback_dropped"],
            "pipeline_ms_median": float(np.median(times)) if times.size else None,
            "pipeline_ms_p90": float(np.percentile(times, 90)) if times.size else None,
            "cameras": self._camera_health(drops),
            "rig_inconsistent": self._rig_inconsistent(),
            "events": events,
            "capture": capture,
            "recording": recording,
        }

    def _camera_health(self, drops: list[int]) -> list[dict]:
        """Per camera: frames without an image, and whether it moved during the take (the drift stage)."""
        drift = self.session.camera_drift
        states = drift["cameras"] if drift is not None and not drift["pair_only"] else []
        health = []
        for c in range(len(self.rig)):
            moved = c < len(states) and states[c]["state"] == "drifted"
            note = None
            if moved:
                note = (f"moved at {states[c]['drifted_at_s']:.1f} s: its markers lie {states[c]['shift_px']:.1f} px "
                        "from where the other cameras put them (irmocap calibrate refine re-estimates it)")
            health.append({"name": self.rig[c].name, "dropped": drops[c], "moved": moved, "drift_note": note,
                           "healthy": drops[c] == 0 and not moved})
        return health

    def _rig_inconsistent(self) -> bool:
        """Cameras that stopped agreeing with no one of them to blame (two cameras: the moved one cannot
        be named; more: several moved at once)."""
        drift = self.session.camera_drift
        return bool(drift is not None and drift["inconsistent"])

    # --- transport (any thread) -------------------------------------------------------------------
    def start(self) -> None:
        with self._transport:
            self._start()

    def _start(self) -> None:
        if self._started and not self.session.finished:
            return
        if self.session.finished:
            self.session.stop()
            self.session.seek(0)
        self.session.start()
        self._started = True
        if self._watch_thread is None:
            self._stop_watch.clear()
            self._watch_thread = threading.Thread(target=self._watch_end, name="irmocap-ui-loop", daemon=True)
            self._watch_thread.start()

    def stop(self) -> None:
        with self._transport:
            self.session.stop()
            self._started = False

    def pause(self) -> None:
        self.session.paused = True

    def play(self) -> None:
        with self._transport:
            self.session.paused = False
            if not self._started or self.session.finished:
                self._start()

    def step(self, frames: int = 1) -> None:
        """`frames` frames forward (pauses first)."""
        with self._transport:
            self.session.paused = True
            if not self._started or self.session.finished:
                self._start()
            self.session.step(frames)

    def seek(self, frame: int) -> None:
        """Jump to `frame`; when paused, that frame is processed and shown (one step)."""
        if self.frame_count is not None and not 0 <= frame < self.frame_count:
            raise ValueError(f"seek: frame {frame} is outside the session (0 .. {self.frame_count - 1})")
        with self._transport:
            paused = self.session.paused
            if self.session.finished:
                self.session.stop()
                self._started = False
            self.session.seek(frame)
            if not self._started:
                self._start()
            if paused:
                self.session.step(1)

    def set_speed(self, speed: float, paced: bool = True) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be positive, got {speed}")
        self.session.set_pacing(paced, speed)

    def _watch_end(self) -> None:
        """Loops the replay: at its end, start again at frame 0 (with --loop)."""
        while not self._stop_watch.wait(0.05):
            with self._transport:
                if not (self.spec.loop and self._started and self.session.finished):
                    continue
                try:
                    self.session.stop()
                    self.session.seek(0)
                    self.session.start()
                except Exception as error:  # reported, never raised on this helper thread
                    with self._lock:
                        self._events.append({"frame": -1, "kind": "WARNING", "camera": -1,
                                             "message": f"restarting the replay failed: {error}"})
                    self._started = False

    # --- the actors' configurations -----------------------------------------------------------------
    @property
    def config(self) -> _core.MocapConfig | None:
        """The (first) actor's configuration; None without an actor."""
        return self.config_of(self.actor_names[0]) if self.actor_names else None

    def actor_name(self, actor: str | None) -> str:
        """`actor` checked (None: the first actor); ValueError naming this session's actors."""
        if not self.actor_names:
            raise ValueError("this session has no actor: start `irmocap ui` with --models and --mocap (or --actor)")
        if actor is None:
            return self.actor_names[0]
        if actor not in self.actor_names:
            raise ValueError(f"no actor '{actor}' in this session: its actors are {', '.join(self.actor_names)}")
        return actor

    def config_of(self, actor: str | None = None) -> _core.MocapConfig:
        actor = self.actor_name(actor)
        if self.spec.actors:
            return self.actor_configs[actor]
        return self.session.mocap_config

    def apply_config(self, config: _core.MocapConfig, actor: str | None = None) -> None:
        """Tunes the actor's fitter from the next frame. One actor: the running MoCap module takes
        it live. Several: the engine takes the actors' configurations when a session opens, so the
        session is reopened at the frame it was at (paused or not as it was; the actors are found
        afresh in the next frame); refused while a recording or RAW export runs, which that would cut."""
        actor = self.actor_name(actor)
        problem = config.validate()
        if problem:
            raise ValueError(problem)
        if self.spec.actors:
            with self._transport:
                self.refuse_while_writing(f"change {actor}'s configuration")
                previous = self.actor_configs[actor]
                self.actor_configs[actor] = config
                try:
                    self._reopen(None)
                except Exception:
                    self.actor_configs[actor] = previous
                    raise
                if self._started and self.session.paused and self.frame_count is not None:
                    self.session.step(1)  # paused: the frame it is at, fitted with the new configuration
        else:
            self.session.mocap_config = config
        self.config_version += 1  # after the change: see config_state

    def config_state(self) -> tuple[int, _core.MocapConfig | None]:
        """(version, configuration): the version is read first, so a configuration is never paired
        with a newer version than its own (a page drops what is older than what it shows)."""
        version = self.config_version
        return version, self.config

    def configs_state(self) -> tuple[int, dict[str, _core.MocapConfig]]:
        """(version, {actor: configuration}) for every actor, read as config_state."""
        version = self.config_version
        return version, {name: self.config_of(name) for name in self.actor_names}

    def close(self) -> None:
        self._stop_watch.set()
        if self._watch_thread is not None:
            self._watch_thread.join(timeout=2.0)
        self.session.stop()
        self.session.close()


def _source_options(pool_size: int) -> _core.SourceOptions:
    options = _core.SourceOptions()
    options.pool_size = pool_size
    return options
