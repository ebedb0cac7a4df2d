"""Assembles the soccer scenes from `models/` and names their elements.

The scene is `field.xml` with `robot.xml` attached on a free joint as the
learner (``robot/``) and, where the task has one, again as the yellow enemy
(``enemy/``). The avoid task has no ball. Scenes with the enemy carry a contact
sensor that counts the robot-enemy contacts found at each physics step.
"""

from __future__ import annotations

import functools
import importlib.resources
import pathlib

from dm_control import mjcf

# Model element names, looked up once by the physics.
ROBOT = "robot"
ENEMY = "enemy"
BALL = "ball"
BODY_NAMES = {ROBOT: "robot/", ENEMY: "enemy/", BALL: "ball"}
FREE_JOINT_NAMES = {ROBOT: "robot/root/", ENEMY: "enemy/root/", BALL: "ball_joint"}
ROBOT_CAMERA = "robot/eye"
ENEMY_CAMERA = "enemy/eye"
OVERHEAD_CAMERA = "overhead"
MOTORS = {ROBOT: ("robot/left_motor", "robot/right_motor"),
          ENEMY: ("enemy/left_motor", "enemy/right_motor")}
# robot.xml's body that holds every geom of a robot, in each attached robot.
CHASSIS = "chassis"
CHASSIS_NAMES = {ROBOT: f"{ROBOT}/{CHASSIS}", ENEMY: f"{ENEMY}/{CHASSIS}"}
# Number of contacts between the robot's and the enemy's chassis subtrees (0: none).
ROBOT_ENEMY_CONTACT_SENSOR = "robot_enemy_contact"

ENEMY_RGBA = (0.95, 0.8, 0.1, 1.0)

# Field geometry in metres (field.xml); the origin is the field's centre and +y
# points at the goal.
FIELD_HALF_SIZE = 1.0
GOAL_LINE_Y = 1.0
GOAL_HALF_WIDTH = 0.25
GOAL_DEPTH = 0.15
BALL_RADIUS = 0.03
ROBOT_HALF_LENGTH = 0.10
ROBOT_HALF_WIDTH = 0.08
# Radius of the circle that encloses a robot's footprint.
ROBOT_RADIUS = (ROBOT_HALF_LENGTH**2 + ROBOT_HALF_WIDTH**2) ** 0.5
# Wheel speed (rad/s) of a "forward" motor command: 10 rad/s x 0.03 m wheel
# radius = 0.3 m/s unloaded (about 0.26 m/s measured on the floor).
MOTOR_SPEED = 10.0


def models_dir():
  """The folder holding field.xml and robot.xml (package data when installed)."""
  try:
    return importlib.resources.files("mjsoccer.models")
  except ModuleNotFoundError:  # A source checkout imported without installing.
    return importlib.resources.files("mjsoccer").joinpath("..", "models")


def _read_model(filename: str, folder=None):
  path = (models_dir() if folder is None else pathlib.Path(folder)) / filename
  if not path.is_file():
    if folder is not None:
      raise FileNotFoundError(
          f"MJCF model {filename!r} not found in {folder}; give a folder that holds "
          "field.xml and robot.xml (a copy of mjsoccer's models/)")
    raise FileNotFoundError(
        f"MJCF model {filename!r} not found in {path.parent}; reinstall mjsoccer "
        "(pip install -e .) so its models/ folder ships with the package")
  with importlib.resources.as_file(path) as real_path:
    return mjcf.from_path(str(real_path))


def build_scene(*, with_ball: bool, with_enemy: bool, models=None) -> mjcf.RootElement:
  """The MJCF scene: field and robot, plus the ball and the enemy if asked.

  ``models``: a folder with other ``field.xml`` and ``robot.xml`` (e.g. an
  older commit's, for `mjsoccer.bench --compare-models`); None: the package's.
  """
  field = _read_model("field.xml", models)
  if not with_ball:
    field.find("body", BALL).remove()
  chassis = {}
  for name in [ROBOT] + ([ENEMY] if with_enemy else []):
    robot = _read_model("robot.xml", models)
    robot.model = name
    if name == ENEMY:
      # Yellow from every side: paint every material of the robot.
      for material in robot.find_all("material"):
        material.rgba = ENEMY_RGBA
    frame = field.worldbody.attach(robot)
    frame.add("freejoint", name="root")
    chassis[name] = robot.find("body", CHASSIS)
  if with_enemy:
    # Computed at the position stage from the contacts of each step; it reads
    # the dynamics and does not change them.
    field.sensor.add("contact", name=ROBOT_ENEMY_CONTACT_SENSOR, subtree1=chassis[ROBOT],
                     subtree2=chassis[ENEMY], data="found", num=1)
  return field


@functools.lru_cache(maxsize=None)
def scene_xml(*, with_ball: bool, with_enemy: bool, models: str | None = None) -> str:
  """The compiled-ready XML string of a scene (cached: it never changes)."""
  return build_scene(with_ball=with_ball, with_enemy=with_enemy,
                     models=models).to_xml_string()
