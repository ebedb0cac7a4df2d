"""Gymnasium ids of the tasks, registered when `mjsoccer` is imported.

Registration needs only gymnasium; the environments (and MuJoCo) load when
``gym.make`` first builds one. So both forms work::

  import gymnasium as gym, mjsoccer
  env = gym.make("mjsoccer/ShootAvoid-v0")
  env = gym.make("mjsoccer.gym_envs:mjsoccer/ShootAvoid-v0")  # No import needed.

`register` is also the ``gymnasium.envs`` entry point in pyproject.toml, for
Gymnasium versions that load such plugins.
"""

GYM_IDS = {"mjsoccer/Shoot-v0": "shoot", "mjsoccer/Avoid-v0": "avoid",
           "mjsoccer/ShootAvoid-v0": "shoot_avoid"}
ENTRY_POINT = "mjsoccer.gym_envs:SoccerGymEnv"
VECTOR_ENTRY_POINT = "mjsoccer.adapters.gym_vector:SoccerVectorEnv"
"""``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``:
the batched simulator (`mjsoccer.adapters`), not N copies of the env."""


def register() -> None:
  """Registers the three environments with Gymnasium (idempotent)."""
  try:
    import gymnasium
  except ImportError:  # Gymnasium is a dependency; tolerate a stripped install.
    return
  for gym_id, task in GYM_IDS.items():
    if gym_id not in gymnasium.registry:
      gymnasium.register(gym_id, entry_point=ENTRY_POINT, vector_entry_point=VECTOR_ENTRY_POINT,
                         kwargs={"task": task}, max_episode_steps=None)
