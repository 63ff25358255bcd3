"""Random search over a residual policy's last layer (``python -m hexapod_env.rl.search``),
through its command line: results, resume, refusals."""

import json

import numpy as np
import pytest
from test_scheduled import short_run, table_file

from hexapod_env.rl.model_files import load_model
from hexapod_env.rl.residual import residual_of
from hexapod_env.rl.search import STATE_FILE, last_layer, main


@pytest.fixture(scope="module")
def start(tmp_path_factory):
    """A residual policy at zero correction (its value warm-up only)."""
    root = tmp_path_factory.mktemp("search")
    table = table_file(root)
    run, _ = short_run(root, "run", "--residual-of", str(table), "--clone-episodes", "2")
    return run / "cloned" / "model.zip"


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """A fresh PPO model of Body-v1 that is no residual policy."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    path = tmp_path_factory.mktemp("plain") / "plain.zip"
    env = gym.make("hexapod_env/ElSpiderBody-v1")
    PPO("MlpPolicy", env, n_steps=8, batch_size=8).save(path)
    env.close()
    return path


def cli(model, out, *extra):
    args = ["--model", str(model), "--out", str(out), "--speeds", "0.1", "--slopes", "0"]
    args += ["--directions", "2", "--top", "1", "--max-steps", "5", "--no-progress"]
    return [*args, "--env-kwargs", json.dumps({"qp_every": 4}), *extra]


def state(out):
    with np.load(out / STATE_FILE) as z:
        return z["theta"], z["best_theta"], json.loads(str(z["meta"]))


def test_a_search_logs_each_iteration_and_saves_its_best_model(start, tmp_path):
    out = tmp_path / "s"
    assert main(cli(start, out, "--iterations", "2")) == 0
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in log] == [1, 2] and log[0]["change_pct"] == 0.0
    theta, best, meta = state(out)
    assert meta["iteration"] == 2 and meta["best"]["score"] >= log[0]["score"]
    assert not np.array_equal(theta, last_layer(load_model(start)))  # it moved
    model = load_model(out / "model.zip")
    np.testing.assert_allclose(last_layer(model), best, atol=1e-6)  # float32 in the model
    assert residual_of(model, "searched") is not None  # still a residual policy
    assert (out / "vecnormalize.npz").is_file()


def test_a_resumed_search_walks_as_an_uninterrupted_one(start, tmp_path):
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert main(cli(start, whole, "--iterations", "2")) == 0
    assert main(cli(start, halves, "--iterations", "1")) == 0
    with open(halves / "log.jsonl", "a") as f:  # as if stopped after a log line, before its state
        f.write('{"iteration": 2, "half": true}\n')
    assert main(cli(start, halves, "--iterations", "2", "--resume")) == 0
    assert (halves / "log.jsonl").read_text() == (whole / "log.jsonl").read_text()
    for a, b in zip(state(whole)[:2], state(halves)[:2], strict=True):
        np.testing.assert_array_equal(a, b)


def test_bad_searches_are_refused(start, plain, tmp_path):
    with pytest.raises(SystemExit, match="not a residual policy"):
        main(cli(plain, tmp_path / "a"))
    with pytest.raises(SystemExit, match=r"top must be within \[1, directions=2\]"):
        main(cli(start, tmp_path / "b", "--top", "3"))
    with pytest.raises(SystemExit, match=r"noise must be finite and > 0"):
        main(cli(start, tmp_path / "c", "--noise", "nan"))
    with pytest.raises(SystemExit, match="--speeds"):
        main([*cli(start, tmp_path / "d"), "--speeds", "9"])
    out = tmp_path / "e"
    assert main(cli(start, out, "--iterations", "1")) == 0
    with pytest.raises(SystemExit, match="exists; pass --resume"):
        main(cli(start, out, "--iterations", "1"))
    with pytest.raises(SystemExit, match="only --iterations may change"):
        main(cli(start, out, "--iterations", "2", "--resume", "--noise", "0.5"))
    with pytest.raises(SystemExit, match="no search state"):
        main(cli(start, tmp_path / "f", "--resume"))
    with pytest.raises(SystemExit, match=r"--env-kwargs: \['speed'\] are set by the search"):
        main([*cli(start, tmp_path / "g"), "--env-kwargs", '{"speed": 0.2}'])
    with pytest.raises(SystemExit, match="--env-kwargs .*nonsense"):
        main([*cli(start, tmp_path / "h"), "--env-kwargs", '{"nonsense": 1}'])
    with pytest.raises(SystemExit, match="--max-steps must be >= 1, got 0"):
        main([*cli(start, tmp_path / "i"), "--max-steps", "0"])
    for name in "bcdfghi":  # nothing written for a refused search
        assert not (tmp_path / name).exists()


def test_a_search_from_a_checkpoint_saves_the_checkpoint_statistics(start, tmp_path):
    checkpoint = sorted((start.parent.parent / "checkpoints").glob("model_*_steps.zip"))[-1]
    out = tmp_path / "s"
    assert main(cli(checkpoint, out, "--iterations", "1")) == 0
    assert (out / "vecnormalize.npz").is_file() and (out / "vecnormalize.pkl").is_file()


def test_the_score_takes_the_mean_or_the_worst_change_and_charges_speed_and_falls():
    from hexapod_env.rl.search import SearchConfig, score

    walked = [(0.99, 0.0, False), (1.02, 0.01, False), (0.97, 0.06, False)]
    base = [1.0, 1.0, 1.0]
    mean = SearchConfig(model="m", speed_margin=0.05)
    worst = SearchConfig(model="m", speed_margin=0.05, objective="worst")
    s_mean, c_mean = score(walked, base, mean)
    s_worst, c_worst = score(walked, base, worst)
    assert c_mean == pytest.approx(-2 / 3) and c_worst == pytest.approx(2.0)
    assert s_mean == pytest.approx(2 / 3 - 1.0) and s_worst == pytest.approx(-2.0 - 1.0)
    fell = score([(0.5, 0.0, True)], [1.0], mean)[0]
    assert fell == pytest.approx(50.0 - 10.0)
    with pytest.raises(ValueError, match=r"objective must be one of \('mean', 'worst'\)"):
        SearchConfig(model="m", objective="median")


def test_a_reference_that_is_no_residual_policy_is_refused(start, plain, tmp_path):
    with pytest.raises(SystemExit, match="--reference .*not a residual policy"):
        main(cli(start, tmp_path / "a", "--reference", str(plain)))
    with pytest.raises(SystemExit, match="--reference nowhere.zip: no such file"):
        main(cli(start, tmp_path / "b", "--reference", "nowhere.zip"))
