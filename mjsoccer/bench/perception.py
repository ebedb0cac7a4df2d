"""Times the whole perception (segment + features + quantise) on one frame.

  python -m mjsoccer.bench.perception
"""

from __future__ import annotations

import math
import time

from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH
from mjsoccer.perception.pipeline import Perception
from mjsoccer.perception.synthetic_frame import representative_frame

WARMUP_FRAMES = 50
TIMING_BATCHES = 5


def time_perception(width: int = 160, height: int = 120,
                    repeats: int = 2000) -> float:
  """Seconds per frame of `Perception` on `representative_frame`.

  The ``repeats`` frames run in `TIMING_BATCHES` batches and the fastest
  batch's mean is returned, as `timeit` advises: slower batches measure other
  processes on the machine, not perception.
  """
  if repeats < 1:
    raise ValueError(f"repeats must be >= 1; got {repeats}")
  image = representative_frame(width, height)
  perception = Perception()
  percept = perception(image)
  if not (percept.features.ball.visible and percept.features.goal.visible
          and percept.features.enemy.visible):
    raise RuntimeError("the benchmark frame must show all three objects; "
                       f"perceived {percept.label('c')}")
  for _ in range(WARMUP_FRAMES):
    perception(image)
  batch = max(1, repeats // TIMING_BATCHES)
  best = math.inf
  for _ in range(max(1, repeats // batch)):
    start = time.perf_counter()
    for _ in range(batch):
      perception(image)
    best = min(best, (time.perf_counter() - start) / batch)
  return best


def main() -> None:
  for scale in (1, 2):  # The default camera's image, and twice its size.
    width, height = scale * DEFAULT_IMAGE_WIDTH, scale * DEFAULT_IMAGE_HEIGHT
    seconds = time_perception(width, height)
    print(f"perception {width}x{height}: {seconds * 1e3:.3f} ms per frame")


if __name__ == "__main__":
  main()
