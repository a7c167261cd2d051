"""``triswerve fit-horizon``: fit the DMPC horizon law's b0, b1 to (kappa, Np*) samples."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from triswerve.cli.common import add_out_argument, out_folder

COMMAND = "fit-horizon"
HELP = "fit the DMPC horizon law (b0, b1) to kappa->Np samples; write JSON and a plot"
ORDER = 60


def register(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--table", type=Path, default=None, metavar="FILE.csv",
                        help="samples with header 'kappa,np' or 'kappa_per_m,np_star' "
                             "(default: the paper's Table 1); e.g. a reproduce run's "
                             "table1.csv, with --np-max 20 for the preview-demand law "
                             "(PreviewHorizon)")
    add_out_argument(parser)
    parser.add_argument("--np-min", type=int, default=5, help="Np at kappa = 0 (default 5)")
    parser.add_argument("--np-max", type=int, default=15, help="largest Np (default 15)")
    parser.add_argument("--kappa-max", type=float, default=4.0,
                        help="curvature scale of the law [1/m] (default 4.0)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from triswerve.control.horizon import HorizonLaw
    from triswerve.control.horizon_fit import (
        fit_gradient_descent,
        fit_least_squares,
        load_samples,
    )
    from triswerve.errors import ConfigError
    from triswerve.io import save_figure, write_json

    if not 1 <= args.np_min <= args.np_max:
        raise ConfigError(f"--np-min/--np-max: expected 1 <= np_min <= np_max, got "
                          f"{args.np_min}, {args.np_max}")
    if not (args.kappa_max > 0 and np.isfinite(args.kappa_max)):
        raise ConfigError(f"--kappa-max: expected a positive number [1/m], got {args.kappa_max}")
    out: Path = args.out
    with out_folder(args) as tmp:
        samples = load_samples(args.table)
        if samples.skipped:
            print(f"note: {samples.skipped} row(s) of {samples.source} without a horizon "
                  "(nan) left out", file=sys.stderr)
        kw = {"np_min": args.np_min, "np_max": args.np_max, "kappa_max": args.kappa_max}
        gd = fit_gradient_descent(samples.kappa, samples.np_star, **kw)
        ls = fit_least_squares(samples.kappa, samples.np_star, **kw)
        law = HorizonLaw(b0=ls.b0, b1=ls.b1, **kw)
        result = {
            "source": samples.source,
            "law": "Np = clamp(np_min + round(b0 (1 - exp(-b1 k/kappa_max)) / (1 - exp(-b1))"
                   " (np_max - np_min)), np_min, np_max)",
            "params": {**kw, "b0": ls.b0, "b1": ls.b1},
            "samples": {"kappa_per_m": samples.kappa, "np_star": samples.np_star,
                        "np_fitted": law.horizon(samples.kappa)},
            "gradient_descent": gd.as_dict(),
            "least_squares": ls.as_dict(),
            "methods_agree": {"b0_diff": abs(gd.b0 - ls.b0), "b1_diff": abs(gd.b1 - ls.b1)},
        }
        write_json(tmp / "horizon_fit.json", result)

        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        kk = np.linspace(0.0, max(float(samples.kappa.max()), args.kappa_max) * 1.05, 300)
        ax.plot(samples.kappa, samples.np_star, "ko", label=f"samples ({samples.source})")
        for fit, style in ((gd, "-"), (ls, "--")):
            f = HorizonLaw(b0=fit.b0, b1=fit.b1, **kw)
            ax.plot(kk, f.continuous(kk), style,
                    label=f"{fit.method}: b0={fit.b0:.4f}, b1={fit.b1:.4f}, "
                          f"rms={fit.residual_rms:.3f}")
        ax.step(kk, law.horizon(kk), where="post", color="0.5", lw=1,
                label="rounded and clamped law")
        ax.set_xlabel("curvature κ [1/m]")
        ax.set_ylabel("prediction horizon Np [steps]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        save_figure(fig, tmp / "horizon_fit.png", dpi=120, bbox_inches="tight")
    print(f"gradient descent: b0={gd.b0:.6f} b1={gd.b1:.6f} rms={gd.residual_rms:.4f} "
          f"({gd.iterations} iterations, converged={gd.converged})")
    print(f"least squares:    b0={ls.b0:.6f} b1={ls.b1:.6f} rms={ls.residual_rms:.4f} "
          f"({ls.iterations} evaluations, converged={ls.converged})")
    print(f"wrote {out / 'horizon_fit.json'} and {out / 'horizon_fit.png'}")
    return 0
