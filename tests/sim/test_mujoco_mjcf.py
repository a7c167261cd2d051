"""The generated MJCF is pinned: SHA-256 digests of ``build_mjcf``'s text for both robots,
plain, with a payload, and with a finer time step, a smaller floor and a drawn path.

The digests were taken before ``build_mjcf`` was cut into named steps (the refactor kept
every byte).  A deliberate change of the model changes them: check the physics tests,
then put the new digests here (``hashlib.sha256(build_mjcf(...).encode()).hexdigest()``).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from triswerve.robot.params import load_robot
from triswerve.sim.mujoco_model import ModelOptions, build_mjcf

OPTIONS = {
    "": None,
    "_payload": ModelOptions(payload_mass=2.5, payload_offset=(0.05, -0.02, 0.01)),
    "_path_ts": ModelOptions(timestep=0.001, floor_half_size=12.5,
                             reference_path=np.array([[0.0, 0.0], [0.5, 0.25], [1.0, 1.0]])),
}
DIGESTS = {
    "paper": "638da8de3e75e9da89c300e8e226316d751e0cd970b7fcd99bef3487cef682e9",
    "paper_path_ts": "72e94dcdfdc648f111f85810ca52ea26e1f6e0fc843f2d6bdd3f13c0182ca534",
    "paper_payload": "4aac1aa440cd07bca1513cd3e622159562a0498e85ed2616a70c75f688b3d6e1",
    "swerve4": "93166573e78a54a253c801d9a0af706f9366f792d4b73294bac1e810dbd8a209",
    "swerve4_path_ts": "e42dca110a58bf2109523b36f1eb4d66a5edbcdec45d4237941be118174437e5",
    "swerve4_payload": "4aee618e35b8edb25e2a3a419f1bb8a800d8b4c6a9858880f99ea7fe8f99d562",
}


@pytest.mark.parametrize("robot", ["paper", "swerve4"])
@pytest.mark.parametrize("suffix", sorted(OPTIONS))
def test_generated_model_is_byte_identical(robot: str, suffix: str) -> None:
    xml = build_mjcf(load_robot(robot), OPTIONS[suffix])
    assert hashlib.sha256(xml.encode()).hexdigest() == DIGESTS[robot + suffix]


def test_the_options_change_the_model() -> None:
    # The digests tell the variants apart: each option reaches the text.
    assert len(set(DIGESTS.values())) == len(DIGESTS)
    xml = build_mjcf(load_robot("paper"), OPTIONS["_path_ts"])
    assert xml.count("<site ") == 3 and 'timestep="0.001"' in xml
    assert 'name="payload"' in build_mjcf(load_robot("paper"), OPTIONS["_payload"])
