"""The real robot: camera, policy and motors, and their emulator.

* `protocol`, `link`, `fake_robot`: the serial motor link (docs/protocol.md).
* `video`: camera frames and camera-loss detection.
* `calibrate`: colour thresholds fitted to a camera (a command).
* `policy`: trained Q-tables as a policy with held actions.
* `run`: the control loop (a command).
* `emulator`: a MuJoCo robot behind a pty and a camera (a command).
* `bench_hil`: the loop against the simulator, with figures (a command).

See docs/realrobot.md. The names below are imported on first use, so the
link and the protocol load without MuJoCo.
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
    "EmulatorConfig": "emulator", "RobotEmulator": "emulator",
    "LinkConfig": "link", "LinkLostError": "link", "MotorLink": "link",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
  module = _EXPORTS.get(name)
  if module is None:
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
  return getattr(importlib.import_module(f"{__name__}.{module}"), name)
