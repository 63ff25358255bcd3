"""A saved policy as an agent: an SB3 model with its observation statistics, acting
deterministically, with a residual policy's correction added to its scheduled constant
(:mod:`hexapod_env.rl.residual`). It acts in :func:`hexapod_env.rl.episodes.run_episode` as
any agent does.
"""

from __future__ import annotations

from pathlib import Path


class PolicyAgent:
    """A saved SB3 model with its observation normalisation (deterministic actions).

    The files load on the first ``act`` (and again after unpickling), so an agent travels to
    a worker process or a Ray task as two paths, not as a model. ``check`` loads them once
    beforehand, so that a bad file is refused before any episode runs.

    Statistics are read by :func:`hexapod_env.rl.model_files.load_statistics`: a ``.npz`` holds no
    code; a ``.pkl`` is unpickled, which runs code (trusted files only). The model zip is a
    pickle too (see :mod:`hexapod_env.rl.model_files`).
    """

    def __init__(self, model_path: str | Path, vecnormalize_path: str | Path | None):
        self.model_path = Path(model_path)
        self.vecnormalize_path = Path(vecnormalize_path) if vecnormalize_path else None
        if not self.model_path.exists():
            raise ValueError(f"model_path {self.model_path} does not exist")
        if self.vecnormalize_path is not None and not self.vecnormalize_path.is_file():
            raise ValueError(f"vecnormalize_path {self.vecnormalize_path} does not exist")
        self.model = self.norm = self.residual = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "model": None, "norm": None, "residual": None}

    def __repr__(self) -> str:
        return f"PolicyAgent({str(self.model_path)!r})"

    def check(self, obs_shape=None, action_shape=None, env_id=None, structure=None) -> None:
        """Load the model and statistics once (then drop them); ValueError naming a bad file,
        a model whose observations or actions do not have the env's shapes, or a residual
        policy (:mod:`hexapod_env.rl.residual`) of another env id or observation layout
        (checked where ``env_id`` and ``structure``, the env's
        ``observation_structure``, are given)."""
        from hexapod_env.rl.model_files import check_policy_files
        from hexapod_env.rl.residual import residual_of

        model = check_policy_files(self.model_path, self.vecnormalize_path, obs_shape)
        if action_shape is not None:
            got = tuple(model.action_space.shape)
            if got != tuple(action_shape):
                raise ValueError(
                    f"model {self.model_path} acts with shape {got}, the env {tuple(action_shape)}"
                )
        residual = residual_of(model, f"model {self.model_path}")
        if residual is not None and env_id is not None and structure is not None:
            residual.check_env(env_id, structure, f"model {self.model_path}")

    def load(self) -> PolicyAgent:
        """Load the model, its residual and its statistics, where not loaded yet (``act``
        does on its first call); returns the agent."""
        if self.model is not None:
            return self
        import torch

        from hexapod_env.rl.model_files import load_model, load_statistics
        from hexapod_env.rl.residual import residual_of

        torch.set_num_threads(1)
        self.model = load_model(self.model_path)
        self.residual = residual_of(self.model, f"model {self.model_path}")
        if self.vecnormalize_path is not None:
            self.norm = load_statistics(self.vecnormalize_path)
        return self

    def act(self, obs):
        """The policy's deterministic action for an observation as the env gives it (a
        residual policy's correction added to its scheduled constant)."""
        self.load()
        seen = self.norm.normalize_obs(obs) if self.norm is not None else obs
        action, _ = self.model.predict(seen, deterministic=True)
        return action if self.residual is None else self.residual.action(obs, action)
