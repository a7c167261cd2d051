"""TrackerConfig.from_dict: defaults, round trip of every field, and errors that name the
field, the value and what was expected."""

from __future__ import annotations

import tomllib

import pytest

from triswerve.control.config import TrackerConfig
from triswerve.control.factory import make_tracker
from triswerve.errors import ConfigError
from triswerve.robot.params import RobotParams


def test_empty_table_is_the_defaults() -> None:
    assert TrackerConfig.from_dict({}) == TrackerConfig()


def test_every_field_is_read() -> None:
    text = """
    model = "module"
    prediction_horizon = 12
    control_horizon = "np"
    increments = "error"
    linearisation = "frozen"
    solver = "piqp"
    slack_weight = 1e5
    [body]
    q = [1, 2, 3]
    r = [0.5, 0.5, 0.1]
    s = [0, 0, 0]
    [module]
    q = [4, 5, 6]
    r = [0.2, 0.3]
    s = [1, 2]
    compatibility = 100.0
    [dmpc]
    b0 = 1.1
    b1 = -0.5
    np_min = 4
    np_max = 20
    kappa_max = 3.0
    lookahead = 30
    control_horizon = "np"
    """
    c = TrackerConfig.from_dict(tomllib.loads(text))
    assert (c.model, c.prediction_horizon, c.control_horizon) == ("module", 12, None)
    assert (c.increments, c.linearisation, c.solver, c.slack_weight) == \
        ("error", "frozen", "piqp", 1e5)
    assert c.body.q == (1.0, 2.0, 3.0) and c.module.r == (0.2, 0.3) and c.module.s == (1, 2)
    assert c.module.compatibility == 100.0
    d = c.dmpc
    assert (d.b0, d.b1, d.np_min, d.np_max, d.kappa_max, d.lookahead, d.control_horizon) == \
        (1.1, -0.5, 4, 20, 3.0, 30, None)
    assert c.resolved_nc(7) == 7
    make_tracker(RobotParams.paper(), c, "dmpc")  # builds


@pytest.mark.parametrize("d,field,expected", [
    ({"body": {"q": [1.0, -2.0, 3.0]}}, "tracker.body.q[1]", ">= 0"),
    ({"body": {"r": [1.0, 0.0, 3.0]}}, "tracker.body.r[1]", "> 0"),
    ({"module": {"compatibility": -1}}, "tracker.module.compatibility", ">= 0"),
    ({"prediction_horizon": 5, "control_horizon": 8}, "tracker.control_horizon",
     "<= prediction_horizon"),
    ({"control_horizon": 12}, "tracker.control_horizon", "<= prediction_horizon"),
    ({"horizon": 10}, "tracker.horizon", "unknown field"),
    ({"body": {"w": [1, 2, 3]}}, "tracker.body.w", "unknown field"),
    ({"prediction_horizon": 10.5}, "tracker.prediction_horizon", "integer"),
    ({"prediction_horizon": "10"}, "tracker.prediction_horizon", "integer"),
    ({"prediction_horizon": True}, "tracker.prediction_horizon", "integer"),
    ({"model": "wheel"}, "tracker.model", "'body', 'module'"),
    ({"increments": 1}, "tracker.increments", "'total', 'error'"),
    ({"slack_weight": float("nan")}, "tracker.slack_weight", "finite"),
    ({"body": {"q": [1, 2]}}, "tracker.body.q", "3 numbers"),
    ({"body": "heavy"}, "tracker.body", "table"),
    ({"dmpc": {"np_min": 10, "np_max": 5}}, "tracker.dmpc.np_max", ">= np_min"),
    ({"dmpc": {"b0": 0}}, "tracker.dmpc.b0", "> 0"),
    ({"dmpc": {"lookahead": 0}}, "tracker.dmpc.lookahead", ">= 1"),
    ({"dmpc": {"control_horizon": "all"}}, "tracker.dmpc.control_horizon", "\"np\""),
])
def test_bad_values_name_the_field(d: dict, field: str, expected: str) -> None:
    with pytest.raises(ConfigError) as e:
        TrackerConfig.from_dict(d)
    msg = str(e.value)
    assert msg.startswith(field + ":") and expected in msg


def test_constructor_validates_too() -> None:
    with pytest.raises(ConfigError, match=r"tracker\.control_horizon"):
        TrackerConfig(prediction_horizon=4, control_horizon=5)
    with pytest.raises(ConfigError, match=r"tracker\.body\.r"):
        from triswerve.control.config import BodyWeights

        BodyWeights(r=(1.0, -1.0, 1.0))
