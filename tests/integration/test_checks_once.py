"""Each check of a campaign is made once on its way in (issue 19): `check_against_vehicle` where
the campaign is loaded (not again by the run's preflight), `check_memory` by the run's
preflight (with its --jobs), whether the command runs, plans (--dry-run) or validates."""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import pytest

import tolerance.api
import tolerance.campaign.plan
import tolerance.campaign.runner
import tolerance.models.campaigns
import tolerance.specs.limits
from tolerance.cli import main
from tolerance.specs.campaign import SEED_BLOCK

BASELINE = Path(__file__).resolve().parents[2] / "configs" / "baseline-tolerances.yaml"
SETS = ["--set", "models.screen=analytical", "--set", "models.truth=null", "--set", "tables=[]", "--set", f"samples={SEED_BLOCK}"]
CHECKS = {"check_against_vehicle": tolerance.models.campaigns, "check_memory": tolerance.specs.limits}


@pytest.fixture
def calls(monkeypatch) -> Counter:
    """Calls of each of CHECKS, wherever a module of the package imported it by name (the
    commands' modules are imported above, so that theirs are among them)."""
    counted = Counter()
    for name, home in CHECKS.items():
        original = getattr(home, name)

        def counting(*args, _name=name, _original=original, **kwargs):
            counted[_name] += 1
            return _original(*args, **kwargs)

        for module in [m for key, m in sys.modules.items() if key.startswith("tolerance") and m is not None]:
            if getattr(module, name, None) is original:
                monkeypatch.setattr(module, name, counting)
    return counted


@pytest.mark.parametrize("extra", [["--dry-run"], []], ids=["dry-run", "run"])
def test_a_run_checks_its_campaign_once(tmp_path, capsys, calls, extra):
    assert main(["run", str(BASELINE), *SETS, "--out", str(tmp_path / "run"), *extra]) == 0
    capsys.readouterr()
    assert calls == {"check_against_vehicle": 1, "check_memory": 1}


def test_validate_checks_its_campaign_once(capsys, calls):
    assert main(["validate", str(BASELINE), *SETS]) == 0
    capsys.readouterr()
    assert calls == {"check_against_vehicle": 1, "check_memory": 1}
