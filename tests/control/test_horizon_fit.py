"""Fitting the horizon law: both methods recover the law's own parameters and agree on
the paper's Table 1; the fit-horizon command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from triswerve.cli import main
from triswerve.control.config import DmpcConfig
from triswerve.control.horizon import HorizonLaw
from triswerve.control.horizon_fit import fit_gradient_descent, fit_least_squares, load_samples
from triswerve.errors import ConfigError


@pytest.mark.parametrize("b0,b1", [(1.0, 0.4), (1.2, 2.0), (0.9, -1.0), (1.05, 5.0), (1.0, 0.0)])
def test_both_methods_recover_the_law(b0: float, b1: float) -> None:
    kappa = np.linspace(0.0, 5.0, 21)
    target = HorizonLaw(b0=b0, b1=b1).continuous(kappa)  # noise-free samples
    gd = fit_gradient_descent(kappa, target)
    ls = fit_least_squares(kappa, target)
    assert gd.converged and ls.converged
    # Gradient descent stops at |dphi/db| < 1e-6: parameters to ~1e-6 relative.
    assert gd.b0 == pytest.approx(b0, abs=1e-5) and gd.b1 == pytest.approx(b1, abs=1e-5)
    assert ls.b0 == pytest.approx(b0, abs=1e-9) and ls.b1 == pytest.approx(b1, abs=1e-9)
    assert gd.residual_rms < 1e-6 and ls.residual_rms < 1e-9


def test_methods_agree_on_paper_table_and_defaults_are_that_fit() -> None:
    s = load_samples()
    gd = fit_gradient_descent(s.kappa, s.np_star)
    ls = fit_least_squares(s.kappa, s.np_star)
    assert gd.converged and ls.converged
    assert gd.b0 == pytest.approx(ls.b0, abs=1e-6) and gd.b1 == pytest.approx(ls.b1, abs=1e-5)
    assert gd.residual_rms == pytest.approx(ls.residual_rms, rel=1e-6)
    assert ls.residual_rms < 0.3  # steps: Table 1 is nearly on the law
    d = DmpcConfig()
    assert d.b0 == pytest.approx(ls.b0, abs=1e-4) and d.b1 == pytest.approx(ls.b1, abs=1e-4)


def test_fit_horizon_cli_writes_both_files(tmp_path) -> None:
    table = tmp_path / "t.csv"
    kap = np.linspace(0, 4, 9)
    np_ = HorizonLaw(b0=1.0, b1=1.0).continuous(kap)
    table.write_text("kappa,np\n" + "".join(f"{k},{n}\n" for k, n in zip(kap, np_, strict=True)))
    assert main(["fit-horizon", "--table", str(table), "--out", str(tmp_path / "o")]) == 0
    data = json.loads((tmp_path / "o" / "horizon_fit.json").read_text())
    assert data["least_squares"]["b1"] == pytest.approx(1.0, abs=1e-8)
    assert data["gradient_descent"]["b0"] == pytest.approx(1.0, abs=1e-5)
    assert (tmp_path / "o" / "horizon_fit.png").stat().st_size > 1000
    assert main(["fit-horizon", "--out", str(tmp_path / "p")]) == 0  # the paper's Table 1


@pytest.mark.parametrize("text,where", [
    ("kappa,horizon\n0,5\n1,8\n", ":1:"),
    ("kappa,np\n0,5\n1,x\n", ":3:"),
    ("kappa,np\n0,5\n-1,8\n", ":3:"),
    ("kappa,np\n0,5\n", "at least 2"),
    ("", "empty"),
])
def test_bad_table_is_exit_2_with_one_line(tmp_path, capsys, text: str, where: str) -> None:
    table = tmp_path / "bad.csv"
    table.write_text(text)
    assert main(["fit-horizon", "--table", str(table), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(table) in err and where in err
    with pytest.raises(ConfigError):
        load_samples(table)
