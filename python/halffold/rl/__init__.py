"""Online reinforcement learning on HalfFold with Stable-Baselines3 (``halffold rl``).

- :mod:`~halffold.rl.hyperparams`: the shipped hyperparameters (``hyperparams/{sac,td3,ppo,ddpg}.json``).
- :mod:`~halffold.rl.build`: the SB3 model on the native batch (``halffold.sb3.make_vec_env``).
- :mod:`~halffold.rl.callbacks`: evaluation on fixed seeds (final IoU) and safetensors checkpoints.
- :mod:`~halffold.rl.checkpoint`: save and load a policy without pickles.
- :mod:`~halffold.rl.train`: ``halffold rl train``; :mod:`~halffold.rl.evaluate`: ``halffold rl eval``.
- :mod:`~halffold.rl.agent`: a trained policy as an agent (:class:`PolicyAgent`, the bench factory
  :func:`~halffold.rl.agent.make_agent`).

Nothing here is imported by ``import halffold``; SB3 and torch load only when used.
"""
