"""The batched simulator for the deep-RL ecosystem: a Gymnasium `VectorEnv`
(`gym_vector.SoccerVectorEnv`, also ``gymnasium.make_vec("mjsoccer/Shoot-v0",
vectorization_mode="vector_entry_point")``) and a Stable-Baselines3 `VecEnv`
(`sb3_vec.SoccerSB3VecEnv`, which needs the ``[deep]`` extra)."""
