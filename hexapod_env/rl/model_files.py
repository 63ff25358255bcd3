"""Model files checked before use, and observation statistics in a format that holds no code.

Safety: a Stable-Baselines3 ``model.zip`` and a ``vecnormalize.pkl`` are Python pickles, and
unpickling a file runs whatever code its author put there. Load policies only from sources you
trust. This module narrows the risk:

- the VecNormalize statistics a policy needs are also written as ``vecnormalize.npz`` (plain
  arrays, read with ``allow_pickle=False``), which :func:`find_statistics` finds and
  :func:`load_statistics` reads by default; a ``.pkl`` is unpickled only when named outright;
- a policy folder may carry ``manifest.json`` (every shipped one does): the sha256 of every
  file in it, checked by :func:`verify_manifest` before any of them is loaded;
- :func:`check_policy_files` loads a model and its statistics once, before any episode runs,
  so a truncated, random or edited file is refused with its name and nothing else is written.

The SB3 zip itself still unpickles its ``data`` entry on load: the manifest guards the
shipped ones, nothing can make a zip from elsewhere safe.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexapod_env.experiments.provenance import sha256
from hexapod_env.resources import AGENTS
from hexapod_env.rl.run_folder import saved_beside

MANIFEST = "manifest.json"
"""Per policy folder: ``{"files": {name: sha256}}`` for every other file in it."""
STATS_NAME = "vecnormalize"
"""Stem of the statistics files beside a model (``.npz`` and ``.pkl``)."""


@dataclass(frozen=True)
class ObsStatistics:
    """VecNormalize's observation normalisation, as plain arrays (no pickle).

    ``normalize_obs`` computes exactly what ``VecNormalize.normalize_obs`` does.

    Attributes:
        mean: Running mean of each observation component [obs units].
        var: Running variance of each component [obs units²].
        count: Samples behind the running moments [-].
        clip_obs: Bound of the normalised observation [-].
        epsilon: Added to the variance before the square root [obs units²].
        norm_obs: Whether observations are normalised at all.
        ret_mean, ret_var, ret_count: Running moments of the discounted return [-]
            (kept so that a resume could rebuild VecNormalize; unused in evaluation).
        clip_reward: Bound of the normalised reward [-]. gamma: Discount of the return [-].
        norm_reward: Whether training rewards were normalised.
    """

    mean: np.ndarray
    var: np.ndarray
    count: float
    clip_obs: float
    epsilon: float
    norm_obs: bool = True
    ret_mean: float = 0.0
    ret_var: float = 1.0
    ret_count: float = 0.0
    clip_reward: float = 10.0
    gamma: float = 0.99
    norm_reward: bool = True

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        """The observation as the policy was trained to see it (float32)."""
        if not self.norm_obs:
            return np.array(obs, copy=True)
        z = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(z, -self.clip_obs, self.clip_obs).astype(np.float32)

    @classmethod
    def from_vecnormalize(cls, vec) -> ObsStatistics:
        """The statistics of an SB3 ``VecNormalize``."""
        return cls(
            mean=np.asarray(vec.obs_rms.mean, np.float64),
            var=np.asarray(vec.obs_rms.var, np.float64),
            count=float(vec.obs_rms.count),
            clip_obs=float(vec.clip_obs),
            epsilon=float(vec.epsilon),
            norm_obs=bool(vec.norm_obs),
            ret_mean=float(np.asarray(vec.ret_rms.mean).reshape(-1)[0]),
            ret_var=float(np.asarray(vec.ret_rms.var).reshape(-1)[0]),
            ret_count=float(vec.ret_rms.count),
            clip_reward=float(vec.clip_reward),
            gamma=float(vec.gamma),
            norm_reward=bool(vec.norm_reward),
        )

    def save(self, path: Path) -> Path:
        """Write the statistics as ``.npz`` (plain arrays)."""
        fields = {k: np.asarray(v) for k, v in self.__dict__.items()}
        with open(path, "wb") as f:
            np.savez(f, **fields)
        return Path(path)


def save_npz_beside(vec, pkl_path: str | Path) -> Path:
    """Write ``<stem>.npz`` beside a saved ``vecnormalize`` pickle, from the live VecNormalize."""
    return ObsStatistics.from_vecnormalize(vec).save(Path(pkl_path).with_suffix(".npz"))


def load_statistics(path: str | Path) -> ObsStatistics:
    """Observation statistics from ``.npz`` (never unpickled) or, named outright, ``.pkl``.

    Raises:
        ValueError: the file is missing, unreadable or holds no VecNormalize statistics
            (the message names the file).
    """
    import zipfile

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"statistics file {path} is a folder, not a file")
    if not path.is_file():
        raise ValueError(f"statistics file {path} does not exist")
    verify_manifest(path)
    if path.suffix == ".npz" and not zipfile.is_zipfile(path):
        raise ValueError(
            f"statistics file {path} is not an .npz archive (random bytes, truncated or "
            "another format); write it again with python -m hexapod_env.rl.ship_policy npz"
        )
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                raw = {k: z[k] for k in z.files}
            names = ObsStatistics.__dataclass_fields__
            stats = ObsStatistics(
                mean=raw["mean"].astype(np.float64),
                var=raw["var"].astype(np.float64),
                **{
                    k: (bool(v) if k.startswith("norm_") else float(v))
                    for k, v in raw.items()
                    if k in names and k not in ("mean", "var")
                },
            )
        except Exception as e:  # noqa: BLE001 - any corruption is reported with the file
            raise ValueError(f"statistics file {path} is not readable statistics: {e}") from None
    else:
        stats = ObsStatistics.from_vecnormalize(unpickle_vecnormalize(path))
    if stats.mean.ndim != 1 or stats.mean.shape != stats.var.shape or not stats.mean.size:
        raise ValueError(f"statistics file {path}: mean and var must be equal-length vectors")
    finite = np.isfinite(stats.mean).all() and np.isfinite(stats.var).all()
    eps_ok = math.isfinite(stats.epsilon) and stats.epsilon >= 0
    spread = eps_ok and (stats.var + stats.epsilon > 0).all()  # else obs / 0: NaN or inf
    if not (finite and (stats.var >= 0).all() and stats.clip_obs > 0 and spread):
        raise ValueError(
            f"statistics file {path}: mean and var must be finite with var >= 0, clip_obs > 0, "
            "a finite epsilon >= 0, and var + epsilon > 0 for every entry"
        )
    return stats


def unpickle_vecnormalize(path: Path):
    """A VecNormalize from its pickle (runs the pickle's code: trusted files only)."""
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(path, "rb") as f:
            vec = pickle.load(f)
    except Exception as e:  # noqa: BLE001 - a garbage file fails in many ways
        msg = f"statistics file {path} is not a VecNormalize pickle: {type(e).__name__}: {e}"
        raise ValueError(msg) from None
    if not isinstance(vec, VecNormalize):
        raise ValueError(f"statistics file {path} holds a {type(vec).__name__}, not VecNormalize")
    return vec


def beside(model_zip: Path, suffix: str) -> Path | None:
    """The statistics file with ``suffix`` saved with a model, or None: ``vecnormalize<suffix>``
    beside it, else a checkpoint's ``model_vecnormalize_<N>_steps<suffix>``."""
    return saved_beside(model_zip, STATS_NAME, suffix)


def find_statistics(model_zip: Path) -> Path | None:
    """The statistics to evaluate a model with by default: the ``.npz`` beside it, never a
    pickle (None where there is none)."""
    return beside(model_zip, ".npz")


def verify_manifest(path: str | Path) -> None:
    """Check a file against the ``manifest.json`` of its folder, where that folder has one.

    Raises:
        ValueError: the manifest lists no sha256 for the file, or the file's differs.
    """
    path = Path(path)
    manifest = path.parent / MANIFEST
    if not manifest.is_file():
        if is_shipped(path.parent):
            raise ValueError(
                f"{path} is in the shipped policy folder {path.parent}, which has no {MANIFEST}: "
                "its files cannot be checked; restore the folder (git checkout, or reinstall)"
            )
        return
    listed = read_manifest(manifest)
    if path.name not in listed:
        raise ValueError(f"{path} is not listed in {manifest}; it was not shipped with the policy")
    found = sha256(path)
    if found != listed[path.name]:
        raise ValueError(
            f"{path} has sha256 {found}, but {manifest} lists {listed[path.name]}: the file "
            "changed since it was shipped; restore it (git checkout, or reinstall) before use"
        )


def is_shipped(folder: Path) -> bool:
    """Whether ``folder`` is one of the package's shipped policy folders
    (``agents/pretrained/<id>/``), which must carry a manifest."""
    try:
        return Path(folder).resolve().parent == (AGENTS / "pretrained").resolve()
    except OSError:
        return False


def read_manifest(manifest: Path) -> dict[str, str]:
    """The ``{name: sha256}`` table of a ``manifest.json``.

    Raises:
        ValueError: the file is not JSON, or its ``files`` is not an object of strings.
    """
    try:
        listed = json.loads(Path(manifest).read_text())["files"]
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as e:
        raise ValueError(f"{manifest} is not a manifest: {type(e).__name__}: {e}") from None
    if not isinstance(listed, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in listed.items()
    ):
        raise ValueError(
            f'{manifest} is not a manifest: "files" must be an object of file name to sha256, '
            f"got {type(listed).__name__}"
        )
    return listed


def write_manifest(folder: Path) -> Path:
    """Write ``manifest.json``: the sha256 of every other file in ``folder``. The new
    manifest replaces the old one in a single rename, so the folder never lacks one."""
    folder = Path(folder)
    files = {p.name: sha256(p) for p in sorted(folder.iterdir()) if p.is_file()}
    files.pop(MANIFEST, None)
    files.pop(MANIFEST + ".new", None)
    path = folder / MANIFEST
    new = folder / (MANIFEST + ".new")
    new.write_text(json.dumps({"files": files}, indent=2) + "\n")
    new.replace(path)
    return path


def load_model(path: str | Path, device: str = "cpu"):
    """An SB3 PPO or SAC model from its zip (after the manifest check).

    Raises:
        ValueError: missing file, not a zip of either algorithm, or a zip whose entries
            do not load (truncated, random bytes, an edited ``data`` entry).
    """
    from stable_baselines3 import PPO, SAC

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"model {path} is a folder, not a model .zip")
    if not path.is_file():
        raise ValueError(f"model {path} does not exist")
    verify_manifest(path)
    errors = []
    for cls in (PPO, SAC):
        try:
            model = cls.load(str(path), device=device)
        except Exception as e:  # noqa: BLE001 - try the next algorithm class
            errors.append(f"{cls.__name__}: {type(e).__name__}: {e}")
        else:
            check_finite_weights(model, f"model {path}")
            return model
    raise ValueError(f"model {path} is not a loadable PPO or SAC model ({'; '.join(errors)})")


def nonfinite_weight(model) -> str | None:
    """The name of the model's first policy parameter with a NaN or infinite entry (a
    diverged run's), or None where all are finite."""
    import torch

    for name, p in model.policy.named_parameters():
        if not bool(torch.isfinite(p).all()):
            return name
    return None


def check_finite_weights(model, what: str) -> None:
    """Refuse a model whose policy has a NaN or infinite weight (:func:`nonfinite_weight`):
    its actions would be NaN.

    Raises:
        ValueError: naming ``what`` (the flag or file) and the first such parameter.
    """
    name = nonfinite_weight(model)
    if name is not None:
        raise ValueError(f"{what}: the policy's weights are not finite ({name})")


def check_policy_files(model_zip: Path, statistics: Path | None, obs_shape=None):
    """Load a policy's model and statistics once and check that they fit each other and the
    env's observation shape; returns the model loaded.

    Raises:
        ValueError: either file is refused (named), or the shapes differ.
    """
    model = load_model(model_zip)
    shape = tuple(model.observation_space.shape)
    if obs_shape is not None and shape != tuple(obs_shape):
        raise ValueError(
            f"model {model_zip} sees observations of shape {shape}, the env {obs_shape}"
        )
    if statistics is not None:
        stats = load_statistics(statistics)
        if stats.mean.shape != shape:
            raise ValueError(
                f"statistics file {statistics} has shape {stats.mean.shape}, "
                f"the model {model_zip} {shape}"
            )
    return model
