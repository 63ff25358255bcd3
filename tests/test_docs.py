"""The Python examples of the project's Markdown pages run as written (issue 19: every public
name that README.md or the docs show still works).

Each page's ```python blocks run in order in one fresh interpreter (later blocks of a page use
the earlier ones' imports), from an empty folder that links the repository's ``agents/`` and
``assets/`` (the examples name shipped files by their repository paths), so that what they
write (videos) stays there. docs/ray.md's example starts a Ray instance and trains PPO for three
iterations, longer than this suite affords: its names are imported here, and
tests/rl/test_ray.py trains the same RLlib setup for one iteration.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", "docs/envs.md", "agents/pretrained/ElSpiderBody-v1/README.md")
"""The pages whose examples run here."""
NOT_RUN = {"docs/ray.md": "trains PPO on a Ray instance (names imported below)"}
"""Pages with examples that do not run here, and why."""


def python_blocks(page: str) -> list[str]:
    """The page's ```python (or ```py) blocks, in order."""
    return re.findall(r"```py(?:thon)?\n(.*?)```", (ROOT / page).read_text(), re.S)


def markdown_pages() -> list[str]:
    """Every Markdown page git tracks, by its path in the repository."""
    listed = subprocess.run(
        ["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return listed.stdout.split()


def test_every_page_with_python_examples_is_run_or_says_why_not():
    pages = {page for page in markdown_pages() if python_blocks(page)}
    assert pages == set(PAGES) | set(NOT_RUN)


@pytest.mark.parametrize("page", PAGES)
def test_the_examples_run_as_written(page, tmp_path):
    script = "\n\n".join(python_blocks(page))
    assert script.strip(), f"{page} has no Python example"
    for shipped in ("agents", "assets"):
        (tmp_path / shipped).symlink_to(ROOT / shipped)
    run = subprocess.run(
        [sys.executable, "-c", script],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, f"{page}'s examples failed:\n{run.stderr[-3000:]}"


def test_the_ray_example_names_exist():
    from ray.rllib.algorithms.ppo import PPOConfig

    from hexapod_env.rl.rllib_envs import register_envs

    script = python_blocks("docs/ray.md")[0]
    assert "register_envs()" in script and "PPOConfig()" in script
    assert callable(register_envs) and hasattr(PPOConfig(), "env_runners")
