"""The README's speed table, rendered from the JSON ``python -m benchmarks`` writes (never typed).

    python tools/speed_table.py triplex-out/benchmarks.json

copies the file to ``docs/evidence/benchmarks.json`` and rewrites the README's block between
``<!-- speed:begin -->`` and ``<!-- speed:end -->`` with :func:`speed_markdown`;
``tests/test_readme.py`` checks that the README shows exactly what the evidence renders. Each row
is one of issue 20's targets, the measured median (min-max over the benchmark's repeats), its
fraction of the machine's limit where it is a whole-system rate (the limit measured in the same
run: :mod:`benchmarks.limit`), and whether the target is met.
"""

from __future__ import annotations

from typing import Any

__all__ = ["TARGETS", "speed_markdown"]

TARGETS = {
    "system_b10000": 1.0e6,  # run-steps/s, at least
    "system_b1": 1.0e5,  # run-steps/s, at least
    "glr_w50_p1": 80.0,  # ns per channel-step, at most
    "glr_w100_p5": 150.0,  # ns per pair-step, at most
    "memory_gb": 0.5,  # GB per 10,000-run batch, at most
    "campaign_2_workers": 8.0e5,  # run-steps/s end to end (the issue's: nominal.yaml), at least
}
"""Issue 20's targets (the aims are not targets: 2e6 run-steps/s at B = 10,000)."""


def _system(doc: dict[str, Any], batch: int) -> dict[str, Any] | None:
    rows = [r for r in doc.get("system", []) if r["batch"] == batch and not r["faults"]]
    return rows[0] if rows else None


def _glr(doc: dict[str, Any], w: int, p: int, batch: int) -> dict[str, Any] | None:
    rows = [r for r in doc.get("glr", []) if (r["window"], r["p"], r["batch"]) == (w, p, batch)]
    return rows[0] if rows else None


def _met(ok: bool, value: float, target: float) -> str:
    """``met``, or by how much it is missed (a rate: the fraction reached; a time: how many
    times the target it takes)."""
    return "met" if ok else f"**missed** ({value / target:.2g}x the target)"


def speed_markdown(doc: dict[str, Any]) -> str:
    """The speed table of a ``python -m benchmarks`` result (rows for what it measured)."""
    lim = float(doc["limit"]["limit"])
    out = [
        "| what (fault-free) | measured | of the machine's limit | target | |",
        "|---|---|---|---|---|",
    ]
    for b, key, what in ((10_000, "system_b10000", "whole system, B = 10,000"),
                         (1, "system_b1", "one run alone, B = 1")):  # fmt: skip
        r = _system(doc, b)
        if r is None:
            continue
        rates = [x["run_steps_per_s"] for x in r["repeats"]]
        med, t = float(r["run_steps_per_s"]), TARGETS[key]
        out.append(
            f"| {what}, {r['duration']} s runs | {med:,.0f} run-steps/s "
            f"[{min(rates):,.0f}-{max(rates):,.0f}] | {100 * med / lim:.2g} % | "
            f">= {t:,.0f} | {_met(med >= t, med, t)} |"
        )
    for w, p, key, unit in ((50, 1, "glr_w50_p1", "channel-step"),
                            (100, 5, "glr_w100_p5", "pair-step")):  # fmt: skip
        g = _glr(doc, w, p, 10_000)
        if g is None:
            continue
        ns, t = g["triplex_ns"], TARGETS[key]
        out.append(
            f"| GLR W = {w}, p = {p}, B = 10,000 | {ns['median']:,.1f} ns per {unit} "
            f"[{ns['min']:,.1f}-{ns['max']:,.1f}] | | <= {t:,.0f} ns | "
            f"{_met(ns['median'] <= t, ns['median'], t)} |"
        )
    c = doc.get("campaign")
    if c:
        rate = c["run_steps"] / c["two_workers_s"]["median"]
        lo, hi = (
            c["run_steps"] / c["two_workers_s"]["max"],
            c["run_steps"] / c["two_workers_s"]["min"],
        )
        t = TARGETS["campaign_2_workers"]
        out.append(
            f"| campaign end to end, 2 workers ({c['runs']:,} runs of {c['duration_s']} s in "
            f"batches of {c['batch']}) | {rate:,.0f} run-steps/s [{lo:,.0f}-{hi:,.0f}] | "
            f"{100 * rate / lim:.2g} % | >= {t:,.0f} | {_met(rate >= t, rate, t)} |"
        )
    layers = {(x["layer"], x["loaded"]): x for x in doc.get("layers", [])}
    cores = int(doc.get("machine", {}).get("cores", 2))
    for layer in ("tbb", "omp"):
        idle, busy = layers.get((layer, False)), layers.get((layer, True))
        if idle is None or busy is None:
            continue
        # steady under load: beside a process that holds one core, at most the cost of the
        # cores left (cores / (cores - 1) times the idle cost; 2x on 2 cores)
        ratio, t = busy["median_ns"] / idle["median_ns"], cores / max(cores - 1, 1)
        out.append(
            f"| GLR W = 50, p = 1, B = {busy['batch']:,} beside a busy process, "
            f"{layer} | {busy['median_ns']:,.1f} ns per channel-step [{min(busy['ns']):,.1f}-"
            f"{max(busy['ns']):,.1f}], {ratio:.2f}x idle | | <= {t:.2g}x idle | "
            f"{_met(ratio <= t, ratio, t)} |"
        )
    r = _system(doc, 10_000)
    if r is not None:
        gb, t = float(r["kib_per_run"]) * 1024 * 10_000 / 1e9, TARGETS["memory_gb"]
        out.append(
            f"| memory, B = 10,000 | {gb:.2f} GB per batch ({r['kib_per_run']:,.1f} KiB per run, "
            f"peak {r['peak_rss_mib']:,.0f} MiB) | | <= {t} GB | {_met(gb <= t, gb, t)} |"
        )
    m = doc.get("machine", {})
    out.append("")
    out.append(
        f"Limit {lim:,.0f} run-steps/s: {float(doc['limit']['flops']):,.0f} flops per run-step "
        f"counted from the kernels over {doc['limit']['rates']['flops_per_s'] / 1e9:.1f} GFLOP/s "
        f"measured on {doc['limit']['rates']['threads']:.0f} cores in the same run (python "
        f"{m.get('python', '?')}; `python -m benchmarks`, {doc.get('wall_s', 0.0):.0f} s)."
    )
    return "\n".join(out)
