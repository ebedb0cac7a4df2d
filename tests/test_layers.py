"""The house's layers run one way: a room imports only rooms below it.

Every import of `mjsoccer/` counts, lazy ones inside functions included. A
room is a subpackage (``mjsoccer/tasks/``) or a top-level module
(``mjsoccer/stats.py``); a new room needs a floor here.
"""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "mjsoccer"

# From the bottom. A room may import its own modules and any room of a lower
# floor, never one of its own floor or above.
FLOORS = (
    ("gl_backend",),  # MUJOCO_GL, settled before anything imports MuJoCo.
    # Small shared modules: atomic writes, the refusals, the CLI helpers, the
    # paper's constants, the run folder's paths, a trial's own random draws, the
    # compiled kernels' decorator.
    ("atomic", "checks", "cli", "paper", "run_folder", "gym_registration", "trial_draws",
     "compiled"),
    # JSON and npz run files, the statistics, the package's own __init__.
    ("files", "stats", "mjsoccer"),
    ("wall_time",),  # A run folder's wall time over its invocations.
    ("perception", "recording"),
    ("learners",),
    # The simulated world, and the real robot's hardware room beside it: camera,
    # motors and the policy need perception, learners and recording, never MuJoCo.
    ("tasks", "realrobot", "replay"),
    ("rollout", "gym_envs"),  # The trial loop, episodes, greedy tests; Gymnasium.
    # The reference policies the default run tests beside the learned; the
    # batched simulator as Gymnasium's and Stable-Baselines3's vector envs.
    ("baselines", "adapters"),
    ("training",),
    ("deeprl",),  # The deep-RL reference agents, tested as the training tests are.
    ("studies", "sweep", "train"),
    ("bench", "hil"),  # The benchmarks; the real robot's loop against the simulator.
)
FLOOR = {room: level for level, rooms in enumerate(FLOORS) for room in rooms}


def _module_name(path: pathlib.Path) -> str:
  parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
  return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
  relative = pathlib.Path(*name.split("."))
  root = PACKAGE.parent
  return (root / relative).with_suffix(".py").exists() or (root / relative / "__init__.py").exists()


def _room(module: str) -> str:
  parts = module.split(".")
  return parts[1] if len(parts) > 1 else parts[0]


def _imports(path: pathlib.Path):
  """Every mjsoccer module that ``path`` imports, anywhere in it."""
  for node in ast.walk(ast.parse(path.read_text(), str(path))):
    if isinstance(node, ast.Import):
      for alias in node.names:
        if alias.name.split(".")[0] == "mjsoccer":
          yield alias.name, node.lineno
    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and (
        node.module.split(".")[0] == "mjsoccer"):
      for alias in node.names:
        full = f"{node.module}.{alias.name}"
        yield (full if _is_module(full) else node.module), node.lineno


def _edges():
  for path in sorted(PACKAGE.rglob("*.py")):
    source = _module_name(path)
    for target, line in _imports(path):
      yield path, line, _room(source), _room(target)


def test_every_room_has_a_floor():
  rooms = {_room(_module_name(path)) for path in PACKAGE.rglob("*.py")}
  assert rooms - set(FLOOR) == set(), "give each new room a floor in FLOORS"
  assert set(FLOOR) - rooms == set(), "a room of FLOORS no longer exists"


def test_imports_run_down_the_floors_only():
  upward = [f"{path.relative_to(PACKAGE.parent)}:{line}: {source} (floor {FLOOR[source]}) "
            f"imports {target} (floor {FLOOR[target]})"
            for path, line, source, target in _edges()
            if source != target and FLOOR[target] >= FLOOR[source]]
  assert upward == []


def test_the_hardware_room_does_not_reach_the_simulator():
  """The robot's host runs without MuJoCo: realrobot imports neither tasks nor training."""
  reaches = {target for _, _, source, target in _edges() if source == "realrobot"}
  assert not reaches & {"tasks", "rollout", "training", "hil"}


@pytest.mark.parametrize("source, target", [("perception", "tasks"), ("learners", "training")])
def test_the_check_sees_an_upward_import(tmp_path, source, target):
  """The floor check reads lazy imports too: a function-level import of a
  higher room is an upward edge."""
  path = tmp_path / "probe.py"
  path.write_text(f"def f():\n  from mjsoccer.{target} import x\n")
  (target_module, _), = _imports(path)
  assert FLOOR[_room(target_module)] > FLOOR[source]


@pytest.mark.slow
def test_the_robots_control_loop_loads_without_mujoco():
  import subprocess
  import sys
  code = ("import sys, mjsoccer.realrobot.run, mjsoccer.realrobot.link; "
          "loaded = [m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control')]; "
          "print(loaded); sys.exit(1 if loaded else 0)")
  result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=PACKAGE.parent, timeout=120)
  assert result.returncode == 0, result.stdout + result.stderr


def _hidden_modules(tree: ast.Module):
  """(line, function, name) where a function's own variable or argument has the
  name of a module it also reads attributes of: the module is out of reach there."""
  imported = set()
  for node in tree.body:
    if isinstance(node, ast.Import):
      imported |= {(alias.asname or alias.name).split(".")[0] for alias in node.names}
    elif isinstance(node, ast.ImportFrom):
      imported |= {alias.asname or alias.name for alias in node.names}
  for function in ast.walk(tree):
    if not isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef)):
      continue
    nodes = list(ast.walk(function))
    local = {n.id for n in nodes if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    local |= {n.arg for n in nodes if isinstance(n, ast.arg)}
    lazy = {alias.asname or alias.name.split(".")[0] for n in nodes
            if isinstance(n, (ast.Import, ast.ImportFrom)) for alias in n.names}
    for name in local & (imported | lazy):
      if any(isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id == name
             for n in nodes):
        yield function.lineno, function.name, name


def test_no_function_hides_a_module_it_uses():
  """A local ``tables = []`` in a function that calls ``tables.train_table``
  fails only when it runs; the moves of modules made such names."""
  hidden = [f"{path.relative_to(PACKAGE.parent)}:{line} {function}: {name}"
            for path in sorted(PACKAGE.rglob("*.py")) + sorted(PACKAGE.parent.joinpath(
                "tests").glob("*.py"))
            for line, function, name in _hidden_modules(ast.parse(path.read_text()))]
  assert hidden == []


def test_the_hidden_module_check_sees_one():
  tree = ast.parse("from mjsoccer.training import tables\n"
                   "def f():\n  tables = []\n  tables.train_table()\n")
  assert list(_hidden_modules(tree)) == [(2, "f", "tables")]


def test_only_simulated_learning_reads_the_privileged_poses():
  """The teacher's true poses (`mjsoccer.tasks.privileged`) exist in simulation
  only: no perception, learner, recording, real-robot, replay, hil or baseline
  module imports them, so no robot or camera-only policy can be fed them; the
  adapters offer them as a teacher's observation ('privileged'), whose agent
  the deep-RL report names a teacher."""
  readers = {source for _, _, source, target in _edges_to("mjsoccer.tasks.privileged")}
  assert readers <= {"tasks", "studies", "training", "adapters"}, readers


def _edges_to(module: str):
  for path in sorted(PACKAGE.rglob("*.py")):
    for target, line in _imports(path):
      if target == module:
        yield path, line, _room(_module_name(path)), target
