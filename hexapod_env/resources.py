"""Where the package's data lies: the robot's MJCF and the shipped policies.

The source tree keeps them at its top level, as ``assets/`` (MJCF, Menagerie layout) and
``agents/`` (shipped policies and hyperparameter files); a wheel installs the same folders
inside the package, as ``hexapod_env/assets`` and ``hexapod_env/agents``
(``pyproject.toml`` maps them), so only ``hexapod_env`` lands at the top of site-packages.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_dir(name: str, marker: str) -> Path:
    """The folder ``name`` of the installed package, else of the source tree around it.

    Args:
        name: ``"assets"`` or ``"agents"``.
        marker: A path inside the folder that tells it apart from an unrelated one.

    Raises:
        FileNotFoundError: Neither place holds it (a broken install).
    """
    for base in (_PACKAGE, _PACKAGE.parent):
        if (base / name / marker).exists():
            return base / name
    raise FileNotFoundError(
        f"hexapod_env's {name}/ folder is missing (looked in {_PACKAGE} and {_PACKAGE.parent}): "
        "reinstall the package"
    )


ASSETS = data_dir("assets", "elspider/elspider.xml")
"""The MJCF folder: ``elspider/`` holds the robot, its scene, README and LICENSE."""
AGENTS = data_dir("agents", "hyperparams")
"""Shipped policies (``pretrained/<env id>/``) and hyperparameters (``hyperparams/*.yml``)."""
