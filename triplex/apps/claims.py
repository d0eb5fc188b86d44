"""``triplex claims``: search every claim for counterexamples and print the table.

Writes ``claims.json`` (atomically) in ``--out`` and, for every claim that failed, a campaign
YAML in ``--out/replay/`` that replays its shrunk counterexample. Exit status 0 when every
claim held or failed only as the limit it states, 1 when a claim failed.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from triplex._io import atomic_write
from triplex._version import __version__
from triplex.claims.claims import CLAIMS, Claim, claim_names
from triplex.claims.replay import campaign_yaml
from triplex.claims.search import ClaimResult, search
from triplex.errors import ConfigError

__all__ = ["DEFAULT_EXAMPLES", "THOROUGH_EXAMPLES", "format_row", "format_table", "run_claims"]

DEFAULT_EXAMPLES = 48
"""Examples per claim of the default run (a few minutes on 2 cores)."""

THOROUGH_EXAMPLES = 256
"""Examples per claim of ``--thorough``."""


def _cell(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


HEADER = f"{'claim':28s} {'examples':>8s} {'verdict':7s} {'P(fail) 95%':>17s}  counterexample"


def format_row(r: ClaimResult) -> str:
    """One row of the claims table."""
    lo, hi = r.failure_rate()
    ce = "" if r.shrunk is None else f"{r.shrunk.example} -> {r.shrunk.failure}"
    return (
        f"{r.claim.name:28s} {r.tried:8d} {r.verdict:7s} {f'[{lo:.3f}, {hi:.3f}]':>17s}  "
        + _cell(ce, 150)
    )


def format_table(results: Sequence[ClaimResult]) -> str:
    """The claims table: claim, examples, verdict, failure interval, shrunk counterexample."""
    return "\n".join([HEADER, *(format_row(r) for r in results)])


def run_claims(
    examples: int | None,
    seed: int,
    out: Path,
    *,
    thorough: bool = False,
    only: Sequence[str] = (),
    group: int | None = None,
    shrink_budget_s: float = 90.0,
    shrink_rounds: int = 20,
    quiet: bool = False,
) -> int:
    """Run the search of every claim (or those in ``only``); see the module docstring.

    Its steps: check the arguments (:func:`_chosen`), search each claim and print its row as it
    finishes (:func:`_search_all`), write ``claims.json`` and the replays (:func:`_write`), and
    the exit status (:func:`_status`).
    """
    n, g, chosen = _chosen(examples, thorough, only, group)
    t0 = time.perf_counter()
    results = _search_all(chosen, n, seed, g, (shrink_rounds, shrink_budget_s), quiet)
    elapsed = time.perf_counter() - t0
    meta = {
        "triplex": __version__,
        "seed": seed,
        "examples_per_claim": n,
        "group": g,
        "seconds": round(elapsed, 1),
        "command": _command(examples, seed, thorough, only),
        "shrink_rounds": shrink_rounds,
    }
    _write(out, results, meta)
    tried = sum(r.tried for r in results)
    print(f"\n{tried} examples in {elapsed:.0f} s; wrote {out / 'claims.json'}")
    return _status(results)


def _chosen(
    examples: int | None, thorough: bool, only: Sequence[str], group: int | None
) -> tuple[int, int, list[Claim]]:
    """Examples per claim, examples per disturbance group and the claims to search."""
    for name in only:
        if name not in claim_names():
            raise ConfigError(
                f"--only: expected a claim name ({', '.join(claim_names())}), got {name!r}"
            )
    n = examples if examples is not None else (THOROUGH_EXAMPLES if thorough else DEFAULT_EXAMPLES)
    if n < 1:
        raise ConfigError(f"--examples: expected at least 1, got {n}")
    g = group if group is not None else (32 if thorough else 16)
    return n, g, [c for c in CLAIMS if not only or c.name in only]


def _search_all(
    chosen: Sequence[Claim],
    n: int,
    seed: int,
    group: int,
    shrinking: tuple[int, float],
    quiet: bool,
) -> list[ClaimResult]:
    """Search each claim in turn, printing the table's header and each row as it comes;
    ``shrinking``: the shrinker's rounds and seconds at most."""
    results: list[ClaimResult] = []
    bar: Any = None
    if not quiet:
        from tqdm import tqdm

        bar = tqdm(total=n * len(chosen), unit="example", file=sys.stderr, leave=False)
    print(HEADER, flush=True)
    try:
        for c in chosen:
            if bar is not None:
                bar.set_description(c.name)
            r = search(
                c,
                n,
                seed,
                group=group,
                shrink_rounds=shrinking[0],
                shrink_budget_s=shrinking[1],
                progress=None if bar is None else bar.update,
            )
            results.append(r)
            if bar is not None:
                bar.clear()
            print(format_row(r), flush=True)
    finally:
        if bar is not None:
            bar.close()
    return results


def _write(out: Path, results: Sequence[ClaimResult], meta: dict[str, Any]) -> None:
    """``claims.json`` (``meta`` then every claim's result) and a replay YAML per failure."""
    out.mkdir(parents=True, exist_ok=True)
    replay_dir = out / "replay"
    doc: dict[str, Any] = {**meta, "claims": []}
    for r in results:
        d = r.as_dict()
        if r.shrunk is not None:
            replay_dir.mkdir(exist_ok=True)
            path = replay_dir / f"{r.claim.name}.yaml"
            atomic_write(
                path, campaign_yaml(r.claim.name, r.shrunk.example, r.shrunk.failure).encode()
            )
            d["replay"] = str(path.relative_to(out))
        doc["claims"].append(d)
    atomic_write(out / "claims.json", (json.dumps(doc, indent=2) + "\n").encode())


def _status(results: Sequence[ClaimResult]) -> int:
    """0 when every claim held or failed only as the limit it states, else 1 (named)."""
    broken = [r.claim.name for r in results if not r.held and not r.claim.limit]
    if broken:
        print(f"claims that failed: {', '.join(broken)}", file=sys.stderr)
        return 1
    return 0


def _command(examples: int | None, seed: int, thorough: bool, only: Sequence[str]) -> str:
    parts = ["triplex", "claims", "--seed", str(seed)]
    if thorough:
        parts.append("--thorough")
    if examples is not None:
        parts += ["--examples", str(examples)]
    for name in only:
        parts += ["--only", name]
    return " ".join(parts)
