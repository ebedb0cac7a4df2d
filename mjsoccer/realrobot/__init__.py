"""The real robot: camera, policy and motors (their emulator and HIL bench are
`mjsoccer.hil`).

* `protocol`, `link`, `fake_robot`: the serial motor link (docs/protocol.md).
* `video`: camera frames and camera-loss detection.
* `calibrate`: colour thresholds fitted to a camera (a command).
* `policy`: trained Q-tables as a policy with held actions.
* `run`: the control loop (a command).

See docs/realrobot.md. Nothing here imports MuJoCo; the names below are
imported on first use, so the link and the protocol load alone.
"""

import importlib

_EXPORTS = {
    "Camera": "video", "CameraConfig": "video", "CameraLostError": "video",
    "FrameSource": "video", "OpenCVSource": "video",
    "SyntheticSource": "video",
    "Calibration": "calibrate",
    "HeldPolicy": "policy", "LoadedPolicy": "policy",
    "PolicyMismatchError": "policy", "load_policy": "policy",
    "DryRunMotors": "run", "LoopConfig": "run", "RunReport": "run",
    "run_loop": "run",
    "LinkConfig": "link", "LinkLostError": "link", "MotorLink": "link",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
  module = _EXPORTS.get(name)
  if module is None:
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
  return getattr(importlib.import_module(f"{__name__}.{module}"), name)
