"""Stress campaigns: random feasible tracking jobs, each checked from its log alone.

- :mod:`~triswerve.stress.references` draws smooth paths and heading profiles;
- :mod:`~triswerve.stress.feasibility` verifies a reference against the robot's limits;
- :mod:`~triswerve.stress.cases` turns ``(seed, index)`` into a reproducible case (a
  ``t,x,y,theta`` CSV and the ``triswerve track`` command that runs it);
- :mod:`~triswerve.stress.measures` and :mod:`~triswerve.stress.checks` check a run
  independently of the tracker's own bookkeeping;
- :mod:`~triswerve.stress.campaign` runs cases on an executor and adds them up;
- :mod:`~triswerve.stress.report` writes ``stress.csv``, ``stress.json``, ``stress.png``
  and the ``cases/`` and ``failures/`` folders.

``triswerve stress`` is the command; docs/stress.md says what it generates and checks.
"""

from triswerve.stress.campaign import CampaignResult, CampaignSettings, run_campaign
from triswerve.stress.cases import StressCase, generate_case
from triswerve.stress.checks import CHECKS, CheckSettings, RunVerdict, check_run
from triswerve.stress.references import HEADING_PROFILES, CaseSpace
from triswerve.stress.report import write_report

__all__ = [
    "CHECKS",
    "HEADING_PROFILES",
    "CampaignResult",
    "CampaignSettings",
    "CaseSpace",
    "CheckSettings",
    "RunVerdict",
    "StressCase",
    "check_run",
    "generate_case",
    "run_campaign",
    "write_report",
]
