"""Rebuild docs/reproduction.md and docs/img/reproduction_*.png from a default run.

Usage (from the repository root, after ``triswerve reproduce --out RUN``)::

    python scripts/update_reproduction_docs.py RUN "triswerve reproduce --out RUN" WALL_S

The page keeps its introduction (everything before ``## The report``), updates the
line that says which run it shows, and embeds the run's REPORT.md one heading level
down, with the figures copied under docs/img and links to the run's data files shown
as file names (the data stays in the run folder).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "reproduction.md"
IMG = ROOT / "docs" / "img"


def main(run: Path, command: str, wall_s: float) -> None:
    report = (run / "REPORT.md").read_text().splitlines()
    body = []
    for line in report[1:]:  # the report's title is replaced by the page's
        if line.startswith("#"):
            line = "#" + line
        line = re.sub(r"!\[([^\]]*)\]\(([\w.-]+\.png)\)", r"![\1](img/reproduction_\2)", line)
        line = re.sub(r"(?<!!)\[([^\]]*)\]\(([\w.-]+\.(csv|json|md))\)", r"`\2`", line)
        body.append(line)
    for png in run.glob("*.png"):
        shutil.copyfile(png, IMG / f"reproduction_{png.name}")
    intro = PAGE.read_text().split("## The report")[0]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, text=True,
                            capture_output=True, check=True).stdout.strip()
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    intro = re.sub(r"```\ntriswerve reproduce[^\n]*\n```", f"```\n{command}\n```", intro, count=1)
    intro = re.sub(r"run on \d{4}-\d\d-\d\d \d\d:\d\d UTC at commit `\w+`",
                   f"run on {when} at commit `{commit}`", intro)
    intro = re.sub(r"Wall time: \*\*[\d.]+ s\*\*", f"Wall time: **{wall_s:.0f} s**", intro)
    PAGE.write_text(intro + "## The report\n" + "\n".join(body).rstrip() + "\n")


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2], float(sys.argv[3]))
