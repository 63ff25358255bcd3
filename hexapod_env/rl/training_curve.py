"""Plot a run's training curve (reward and episode CoT against env steps) from TensorBoard.

Usage: python -m hexapod_env.rl.training_curve runs/gait-ppo-0 [--out curve.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TAGS = (
    ("rollout/ep_rew_mean", "episode reward"),
    ("episode/cot", "episode CoT"),
    ("eval/mean_reward", "eval reward (held-out seeds)"),
)


def scalars(run: Path) -> dict[str, list[tuple[int, float]]]:
    """Every logged scalar of the run's TensorBoard folders, by tag, in step order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out: dict[str, list[tuple[int, float]]] = {}
    for folder in sorted((run / "tb").glob("*")):
        acc = EventAccumulator(str(folder))
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            out.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    return {k: sorted(v) for k, v in out.items()}


def plot(run: Path, out: Path) -> Path:
    data = scalars(run)
    fig, axes = plt.subplots(1, len(TAGS), figsize=(4.2 * len(TAGS), 3.4))
    for ax, (tag, label) in zip(axes, TAGS, strict=True):
        if tag in data:
            steps, values = zip(*data[tag], strict=True)
            ax.plot(steps, values, marker=".")
        ax.set(xlabel="env steps", title=label)
        ax.grid(alpha=0.3)
    fig.suptitle(run.name)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="run folder (with tb/)")
    p.add_argument("--out", type=Path, default=None, help="PNG (default <run>/curve.png)")
    args = p.parse_args(argv)
    print(plot(args.run, args.out or args.run / "curve.png"))


if __name__ == "__main__":
    main()
