"""The MJCF models: they compile, are fully named, have the paper's sizes and
step cleanly for 10 s under random controls."""

import math
import pathlib
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from mjsoccer.tasks import model as names
from mjsoccer.tasks import soccer
from mjsoccer.tasks.physics import SoccerPhysics
from mjsoccer.tasks.physics import vertical_fov_deg

MODELS = pathlib.Path(__file__).resolve().parents[1] / "models"
VISIBLE_GROUP_MAX = 2  # MuJoCo's renderer shows geom groups 0-2 by default.
NAMED_TAGS = ("body", "joint", "geom", "camera", "site", "motor", "velocity",
              "position", "material", "light", "texture", "mesh")


@pytest.mark.parametrize("filename", ["field.xml", "robot.xml"])
def test_every_element_in_the_source_is_named(filename):
  root = ET.parse(MODELS / filename).getroot()
  defaults = {id(element) for default in root.iter("default") for element in default.iter()}
  unnamed = [element.tag for element in root.iter()
             if element.tag in NAMED_TAGS and id(element) not in defaults
             and not element.get("name")]
  assert unnamed == []


@pytest.mark.parametrize("task", list(soccer.TASK_KINDS))
def test_every_compiled_element_is_named(task):
  model = soccer.make_physics(soccer.TASK_KINDS[task]).model.ptr
  kinds = {mujoco.mjtObj.mjOBJ_BODY: model.nbody, mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
           mujoco.mjtObj.mjOBJ_GEOM: model.ngeom, mujoco.mjtObj.mjOBJ_CAMERA: model.ncam,
           mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu, mujoco.mjtObj.mjOBJ_MATERIAL: model.nmat}
  for kind, count in kinds.items():
    start = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # The world body.
    for index in range(start, count):
      assert mujoco.mj_id2name(model, kind, index), (kind, index)


def test_root_bodies_have_the_documented_names():
  model = soccer.make_physics(soccer.TASK_KINDS["shoot_avoid"]).model.ptr
  for body in ("robot/", "enemy/", "ball"):
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) >= 0, body


def _geom_size(model, name):
  return model.geom_size[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)]


def test_sizes_follow_the_paper():
  model = soccer.make_physics(soccer.TASK_KINDS["shoot_avoid"]).model.ptr
  assert _geom_size(model, "ball_geom")[0] * 2 == pytest.approx(0.06)
  shell = _geom_size(model, "robot/shell")
  assert (2 * shell[0], 2 * shell[1]) == pytest.approx((0.20, 0.16))
  # Goal mouth: inner faces of the posts 0.50 apart, crossbar underside at 0.10.
  left = model.geom_pos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "goal_post_left")]
  post = _geom_size(model, "goal_post_left")
  assert 2 * (abs(left[0]) - post[0]) == pytest.approx(0.50)
  bar_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "goal_crossbar")
  assert model.geom_pos[bar_id][2] - model.geom_size[bar_id][2] == pytest.approx(0.10)
  # Field: inner faces of the side walls 2.0 m apart.
  east = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall_east")
  assert 2 * (model.geom_pos[east][0] - model.geom_size[east][0]) == pytest.approx(2.0)


@pytest.mark.parametrize("width,height", [(160, 120), (80, 60), (120, 120)])
def test_robot_camera_spans_thirty_degrees_horizontally(width, height):
  fovy = math.radians(vertical_fov_deg(width, height))
  horizontal = 2 * math.degrees(math.atan(math.tan(fovy / 2) * width / height))
  assert horizontal == pytest.approx(30.0)


def test_enemy_is_painted_yellow_everywhere():
  model = soccer.make_physics(soccer.TASK_KINDS["shoot_avoid"]).model.ptr
  root = model.body_rootid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "enemy/")]
  for geom in range(model.ngeom):
    if model.geom_group[geom] > VISIBLE_GROUP_MAX:
      assert model.geom_rgba[geom][3] == 0  # A hidden contact shape.
      continue
    if model.body_rootid[model.geom_bodyid[geom]] == root:
      rgba = model.mat_rgba[model.geom_matid[geom]]
      assert tuple(rgba) == pytest.approx(names.ENEMY_RGBA)


@pytest.mark.parametrize("task", list(soccer.TASK_KINDS))
def test_scene_steps_ten_seconds_of_random_controls_without_warnings(task):
  physics = soccer.make_physics(soccer.TASK_KINDS[task])
  model, data = physics.model.ptr, physics.data.ptr
  rng = np.random.default_rng(0)
  steps = int(10.0 / model.opt.timestep)
  for step in range(steps):
    if step % 10 == 0:
      data.ctrl[:] = rng.uniform(-1, 1, model.nu) * names.MOTOR_SPEED
    mujoco.mj_step(model, data)
  assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
  warnings = {mujoco.mjtWarning(i).name: data.warning[i].number
              for i in range(len(data.warning)) if data.warning[i].number}
  assert warnings == {}


def test_robot_drives_forward_and_turns():
  physics = soccer.make_physics(soccer.TASK_KINDS["shoot"])
  physics.set_pose("robot", 0.0, -0.5, math.pi / 2)
  physics.set_pose("ball", 0.8, 0.8)
  physics.set_motors("robot", 1, 1)
  substeps = soccer.substeps_for(physics.model.opt.timestep)
  physics.step(30 * substeps)  # 1 s
  x, y, yaw = physics.pose("robot")
  assert 0.2 < y + 0.5 < 0.35  # about 0.26 m/s
  assert abs(x) < 0.02 and abs(yaw - math.pi / 2) < 0.05
  physics.set_motors("robot", -1, 1)
  physics.step(6 * substeps)  # 0.2 s, turning left in place
  assert physics.pose("robot")[2] > yaw + 0.4


def _scan_robot_enemy_contact(model, data):
  """Robot-enemy contact found by scanning data.contact, without the sensor."""
  root = model.body_rootid[model.geom_bodyid]
  robot = root == model.body_rootid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot/")]
  enemy = root == model.body_rootid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "enemy/")]
  pairs = data.contact.geom[:data.ncon]
  return bool(((robot[pairs[:, 0]] & enemy[pairs[:, 1]]) | (robot[pairs[:, 1]] & enemy[pairs[:, 0]])).any())


def test_contact_sensor_sees_every_robot_enemy_contact_and_leaves_the_dynamics_alone():
  scene = names.build_scene(with_ball=True, with_enemy=True)
  scene.find("sensor", names.ROBOT_ENEMY_CONTACT_SENSOR).remove()
  runs = []
  for xml in (names.scene_xml(with_ball=True, with_enemy=True), scene.to_xml_string()):
    physics = SoccerPhysics.from_xml_string(xml)
    model = physics.model.ptr
    physics.set_pose("robot", 0.0, -0.3, math.pi / 2)  # Facing the enemy, 0.4 m away.
    physics.set_pose("enemy", 0.0, 0.1, 0.0)
    physics.set_pose("ball", 0.6, 0.6)
    physics.set_motors("robot", 1, 1)
    trajectory, contacts = [], []
    for step in range(900):  # 3 s: they meet, the robot pushes, then the enemy flees.
      if step == 600:
        physics.set_motors("enemy", 1, 1)
      mujoco.mj_step(model, physics.data.ptr)
      trajectory.append(physics.data.qpos.copy())
      scanned = _scan_robot_enemy_contact(model, physics.data)
      if model.nsensor:
        assert physics.robot_enemy_contact() == scanned
      contacts.append(scanned)
    runs.append((model.nsensor, np.array(trajectory), contacts))
  assert [nsensor for nsensor, _, _ in runs] == [1, 0]
  np.testing.assert_array_equal(runs[0][1], runs[1][1])
  assert runs[0][2] == runs[1][2] and 30 < sum(runs[0][2]) < 900


def test_a_rolling_ball_stops_within_about_half_a_metre():
  """field.xml's rolling friction: 0.3 m/s of rolling stops in 0.4-0.8 m."""
  import mujoco

  from mjsoccer.tasks import model as names
  model = mujoco.MjModel.from_xml_string(names.scene_xml(with_ball=True, with_enemy=False))
  data = mujoco.MjData(model)
  ball = model.joint("ball_joint")
  robot = model.joint("robot/root/")
  qpos, dof = model.jnt_qposadr[ball.id], model.jnt_dofadr[ball.id]
  data.qpos[model.jnt_qposadr[robot.id]:model.jnt_qposadr[robot.id] + 3] = (-0.8, -0.8, 0.0)
  data.qpos[qpos:qpos + 3] = (0.0, -0.9, 0.03)
  data.qvel[dof:dof + 6] = (0.0, 0.3, 0.0, -0.3 / 0.03, 0.0, 0.0)  # Rolling along +y.
  mujoco.mj_forward(model, data)
  start = data.qpos[qpos + 1]
  mujoco.mj_step(model, data, 30 * soccer.substeps_for(model.opt.timestep) * 8)  # 8 s.
  assert abs(data.qvel[dof + 1]) < 0.01
  assert 0.4 < data.qpos[qpos + 1] - start < 0.8
