"""A TrackerConfig built in Python is validated like one read from TOML: a misspelt
option is refused, naming the field, instead of silently meaning something else."""

from __future__ import annotations

import pytest

from triswerve.control import qp
from triswerve.control.config import TrackerConfig
from triswerve.control.qp import DaqpSolver, register_solver
from triswerve.errors import ConfigError


@pytest.mark.parametrize(("field", "value"), [
    ("increments", "totl"), ("linearisation", "frozn"), ("model", "wheels"),
    ("solver", "osqp"), ("prediction_horizon", 0), ("prediction_horizon", 2.5),
    ("control_horizon", 0), ("slack_weight", -1.0), ("slack_weight", float("nan")),
    ("error_cap", 0.0),
])
def test_bad_values_are_refused_at_construction(field: str, value: object) -> None:
    with pytest.raises(ConfigError, match=rf"tracker\.{field}"):
        TrackerConfig(**{field: value})  # type: ignore[arg-type]


def test_a_registered_solver_may_be_named_in_the_config(monkeypatch) -> None:
    monkeypatch.setattr(qp, "SOLVERS", dict(qp.SOLVERS))  # registered for this test only
    register_solver("daqp-again", DaqpSolver)
    assert TrackerConfig(solver="daqp-again").solver == "daqp-again"
    assert TrackerConfig.from_dict({"solver": "daqp-again"}).solver == "daqp-again"


@pytest.mark.parametrize("kw,field", [
    ({"b0": -1.0}, "tracker.dmpc.b0"), ({"b1": float("nan")}, "tracker.dmpc.b1"),
    ({"np_min": 2.5}, "tracker.dmpc.np_min"), ({"kappa_max": 0.0}, "tracker.dmpc.kappa_max"),
    ({"lookahead": 0}, "tracker.dmpc.lookahead"),
    ({"control_horizon": "all"}, "tracker.dmpc.control_horizon"),
    ({"np_min": 10, "np_max": 5}, "tracker.dmpc.np_max"),
])
def test_dmpc_config_is_valid_by_construction(kw: dict, field: str) -> None:
    # Built in Python, not only read from TOML (from_dict only coerces and names the path).
    from triswerve.control.config import DmpcConfig

    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        DmpcConfig(**kw)
