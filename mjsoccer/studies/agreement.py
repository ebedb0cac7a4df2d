"""How often projected states agree with rendered ones, and where they don't.

  python -m mjsoccer.studies.agreement --scenes 10000 --trajectory-steps 3000

Prints JSON: the fraction of frames whose S^g, S^r and S^c agree between
the rendered pipeline (render, segment, measure, quantise) and projection
(`mjsoccer.tasks.projected`, the same quantiser), over

* ``scenes``: still scenes of shoot_avoid, each perceived from a fresh
  memory: random placements, easy missions near the goal, the robot facing
  the goal from near, and the ball and the enemy close in front of the
  camera and near the image borders;
* ``trajectories``: trials of random actions against the paper's enemy,
  where the lost-left/right and occlusion memories carry over frames, and
  with them each memory design's (``--designs``: its S^g and S^c, the memory
  computed from each pipeline's own S^g history and the actions taken);

and a confusion table of the disagreements: which object code differs and
how (e.g. ``goal orientation front|left``: rendered "front", projected
"left"), counted over both sets.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from mjsoccer import cli
from mjsoccer import perception
from mjsoccer.perception import memory
from mjsoccer.perception import states
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_HEIGHT
from mjsoccer.perception.pipeline import DEFAULT_IMAGE_WIDTH
from mjsoccer.studies import output
from mjsoccer.tasks import model as names
from mjsoccer.tasks import placement
from mjsoccer.tasks import projected
from mjsoccer.tasks import soccer

TASK = "shoot_avoid"
SCENE_KINDS = ("random", "mission", "facing_goal", "close")
MISSION_DISTANCES_M = (0.2, 1.5)
# "close": the ball 0.135-0.5 m and the enemy 0.3-1.0 m ahead of the camera,
# within 20 / 22 degrees of the axis (the view's half-angle is 15).
CLOSE_BALL_RANGE_M = (0.135, 0.5)
CLOSE_ENEMY_RANGE_M = (0.3, 1.0)
CLOSE_BALL_BEARING_DEG = 20.0
CLOSE_ENEMY_BEARING_DEG = 22.0
# "facing_goal": the robot 0.15-0.85 m in front of the goal line, aiming
# within 20 degrees of the goal's centre.
FACING_GOAL_Y_M = (0.15, 0.85)
FACING_GOAL_X_M = 0.8
FACING_GOAL_AIM_DEG = 20.0
TRAJECTORY_TIME_LIMIT = 300
MAX_TRIES = 1000
SPACES = ("g", "r", "c")


def _inside_robot(robot, point, margin: float) -> bool:
  """Whether ``point`` (x, y) is within ``margin`` of the robot's footprint."""
  x, y, yaw = robot
  dx, dy = point[0] - x, point[1] - y
  ahead = dx * math.cos(yaw) + dy * math.sin(yaw)
  aside = -dx * math.sin(yaw) + dy * math.cos(yaw)
  return (abs(ahead) < names.ROBOT_HALF_LENGTH + margin
          and abs(aside) < names.ROBOT_HALF_WIDTH + margin)


def _on_field(xy, margin: float) -> bool:
  return max(abs(xy[0]), abs(xy[1])) <= names.FIELD_HALF_SIZE - margin


def _ahead(robot, distance: float, bearing: float):
  x, y, yaw = robot
  return (x + distance * math.cos(yaw + bearing),
          y + distance * math.sin(yaw + bearing))


def _close_poses(rng):
  for _ in range(MAX_TRIES):
    poses = placement.random_placement(rng, with_ball=True, with_enemy=True)
    robot = poses[names.ROBOT]
    ball = _ahead(robot, rng.uniform(*CLOSE_BALL_RANGE_M),
                  math.radians(rng.uniform(-1, 1) * CLOSE_BALL_BEARING_DEG))
    enemy = _ahead(robot, rng.uniform(*CLOSE_ENEMY_RANGE_M),
                   math.radians(rng.uniform(-1, 1) * CLOSE_ENEMY_BEARING_DEG))
    if (_inside_robot(robot, ball, names.BALL_RADIUS + 0.005)
        or not _on_field(ball, names.BALL_RADIUS)
        or not _on_field(enemy, names.ROBOT_RADIUS)
        or math.dist(enemy, robot[:2]) < 2 * names.ROBOT_RADIUS
        or math.dist(enemy, ball) < names.ROBOT_RADIUS + names.BALL_RADIUS):
      continue
    poses[names.BALL] = (*ball, 0.0)
    poses[names.ENEMY] = (*enemy, float(rng.uniform(-math.pi, math.pi)))
    return poses
  raise RuntimeError("no close scene found")


def _facing_goal_poses(rng):
  poses = placement.random_placement(rng, with_ball=True, with_enemy=True)
  for _ in range(MAX_TRIES):
    x = rng.uniform(-FACING_GOAL_X_M, FACING_GOAL_X_M)
    y = rng.uniform(*FACING_GOAL_Y_M)
    aim = math.atan2(names.GOAL_LINE_Y - y, -x)
    robot = (x, y, aim + math.radians(rng.uniform(-1, 1) * FACING_GOAL_AIM_DEG))
    if (_on_field((x, y), names.ROBOT_RADIUS)
        and not _inside_robot(robot, poses[names.BALL], names.BALL_RADIUS)
        and math.dist(poses[names.ENEMY][:2], (x, y)) >= 2 * names.ROBOT_RADIUS):
      poses[names.ROBOT] = robot
      return poses
  raise RuntimeError("no facing-goal scene found")


def scene_poses(rng: np.random.Generator, kind: str):
  """Poses {object: (x, y, yaw)} of one still scene of ``kind``."""
  if kind == "random":
    return placement.random_placement(rng, with_ball=True, with_enemy=True)
  if kind == "mission":
    return placement.random_placement(
        rng, with_ball=True, with_enemy=True,
        mission_distance=float(rng.uniform(*MISSION_DISTANCES_M)))
  if kind == "facing_goal":
    return _facing_goal_poses(rng)
  if kind == "close":
    return _close_poses(rng)
  raise ValueError(f"unknown scene kind {kind!r}; choose one of: "
                   f"{', '.join(SCENE_KINDS)}")


@dataclasses.dataclass
class Tally:
  """Agreeing frames per state space, and the disagreements' kinds."""

  frames: int = 0
  agree: collections.Counter = dataclasses.field(
      default_factory=collections.Counter)
  confusion: collections.Counter = dataclasses.field(
      default_factory=collections.Counter)

  def add(self, rendered, projected_percept) -> None:
    """Counts one frame (two objects with ball_code ... state_c)."""
    self.frames += 1
    for space in SPACES:
      key = f"state_{space}"
      self.agree[space] += int(getattr(rendered, key)) == int(
          getattr(projected_percept, key))
    for what in disagreements(rendered, projected_percept):
      self.confusion[what] += 1

  def rates(self) -> dict[str, float]:
    """Agreement per space: "g", "r", "c", and "<space>@<design>" if counted."""
    spaces = list(SPACES) + sorted(k for k in self.agree if k not in SPACES)
    return {space: self.agree[space] / max(1, self.frames) for space in spaces}


def _visible_parts(obj: str, code: int):
  """(position, size, orientation) names of a visible code."""
  if obj == "goal":
    rest, orientation = divmod(code, len(states.ORIENTATIONS))
    position, size = divmod(rest, len(states.SIZES))
    return (states.POSITIONS[position], states.SIZES[size],
            states.ORIENTATIONS[orientation])
  position, size = divmod(code, len(states.SIZES))
  return states.POSITIONS[position], states.SIZES[size], None


def _object_disagreements(obj: str, rendered: int, projected_code: int,
                          n_visible: int):
  if rendered == projected_code:
    return []
  seen = (rendered < n_visible, projected_code < n_visible)
  if seen == (True, True):
    found = []
    for part, a, b in zip(("position", "size", "orientation"),
                          _visible_parts(obj, rendered),
                          _visible_parts(obj, projected_code)):
      if a != b:
        found.append(f"{obj} {part} {a}|{b}")
    return found
  if seen[0] != seen[1]:
    return [f"{obj} visibility {'seen|unseen' if seen[0] else 'unseen|seen'}"]
  occluded = (rendered == states.BALL_OCCLUDED,
              projected_code == states.BALL_OCCLUDED) if obj == "ball" else (
                  False, False)
  if any(occluded):
    return [f"ball occlusion {'occluded|lost' if occluded[0] else 'lost|occluded'}"]
  return [f"{obj} lost side"]


def disagreements(rendered, projected_percept) -> list[str]:
  """Readable differences between two percepts' object codes."""
  found = []
  for obj, n_visible in (("ball", states.N_BALL_VISIBLE),
                         ("goal", states.N_GOAL_VISIBLE),
                         ("enemy", states.N_ENEMY_VISIBLE)):
    found += _object_disagreements(
        obj, int(getattr(rendered, f"{obj}_code")),
        int(getattr(projected_percept, f"{obj}_code")), n_visible)
  return found


def measure_scenes(n_scenes: int, seed: int = 0, width: int = DEFAULT_IMAGE_WIDTH,
                   height: int = DEFAULT_IMAGE_HEIGHT) -> Tally:
  """Renders and projects ``n_scenes`` still scenes (kinds in turn)."""
  env = soccer.load(TASK, seed=seed, image_width=width, image_height=height,
                    enemy_mode="static")
  env.reset()
  physics = env.physics
  rng = np.random.default_rng(seed)
  projector = projected.make_projector(physics, width, height)
  ids = projected.pose_ids(physics)
  rendered_perception = perception.Perception()
  sides = rng.integers(2, size=n_scenes)
  rendered, poses = [], {"cam_xpos": [], "cam_xmat": [], "ball_xpos": [],
                         "enemy_xpos": [], "enemy_xmat": []}
  for index in range(n_scenes):
    for name, (x, y, yaw) in scene_poses(
        rng, SCENE_KINDS[index % len(SCENE_KINDS)]).items():
      physics.set_pose(name, x, y, yaw)
    rendered_perception.reset(initial_side=int(sides[index]))
    rendered.append(rendered_perception(physics.render_robot_camera()))
    data = physics.data.ptr
    poses["cam_xpos"].append(data.cam_xpos[ids.camera].copy())
    poses["cam_xmat"].append(data.cam_xmat[ids.camera].copy())
    poses["ball_xpos"].append(data.xpos[ids.ball].copy())
    poses["enemy_xpos"].append(data.xpos[ids.enemy].copy())
    poses["enemy_xmat"].append(data.xmat[ids.enemy].copy())
  physics.close_renderers()
  batch = projected.features_from_poses(
      projector, **{key: np.array(value) for key, value in poses.items()})
  perceive = perception.BatchPerception(n_scenes=n_scenes)
  perceive.reset(initial_sides=sides)
  percepts = perceive(batch)
  tally = Tally()
  for index, percept in enumerate(rendered):
    tally.add(percept, perception.pipeline.percept_of(
        percepts, index, batch.scene(index)))
  return tally


def measure_trajectories(n_steps: int, seed: int = 0, width: int = DEFAULT_IMAGE_WIDTH,
                         height: int = DEFAULT_IMAGE_HEIGHT, designs: tuple[str, ...] = ()) -> Tally:
  """Random actions in the rendered env; each frame also projected. The
  tally's ``agree`` also counts ``"<space>@<design>"`` for each of ``designs``."""
  env = soccer.load(TASK, seed=seed, image_width=width, image_height=height,
                    time_limit_steps=TRAJECTORY_TIME_LIMIT)
  rng = np.random.default_rng(seed + 1)
  physics = env.physics
  projector = projected.make_projector(physics, width, height)
  ids = projected.pose_ids(physics)
  perceive = perception.BatchPerception(n_scenes=1)
  tally = Tally()
  specs = [memory.get_design(name) for name in designs]
  # What every design reads, kept apart for each pipeline.
  histories = {side: memory.PerceptHistory(1) for side in ("rendered", "projected")}
  timestep, action = env.reset(), None
  for _ in range(n_steps):
    if timestep.first():
      perceive.reset(initial_sides=env.task.initial_side)
    batch = projected.features_of_physics(projector, physics, ids)
    rendered = env.task.last_percept
    projected_percept = perception.pipeline.percept_of(perceive(batch), 0, batch.scene(0))
    tally.add(rendered, projected_percept)
    percepts = {"rendered": rendered, "projected": projected_percept}
    for side, percept in percepts.items():
      if timestep.first():
        histories[side].reset([0], [percept.state_g])
      else:
        histories[side].record([0], [percept.state_g], [action])
    for design in specs:
      extended = {}
      for side, percept in percepts.items():
        m = design.value(histories[side])
        extended[side] = (int(memory.extend(percept.state_g, m, design)[0]),
                          int(memory.extend(percept.state_c, m, design)[0]))
      for index, space in enumerate(("g", "c")):
        tally.agree[f"{space}@{design.name}"] += (extended["rendered"][index]
                                                   == extended["projected"][index])
    if timestep.last():
      timestep = env.reset()
    else:
      action = int(rng.integers(env.action_spec().num_values))
      timestep = env.step(np.int32(action))
  physics.close_renderers()
  return tally


def report(scenes: Tally, trajectories: Tally) -> dict:
  kinds = set(scenes.confusion) | set(trajectories.confusion)
  table = sorted(({"what": what, "scenes": scenes.confusion[what],
                   "trajectories": trajectories.confusion[what]}
                  for what in kinds),
                 key=lambda row: -(row["scenes"] + row["trajectories"]))
  return {"scenes": {"frames": scenes.frames, "agreement": scenes.rates()},
          "trajectories": {"frames": trajectories.frames,
                           "agreement": trajectories.rates()},
          "confusion": table}


def main(argv=None) -> int:
  parser = output.parser("agreement", __doc__)
  parser.add_argument("--scenes", type=int, default=10_000,
                      help="still scenes to render and project")
  parser.add_argument("--trajectory-steps", type=int, default=3000,
                      help="frames of random-action trials")
  parser.add_argument("--designs", default=(),
                      type=cli.choice_list("state design", [d for d in memory.DESIGNS
                                                            if d != memory.PAPER],
                                           allow_empty=True),
                      help="memory designs whose states the trajectories also compare, comma "
                           "list of: " + ", ".join(d for d in memory.DESIGNS if d != memory.PAPER))
  parser.add_argument("--seed", type=int, default=0, help="seed of the trajectories")
  parser.add_argument("--width", type=int, default=DEFAULT_IMAGE_WIDTH,
                      help="camera image width (px)")
  parser.add_argument("--height", type=int, default=DEFAULT_IMAGE_HEIGHT,
                      help="camera image height (px)")
  args = parser.parse_args(argv)
  scenes = measure_scenes(args.scenes, args.seed, args.width, args.height)
  designs = args.designs
  for design in designs:
    memory.get_design(design)  # A clear error before any rendering.
  trajectories = measure_trajectories(args.trajectory_steps, args.seed,
                                      args.width, args.height, designs)
  output.write(args.out, report(scenes, trajectories))
  return 0


if __name__ == "__main__":
  raise SystemExit(main())
