"""The one check that the ``[ros]`` extra is installed."""

from __future__ import annotations

from triswerve.errors import ConfigError

TYPESTORE = "ros2_jazzy"
"""Message definitions used to write bags (and to read bags that embed none): ROS 2
Jazzy, the current long-term-support distribution; the messages triswerve reads are the
same in Humble and later."""


def require_rosbags() -> None:
    """Raise a one-line ConfigError naming the extra when ``rosbags`` is missing."""
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise ConfigError(
            "ROS 2 bags need the rosbags package: pip install 'triswerve[ros]'"
        ) from None


def typestore():  # -> rosbags.typesys.store.Typestore (an optional dependency)
    """The :data:`TYPESTORE` message definitions."""
    require_rosbags()
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores(TYPESTORE))
