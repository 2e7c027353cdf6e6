"""A Blender worker process: ``python -m weldgroove.simulate.blender.worker``.

Reads one JSON request per line on stdin and answers one JSON line on its original stdout; Blender's
own console output is sent to stderr so that it cannot corrupt the replies. Requests::

    {"id": 7, "scene": "/tmp/x/scene_0003.npz", "pose": [16 floats, row-major T_world_sensor],
     "prefix": "/tmp/x/frame_000007", "seed": 1234}

Reply: ``{"id": 7, "ok": true, "render_s": ..., "ideal_s": ..., "build_s": ...}`` or
``{"id": 7, "ok": false, "error": "..."}``. The last scene is kept built, so consecutive frames of
one scene cost only their renders. An empty line or EOF ends the worker.
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback


def main() -> int:
    reply = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # Blender prints render progress on fd 1
    sys.stdout = sys.stderr
    from ._bpy import BlenderScene  # bpy is imported here, in the worker only
    from .job import SceneJob

    built: tuple[str, BlenderScene] | None = None
    for line in sys.stdin:
        line = line.strip()
        if not line:
            break
        req = json.loads(line)
        try:
            t0 = time.perf_counter()
            if built is None or built[0] != req["scene"]:
                built = (req["scene"], BlenderScene(SceneJob.load(req["scene"])))
            build_s = time.perf_counter() - t0
            import numpy as np

            pose = np.asarray(req["pose"], float).reshape(4, 4)
            timings = built[1].render(pose, req["prefix"], int(req["seed"]) % (2**31))
            reply.write(
                json.dumps({"id": req["id"], "ok": True, "build_s": build_s, **timings}) + "\n"
            )
        except Exception as exc:  # a failed frame is reported, the worker goes on
            traceback.print_exc()
            reply.write(
                json.dumps({"id": req["id"], "ok": False, "error": f"{type(exc).__name__}: {exc}"})
                + "\n"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
