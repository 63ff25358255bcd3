"""--env-kwargs parsing shared by train.py and evaluate.py."""

import pytest

from hexapod_env.rl.cli_args import env_kwargs


def test_env_kwargs_parses_a_json_object():
    assert env_kwargs('{"qp_every": 4, "speed": [0.1, 0.3]}') == {
        "qp_every": 4,
        "speed": [0.1, 0.3],
    }
    assert env_kwargs("{}") == {}


@pytest.mark.parametrize(
    ("text", "match"),
    [("{qp_every: 4}", "not valid JSON"), ("[1, 2]", "JSON object"), ("4", "JSON object")],
)
def test_env_kwargs_refuses_what_is_not_a_json_object(text, match):
    with pytest.raises(SystemExit, match=match):
        env_kwargs(text)


def test_env_kwargs_refuses_the_commands_own_keywords():
    with pytest.raises(SystemExit, match=r"may not set \['slope_deg', 'speed'\]"):
        env_kwargs('{"speed": 0.2, "slope_deg": 5, "qp_every": 4}', reserved=("speed", "slope_deg"))
    assert env_kwargs('{"qp_every": 4}', reserved=("speed",)) == {"qp_every": 4}
