"""Coverage measured by a campaign: read from its ``summary.json``, with exact bounds.

**What the summary holds** (:func:`triplex.campaign.summary.summarize`): per case, its
``runs``; per injected fault (``plane.channel.kind``) the runs in which it ``happened`` (onset
before the end), those in which it was ``detected`` (a detection delay recorded) and those in
which its own unit was ``isolated``; and per plane the runs in which a healthy unit was
wrongly isolated (``wrong_isolation.per_plane.PLANE.runs``). These are marginal counts: the
summary does not say, run by run, whether the run that isolated the faulty unit also isolated a
healthy one, nor whether an undetected fault made the plane's output wrong.

**The mapping** (per plane, pooled over every fault of that plane in every case, each fault's
run one trial; the campaign's mix of fault kinds stands for the failure modes' mix):

- *covered* (the fault detected and its own unit isolated, the plane operative one level
  down): ``max(0, isolated - wrong)``, ``wrong`` the case's runs with a healthy unit of that
  plane isolated: the fewest runs that can have isolated the faulty unit and no healthy one
  (Fréchet's lower bound on the joint count), so the coverage is never overstated;
- *silent* (undetected: nothing says the unit is wrong): ``happened - detected`` (at most
  ``happened - covered``);
- *explicit* (detected but not covered: the plane knows, and goes failed or fail-passive):
  the rest.

A campaign under importance sampling (``sampling:``) is refused: its counts are of runs drawn
from the tilted noise, which makes misses or alarms commoner on purpose, and only its weighted
entries (``importance``) estimate the untilted system. Coverage is a brute-force measurement.

Channel faults (plane ``channel``: a whole channel, the three planes' units at once) are a
common cause, not a unit failure of one plane, and are left out (listed in ``skipped``).

**Bounds.** The coverage and the silent fraction each get the exact Clopper-Pearson interval
of their count at the reliability file's level (:func:`triplex.campaign.summary.clopper_pearson`,
the summary's own), recomputed from the counts: so any level can be asked, and the system's
Bonferroni-adjusted one too (:mod:`triplex.reliability.analysis`).

**Which system.** The summary's ``campaign_hash`` is the SHA-256 of the campaign and of its
system's whole configuration (:func:`triplex.campaign.plan.plan_from_text`): :func:`check_campaign`
accepts a summary only if it is the hash of the campaign file the reliability file names, as it
stands now. A summary has no hash of the system alone, so the same system under another
campaign is refused too.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from triplex.campaign.summary import clopper_pearson
from triplex.errors import ScenarioError

from .config import PLANES

__all__ = [
    "CampaignCoverage",
    "Coverage",
    "PlaneCounts",
    "check_campaign",
    "coverage_from_counts",
    "given_coverage",
    "read_summary",
]


@dataclass(frozen=True)
class PlaneCounts:
    """One plane's fault runs in a campaign, each either covered, explicit or silent."""

    plane: str
    trials: int
    covered: int
    explicit: int
    silent: int
    faults: int
    """Fault entries (case x fault) pooled."""


@dataclass(frozen=True)
class CampaignCoverage:
    """What a summary says of coverage: its identity and each plane's counts."""

    source: str
    name: str
    campaign_hash: str
    runs: int
    complete: bool
    planes: tuple[PlaneCounts, ...]
    skipped: tuple[str, ...]
    """Faults left out (channel faults), as ``case N: label``."""

    def counts(self, plane: str) -> PlaneCounts:
        """The counts of ``plane``."""
        return next(p for p in self.planes if p.plane == plane)


@dataclass(frozen=True)
class Coverage:
    """A plane's coverage and silent fraction, each with its interval (a point if given)."""

    plane: str
    covered: float
    covered_bounds: tuple[float, float]
    silent: float
    silent_bounds: tuple[float, float]
    confidence: float | None
    """The intervals' two-sided level (None: given in the reliability file, no interval)."""
    counts: PlaneCounts | None = None


def _line(text: str, path: Sequence[str | int]) -> int:
    """The line of ``path`` in a JSON text (0 if it cannot be told)."""
    from triplex._yaml import line_of, load_yaml

    try:
        _, lines = load_yaml(text, "summary")
    except ScenarioError:
        return 0
    return line_of(lines, tuple(path))


def _fail(source: str, text: str, path: Sequence[str | int], msg: str) -> ScenarioError:
    line = _line(text, path)
    where = f"{source}:{line}" if line else source
    field = ".".join(str(p) for p in path) or "(top level)"
    return ScenarioError(f"{where}: {field}: {msg}")


def _count(
    source: str, text: str, node: Mapping[str, Any], path: list[str | int], hi: int, what: str
) -> int:
    v = node.get(str(path[-1]))
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
        msg = "required field is missing" if v is None else f"expected a whole number 0..{hi}"
        raise _fail(source, text, path, f"{msg} ({what}), got {v!r}" if v is not None else msg)
    return v


def read_summary(path: Path, text: str | None = None) -> CampaignCoverage:
    """Each plane's counts from a campaign's ``summary.json`` (see the module docstring);
    a file that is not a triplex summary is one line naming its line and field."""
    source = str(path)
    if text is None:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError(f"{source}: cannot read the summary: {e.strerror or e}") from None
        except UnicodeDecodeError:
            raise ScenarioError(f"{source}: the summary is not UTF-8 text") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ScenarioError(f"{source}:{e.lineno}: not JSON: {e.msg}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}:1: expected a campaign summary (a JSON object)")
    for key, kind in (("name", str), ("campaign_hash", str), ("cases", list)):
        if not isinstance(data.get(key), kind):
            msg = "required field is missing" if key not in data else f"expected a {kind.__name__}"
            raise _fail(source, text, [key], f"{msg}: not a triplex campaign summary")
    pooled = {p: [0, 0, 0, 0] for p in PLANES}  # trials, covered, silent, faults
    skipped: list[str] = []
    for i, case in enumerate(data["cases"]):
        _case(source, text, case, i, pooled, skipped)
    planes = tuple(
        PlaneCounts(p, n, cov, n - cov - sil, sil, f) for p, (n, cov, sil, f) in pooled.items()
    )
    runs = data.get("runs")
    return CampaignCoverage(
        source=source,
        name=data["name"],
        campaign_hash=data["campaign_hash"],
        runs=runs if isinstance(runs, int) else 0,
        complete=bool(data.get("complete", False)),
        planes=planes,
        skipped=tuple(skipped),
    )


def _case(
    source: str,
    text: str,
    case: Any,
    i: int,
    pooled: dict[str, list[int]],
    skipped: list[str],
) -> None:
    """Add one case's faults to ``pooled``."""
    if not isinstance(case, dict):
        raise _fail(source, text, ["cases", i], "expected a case (a JSON object)")
    runs = _count(source, text, case, ["cases", i, "runs"], 2**62, "the case's runs")
    fa = case.get("false_alarms")
    if isinstance(fa, dict) and "importance" in fa:
        raise _fail(
            source, text, ["cases", i, "false_alarms", "importance"],
            "a campaign under importance sampling: its counts are of tilted runs, not the "
            "coverage; measure coverage with the campaign without its sampling: block",
        )  # fmt: skip
    faults = case.get("faults")
    if not isinstance(faults, list):
        raise _fail(source, text, ["cases", i, "faults"], "expected a list of faults")
    for j, f in enumerate(faults):
        at: list[str | int] = ["cases", i, "faults", j]
        if not isinstance(f, dict) or not isinstance(f.get("fault"), str):
            raise _fail(source, text, [*at, "fault"], "expected a fault label plane.channel.kind")
        label = f["fault"]
        plane = label.split(".", 1)[0]
        if plane not in PLANES:
            skipped.append(f"case {i}: {label}")
            continue
        m = _count(source, text, f, [*at, "happened"], runs, "the case's runs")
        kd = _count(source, text, f, [*at, "detected"], m, "the runs in which it happened")
        ki = _count(source, text, f, [*at, "isolated"], m, "the runs in which it happened")
        wpath: list[str | int] = ["cases", i, "wrong_isolation", "per_plane", plane]
        node: Any = case
        for key in wpath[2:]:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            raise _fail(source, text, wpath, "required field is missing")
        w = _count(source, text, node, [*wpath, "runs"], runs, "the case's runs")
        covered = max(0, ki - w)
        silent = min(m - kd, m - covered)
        acc = pooled[plane]
        acc[0] += m
        acc[1] += covered
        acc[2] += silent
        acc[3] += 1


def check_campaign(cov: CampaignCoverage, campaign: Path, named_at: str) -> None:
    """Refuse a summary whose ``campaign_hash`` is not that of ``campaign`` (as it stands now;
    ``named_at``: where the reliability file names it, ``FILE:LINE``)."""
    from triplex.campaign.plan import load_plan

    plan = load_plan(campaign)
    if plan.campaign_hash != cov.campaign_hash:
        text = Path(cov.source).read_text(encoding="utf-8")
        raise _fail(
            cov.source,
            text,
            ["campaign_hash"],
            f"{cov.campaign_hash[:12]} (campaign {cov.name!r}) is not the hash of {campaign} "
            f"({plan.campaign_hash[:12]}, named at {named_at}): a summary of another campaign "
            f"or system; run triplex run {campaign} for its summary",
        )


def coverage_from_counts(counts: PlaneCounts, confidence: float) -> Coverage:
    """The coverage and silent fraction of a plane's counts with their exact two-sided
    intervals at ``confidence``."""
    n = counts.trials
    return Coverage(
        plane=counts.plane,
        covered=counts.covered / n,
        covered_bounds=clopper_pearson(counts.covered, n, confidence),
        silent=counts.silent / n,
        silent_bounds=clopper_pearson(counts.silent, n, confidence),
        confidence=confidence,
        counts=counts,
    )


def given_coverage(plane: str, covered: float, silent: float) -> Coverage:
    """A coverage given in the reliability file: a point, no interval."""
    return Coverage(plane, covered, (covered, covered), silent, (silent, silent), None)
