"""Blender worker processes, driven from the main process (which never imports bpy).

Each worker is ``python -m weldgroove.simulate.blender.worker`` in its own process: renders run in
parallel, and a crash (a segfault in Cycles, an out-of-memory kill) costs only the frame being
rendered; the worker is restarted for the next one.
"""

from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["BlenderUnavailableError", "Frame", "FrameResult", "WorkerPool", "bpy_available"]


class BlenderUnavailableError(RuntimeError):
    """bpy cannot be imported in a worker process (install the ``blender`` extra)."""


def bpy_available(python: str | None = None) -> bool:
    """Whether ``import bpy`` works in a fresh interpreter (checked without importing it here)."""
    import importlib.util

    if python is None:
        return importlib.util.find_spec("bpy") is not None
    r = subprocess.run([python, "-c", "import bpy"], capture_output=True, timeout=120)
    return r.returncode == 0


@dataclass(frozen=True)
class Frame:
    """One scanner step to render.

    Parameters
    ----------
    index : int
        Caller's frame number (returned with the result).
    scene : str
        Path of the ``SceneJob`` file.
    pose : ndarray, shape (4, 4)
        T_world_sensor.
    prefix : str
        Output path prefix: ``{prefix}_render.png``, ``{prefix}_ideal.png``, ``{prefix}.exr``.
    seed : int
        Cycles sampling seed.
    """

    index: int
    scene: str
    pose: np.ndarray = field(repr=False)
    prefix: str
    seed: int


@dataclass(frozen=True)
class FrameResult:
    """Outcome of one frame: ``ok``, the worker's timings (s) or the error text."""

    frame: Frame
    ok: bool
    timings: dict[str, float]
    error: str = ""


class _Worker:
    def __init__(self, log: Path, env: dict[str, str]) -> None:
        self.log_path = log
        self.log = open(log, "ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "weldgroove.simulate.blender.worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.log,
            env=env,
            text=True,
            bufsize=1,
        )
        self._busy = threading.Lock()  # one frame in flight (a render left early may still own it)

    def request(self, frame: Frame, timeout: float) -> dict:
        with self._busy:
            return self._request(frame, timeout)

    def _request(self, frame: Frame, timeout: float) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        req = {
            "id": frame.index,
            "scene": frame.scene,
            "pose": np.asarray(frame.pose, float).ravel().tolist(),
            "prefix": frame.prefix,
            "seed": int(frame.seed),
        }
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        box: list[str] = []
        reader = threading.Thread(
            target=lambda: box.append(self.proc.stdout.readline()), daemon=True
        )
        reader.start()
        reader.join(timeout)
        if reader.is_alive():
            self.proc.kill()
            self.proc.wait()  # dead before the pool looks at it again: the next frame restarts it
            raise TimeoutError(
                f"frame {frame.index}: no answer from the Blender worker in {timeout:g} s"
            )
        line = box[0] if box else ""
        if not line:
            code = self.proc.wait(timeout=30)
            raise RuntimeError(
                f"frame {frame.index}: Blender worker exited with code {code}; "
                f"last log lines: {self.tail()}"
            )
        return json.loads(line)

    def tail(self, n: int = 5) -> str:
        self.log.flush()
        try:
            lines = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return " | ".join(lines[-n:])

    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.alive():
            self.proc.kill()
            self.proc.wait()
        self.log.close()

    def stop(self) -> None:
        if self.alive():
            try:
                assert self.proc.stdin is not None
                self.proc.stdin.write("\n")
                self.proc.stdin.flush()
                self.proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self.log.close()


class WorkerPool:
    """A pool of Blender worker processes.

    Parameters
    ----------
    workers : int
        Number of processes.
    log_dir : str or Path
        Each worker's Blender console output goes to ``log_dir/worker_<k>.log``.
    frame_timeout : float
        Seconds after which a frame is given up and its worker killed and restarted.
    nice : int
        Niceness increment of the worker processes (0 = as the caller).

    Use as a context manager; ``render`` yields results in completion order.
    """

    def __init__(
        self, workers: int, log_dir: str | Path, frame_timeout: float = 900.0, nice: int = 0
    ) -> None:
        if workers < 1:
            raise ValueError(f"workers must be ≥ 1, got {workers}")
        if not bpy_available():
            raise BlenderUnavailableError(
                "bpy is not installed: pip install 'weldgroove[blender]' (in a checkout: pip install "
                "-e '.[blender]'; bpy needs Python 3.11)"
            )
        self.n = workers
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.timeout = frame_timeout
        self.env = dict(os.environ)
        # one OpenCV / BLAS thread per worker: Cycles gets its own thread count per job
        self.env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        self.nice = nice
        self._workers: list[_Worker | None] = [None] * workers
        self._lock = threading.Lock()
        self._closed = False

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        # Leaving on an error or an interrupt: kill the renders now rather than wait for them.
        self.close(kill=exc_type is not None)

    def close(self, kill: bool = False) -> None:
        """Stop the workers (``kill``: at once, abandoning their frames); no new ones start."""
        with self._lock:
            self._closed = True
            workers, self._workers = self._workers, [None] * self.n
        for w in workers:
            if w is not None:
                w.kill() if kill else w.stop()

    def _get(self, k: int) -> _Worker:
        with self._lock:
            if self._closed:
                raise RuntimeError("the worker pool is closed")
            return self._start(k)

    def _start(self, k: int) -> _Worker:
        w = self._workers[k]
        if w is None or not w.alive():
            if w is not None:
                w.stop()
            w = _Worker(self.log_dir / f"worker_{k}.log", self.env)
            if self.nice:
                try:
                    os.setpriority(
                        os.PRIO_PROCESS, w.proc.pid, os.getpriority(os.PRIO_PROCESS, 0) + self.nice
                    )
                except OSError:
                    pass  # not permitted: run at the caller's priority
            self._workers[k] = w
        return w

    def render(
        self, frames: Iterable[Frame], progress: Callable[[FrameResult], None] | None = None
    ) -> Iterator[FrameResult]:
        """Render frames on all workers; yield each result as it completes.

        Abandoning the iteration (``close()``) skips the frames not yet started; an exception
        thrown into it (an interrupt) also kills the workers and closes the pool.
        """
        if self._closed:
            raise RuntimeError("the worker pool is closed")
        cancel = threading.Event()
        todo: queue.Queue[Frame | None] = queue.Queue()
        done: queue.Queue[FrameResult] = queue.Queue()
        n_frames = 0
        for fr in frames:
            todo.put(fr)
            n_frames += 1
        for _ in range(self.n):
            todo.put(None)

        def run(k: int) -> None:
            while (fr := todo.get()) is not None:
                if cancel.is_set() or self._closed:  # every frame still gets its result
                    done.put(FrameResult(fr, False, {}, "not rendered: the render was stopped"))
                    continue
                t0 = time.perf_counter()
                try:
                    rep = self._get(k).request(fr, self.timeout)
                    if rep.get("ok"):
                        timings = {kk: float(v) for kk, v in rep.items() if kk.endswith("_s")}
                        timings["wall_s"] = time.perf_counter() - t0
                        res = FrameResult(fr, True, timings)
                    else:
                        res = FrameResult(fr, False, {}, str(rep.get("error", "unknown error")))
                except (RuntimeError, TimeoutError, OSError, ValueError) as exc:
                    res = FrameResult(fr, False, {}, str(exc))
                done.put(res)

        threads = [threading.Thread(target=run, args=(k,), daemon=True) for k in range(self.n)]
        for t in threads:
            t.start()
        try:
            for _ in range(n_frames):
                res = done.get()
                if progress is not None:
                    progress(res)
                yield res
        except GeneratorExit:
            cancel.set()  # the caller wants no more results: start no further frame
            raise
        except BaseException:
            # An interrupt or an error in the caller: no worker takes another frame.
            cancel.set()
            self.close(kill=True)
            raise
        for t in threads:
            t.join()
