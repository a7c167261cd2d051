"""Gymnasium environments over triswerve's plants and references (the ``[gym]`` extra:
``pip install 'triswerve[gym]'``).

:class:`TrackingEnv` is a trajectory-tracking task; :class:`TrackerPolicy` drives it
with any triswerve tracker (MPC / DMPC), the baseline a learned policy has to beat.
"""

from triswerve.errors import ConfigError

try:
    import gymnasium  # noqa: F401
except ImportError:
    raise ConfigError(
        "triswerve.gym needs the gymnasium package: pip install 'triswerve[gym]'"
    ) from None

from triswerve.gym.tracking_env import TrackerPolicy, TrackingEnv

__all__ = ["TrackerPolicy", "TrackingEnv"]
