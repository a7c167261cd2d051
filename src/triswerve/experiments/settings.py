"""What ``triswerve reproduce`` runs: the sweep sizes of the default, quick and tiny runs.

All three write the same files with the same columns; quick and tiny only use fewer
curvatures, horizons and weights, and shorter arcs.  The tiny setting exists for the
tests.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from triswerve.errors import ConfigError

PAPER_KAPPAS: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 3.5, 4.0, 4.5, 5.0)
"""The curvatures of the paper's Table 1 [1/m]."""


@dataclass(frozen=True)
class ReproductionSettings:
    """Sizes and fixed choices of one reproduction run."""

    name: str = "default"
    """``"default"``, ``"quick"`` or ``"tiny"`` (reported in the outputs)."""
    # -- Table 1 (constant-curvature arcs, fixed-Np MPC) ---------------------------
    kappas: tuple[float, ...] = PAPER_KAPPAS
    """Arc curvatures [1/m]."""
    table1_horizons: tuple[int, ...] = tuple(range(5, 21))
    """Fixed Np tried on every arc [steps] (Nc = Np); the search starts at the law's
    Np_min = 5 like the paper's table."""
    threshold_m: float = 0.01
    """Lateral-error threshold of the procedure [m] (the paper's 0.01 m): Np* is the
    smallest Np whose max |lateral error| on the arc stays below it."""
    extra_thresholds_m: tuple[float, ...] = (0.005, 0.02)
    """Further thresholds reported beside the main one [m] (sensitivity of Np*)."""
    arc_speed: float = 0.6
    """Cruise speed on every arc [m/s]: the fastest the robot can hold on the sharpest
    arc (5 1/m: lateral accel 1.8 of 2 m/s^2, yaw rate 3 of 4 rad/s)."""
    arc_lead_in: float = 1.0
    """Straight lead-in before each arc [m]."""
    arc_length: float = 1.5
    """Arc length [m]."""
    # -- horizon law ---------------------------------------------------------------
    np_min: int = 5
    """Np_min of the law (paper)."""
    np_max: int = 15
    """Np_max of the law (paper)."""
    kappa_max: float = 4.0
    """kappa_max of the law [1/m] (paper's complex curve); also the demand scale of our
    preview horizon."""
    preview_np_max: int = 20
    """Np_max of our preview-demand horizon [steps] (the longest horizon of Table 1)."""
    # -- MPC baseline of Table 2 -----------------------------------------------------
    baseline_np: int = 10
    """Np of the MPC baseline [steps] (the paper does not give it; the library default,
    midway between Np_min and Np_max)."""
    baseline_nc: int = 5
    """Nc of the MPC baseline [steps] (library default)."""
    # -- trade-off -------------------------------------------------------------------
    tradeoff_horizons: tuple[int, ...] = (5, 6, 8, 10, 12, 15, 20)
    """Fixed Np of the trade-off sweep [steps], each with Nc = Np and Nc = ``small_nc``."""
    small_nc: int = 5
    """The small fixed control horizon of the sweep [steps]."""
    dmpc_variants: tuple[str, ...] = ("DMPC", "DMPC Nc=Np", "DMPC no look-ahead",
                                      "DMPC own law", "Preview", "Preview own law")
    """DMPC variants of the trade-off (see
    :func:`triswerve.experiments.tradeoff.tradeoff_controllers`)."""
    r_scales: tuple[float, ...] = (0.01, 0.1, 1.0, 10.0, 100.0)
    """Factors on the default increment weights R (Q/R from 1e5 down to 10 on position):
    each controller is reported at its best factor (tuned) and the sweep is shown."""
    # -- runs ------------------------------------------------------------------------
    seed: int = 0
    """Seed of every run's plant noise (each task carries its own)."""
    extra_seeds: tuple[int, ...] = (1, 2)
    """Further noise seeds of the complex-curve MPC-vs-DMPC comparison (default weights,
    both semantics): how much of Table 2's difference is noise."""
    timing_repeats: int = 5
    """Interleaved serial replays of each timed Table-2 run, per accounting (the compute
    is the least disturbed one's, :mod:`~triswerve.experiments.timing`)."""
    tradeoff_timing_repeats: int = 5
    """Interleaved serial replays of each tuned trade-off controller, per accounting."""
    timed_experiments: tuple[str, ...] = ("complex",)
    """Table-2 experiments whose runs are timed ('total' semantics): those whose compute
    a finding compares (the trade-off's tuned controllers are timed as well)."""
    error_experiments: tuple[str, ...] = ("straight", "complex", "complex_tangent")
    """Table-2 experiments also run under the paper's error-increment semantics (every
    one is run under 'total')."""
    complex_steps: int | None = None
    """Truncate the complex curve to this many samples (None: the whole curve)."""
    straight_length: float | None = None
    """Length of the straight-line experiment [m] (None: the paper's 8 m built-in)."""

    def __post_init__(self) -> None:
        if not self.kappas or any(k < 0 for k in self.kappas):
            raise ConfigError(f"kappas: expected curvatures >= 0, got {self.kappas}")
        if not self.table1_horizons or min(self.table1_horizons) < 1:
            raise ConfigError(f"table1_horizons: expected Np >= 1, got {self.table1_horizons}")
        if not 1 <= self.np_min <= self.np_max:
            raise ConfigError(f"np_min/np_max: expected 1 <= np_min <= np_max, got "
                              f"{self.np_min}, {self.np_max}")
        if self.baseline_nc > self.baseline_np:
            raise ConfigError(f"baseline_nc: expected <= baseline_np ({self.baseline_np}), "
                              f"got {self.baseline_nc}")
        if not self.r_scales or min(self.r_scales) <= 0:
            raise ConfigError(f"r_scales: expected positive factors, got {self.r_scales}")
        if self.threshold_m <= 0:
            raise ConfigError(f"threshold_m: expected > 0, got {self.threshold_m}")
        for name in ("timed_experiments", "error_experiments"):
            bad = set(getattr(self, name)) - {"straight", "complex", "complex_tangent"}
            if bad:
                raise ConfigError(f"{name}: unknown {sorted(bad)}; expected straight, "
                                  f"complex or complex_tangent")
        if min(self.timing_repeats, self.tradeoff_timing_repeats) < 1:
            raise ConfigError(f"timing_repeats: expected >= 1, got {self.timing_repeats}, "
                              f"{self.tradeoff_timing_repeats}")

    @property
    def thresholds_m(self) -> tuple[float, ...]:
        """The main threshold followed by the extra ones [m]."""
        return (self.threshold_m, *self.extra_thresholds_m)


def default_settings() -> ReproductionSettings:
    """The full reproduction (minutes on a 2-core machine)."""
    return ReproductionSettings()


def quick_settings() -> ReproductionSettings:
    """``--quick``: 4 curvatures, 6 horizons, 4 trade-off horizons, one R (no tuning), two
    timing replays per accounting, on the complex curve only, the error-increment
    semantics on the complex curve only (what its findings use)."""
    return replace(ReproductionSettings(), name="quick", kappas=(0.0, 2.0, 4.0, 5.0),
                   table1_horizons=(5, 7, 9, 11, 13, 15), arc_length=1.0,
                   tradeoff_horizons=(5, 10, 15, 20), r_scales=(1.0,), timing_repeats=2,
                   tradeoff_timing_repeats=2, dmpc_variants=("DMPC", "Preview"),
                   timed_experiments=("complex",), error_experiments=("complex",),
                   extra_seeds=())


def tiny_settings() -> ReproductionSettings:
    """For tests: 2 curvatures, 2 horizons, a truncated complex curve, a short straight."""
    return replace(ReproductionSettings(), name="tiny", kappas=(0.0, 4.0),
                   table1_horizons=(5, 15), arc_lead_in=0.5, arc_length=0.8,
                   tradeoff_horizons=(5, 15), r_scales=(1.0,), timing_repeats=1,
                   tradeoff_timing_repeats=1, dmpc_variants=("DMPC", "Preview"),
                   complex_steps=600, straight_length=1.5, extra_seeds=(),
                   timed_experiments=("complex",))


PRESETS = {"default": default_settings, "quick": quick_settings, "tiny": tiny_settings}
"""Settings by name."""
