"""Every input is checked where it enters: gym.make refuses a bad keyword argument, step a
bad action, each with a TypeError or ValueError naming it (issue 21, points 3-6)."""

import gymnasium as gym
import numpy as np
import pytest

import hexapod_env

IDS = (hexapod_env.GAIT_ENV_ID, hexapod_env.BODY_ENV_ID, hexapod_env.BODY_V1_ENV_ID)

BAD_KWARGS = [
    # point 3: qp_every
    ({"qp_every": 2.0}, TypeError, r"qp_every must be an integer within \[1, 100\]"),
    ({"qp_every": float("nan")}, TypeError, "qp_every must be an integer"),
    ({"qp_every": 100000}, ValueError, r"qp_every must be an integer within \[1, 100\]"),
    ({"qp_every": True}, TypeError, "qp_every"),
    # point 4: reward_weights
    ({"reward_weights": "string"}, TypeError, "reward_weights must be None, a RewardWeights"),
    ({"reward_weights": 5}, TypeError, "reward_weights must be None, a RewardWeights"),
    ({"reward_weights": []}, TypeError, "reward_weights must be None, a RewardWeights"),
    ({"reward_weights": {"velocity": 1.0}}, TypeError, "unknown keys.*velocity"),
    ({"reward_weights": {"cot": "1"}}, TypeError, "reward weight cot must be a real number"),
    # point 5: image size and camera
    ({"width": 0}, ValueError, r"width must be an integer within \[1, 1280\] pixels"),
    ({"height": -5}, ValueError, r"height must be an integer within \[1, 720\] pixels"),
    ({"width": 100000}, ValueError, r"width must be an integer within \[1, 1280\]"),
    ({"width": 64.5}, TypeError, "width must be an integer"),
    ({"camera": None}, TypeError, "camera must be a camera name"),
    ({"camera": "overhead"}, ValueError, r"camera must be one of \('track',\)"),
    ({"render_mode": "rgb"}, ValueError, "render_mode must be one of"),
    # point 6: numbers and ranges
    ({"speed": (0.1, 0.2, 0.3)}, TypeError, r"speed must be a number within \[0.05, 0.5\] m/s"),
    ({"speed": "0.1"}, TypeError, r"speed must be a number within \[0.05, 0.5\] m/s or a"),
    ({"speed": ("0.1", 0.2)}, TypeError, "speed must be a real number"),
    ({"speed": None}, TypeError, r"speed must be a number within .* or a \(low, high\) pair"),
    ({"speed": (0.3, 0.1)}, ValueError, "speed must be .* with low <= high"),
    ({"friction": "0.5"}, TypeError, r"friction must be a real number within \(0, 2\]"),
    ({"slope_deg": "5"}, TypeError, r"slope_deg must be a number within \[0, 30\] deg"),
    ({"slope_deg": True}, TypeError, "slope_deg must be a number within"),
    ({"slope_deg": (0, 35)}, ValueError, r"slope_deg must be within \[0, 30\] deg"),
    ({"kappa": "0.5"}, TypeError, r"kappa must be a real number within \[0, 1\]"),
    ({"kappa": 1j}, TypeError, "kappa must be a real number"),
    ({"reset_noise_scale": "0.01"}, TypeError, "reset_noise_scale must be a real number"),
    ({"reset_noise_scale": float("nan")}, ValueError, r"reset_noise_scale must be within"),
]


@pytest.mark.parametrize("kwargs, error, match", BAD_KWARGS)
@pytest.mark.parametrize("env_id", IDS)
def test_gym_make_refuses_bad_kwargs_naming_them(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make(env_id, **kwargs)


def test_the_bounds_themselves_are_accepted():
    env = gym.make(
        hexapod_env.BODY_ENV_ID,
        qp_every=np.int64(100),
        speed=[0.05, np.float32(0.5)],
        reward_weights={},
        width=1280,
        height=1,
        render_mode="rgb_array",
    )
    env.reset(seed=0)
    assert env.render().shape == (1, 1280, 3)
    assert env.unwrapped.walker_config.qp_every == 100


def test_human_rendering_without_a_display_says_so_at_make(monkeypatch):
    # Without the env's own check gym.make wraps it in Gymnasium's HumanRendering (pygame).
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="render_mode 'human' opens MuJoCo's viewer, which needs"):
        gym.make(hexapod_env.GAIT_ENV_ID, render_mode="human")
    # The modes offered on this machine leave it out, so check_env's render loop holds.
    env = gym.make(hexapod_env.GAIT_ENV_ID)
    assert "human" not in env.metadata["render_modes"]
    assert "rgb_array_list" in env.metadata["render_modes"]


@pytest.mark.parametrize(
    "action",
    [
        ["0.1"] * 4,
        np.array(["a", "b", "c", "d"]),
        [True, False, True, False],
        np.ones(4, bool),
        np.full(4, 0.1 + 0.2j),
        [0.1, 0.2, None, 0.0],
    ],
    ids=["str_list", "str_array", "bool_list", "bool_array", "complex", "object"],
)
def test_actions_that_are_not_real_numbers_are_refused(action):
    env = gym.make(hexapod_env.BODY_ENV_ID, qp_every=4)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="action must be an array of real numbers"):
        env.step(action)
    with pytest.raises(ValueError, match=r"action must be an array of shape \(4,\)"):
        env.step([[0.1, 0.2], [0.3]])
    # Integers are numbers: the zero action as ints walks as the float zero action does.
    assert env.step(np.zeros(4, int))[4]["termination_reason"] == ""


@pytest.mark.parametrize("env_id", [hexapod_env.GAIT_V1_ENV_ID, hexapod_env.BODY_V1_ENV_ID])
def test_step_before_reset_and_bad_options_are_refused_on_the_bare_env(env_id):
    """Without Gymnasium's wrappers (the class made directly, or ``.unwrapped``): a step
    before the first reset failed with an AttributeError deep in the env, and a reset's
    ``options`` of another type than a dict was silently ignored."""
    env = gym.make(env_id, qp_every=4).unwrapped
    zero = np.zeros(env.action_space.shape, np.float32)
    with pytest.raises(gym.error.ResetNeeded, match=r"call reset\(\) before step\(\)"):
        env.step(zero)
    with pytest.raises(TypeError, match="options must be None or a dict, got str"):
        env.reset(seed=0, options="x")
    env.reset(seed=0, options={})
    assert env.step(zero)[4]["termination_reason"] == ""
