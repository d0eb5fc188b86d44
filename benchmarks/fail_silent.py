"""Plane 2's fail-silent processor (:mod:`triplex.processors.output_check`): its statistics
fault-free, what its plausibility check catches of a ``compute`` fault, and how often plane 2
stays operative with two faulty processors.

Run: ``python -m benchmarks.fail_silent ff N_DIST RUNS SEED`` (each processor's largest
small-gain ratio and identified-plant ratio over every frame of 3 s, fault-free, over ``N_DIST``
disturbances drawn from the claims' space, ``RUNS`` runs each, both checks measuring but never
withholding); ``sweep N_DIST PER SEED`` (one ``compute`` fault per run, sizes +-5e-4 to +-0.4
design gains, ``PER`` runs per size per disturbance: withheld by the plausibility check, a
healthy processor withheld, the faulty one isolated by the node); ``matrix RUNS BATCH SEED
COMPUTE_LO`` (two faulty processors, the cells of the second kind (offset, bitflip, compute)
and the gap class (0, 0-50 ms, 50-500 ms), ``RUNS`` per cell; operative: no healthy processor
isolated, plane 2 not FAILED, never fail-passive, isolation >= 40 dB at the end). Writes
nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from typing import Any

import numpy as np

from faults import Fault
from triplex.claims.draw import draw_disturbance, draw_onset
from triplex.processors.voting import VoterStatus
from triplex.system import reference_system
from triplex.system.simulation import Simulation


def _run(system: Any, faults: list[Fault], seeds: list[Any], dist: Any) -> tuple[Any, Any]:
    """Metrics and the processors' check (its state after the last frame, and the largest
    ratios of every frame, per row)."""
    with Simulation(system, faults, 3.0, seeds, dist.disturbance()) as sim:
        chk = sim._bank.channel._check  # type: ignore[attr-defined]
        sg = np.zeros(chk.rows)
        ident = np.zeros(chk.rows)
        while not sim.done:
            sim.step()
            np.maximum(sg, chk.ratio, out=sg)
            np.maximum(ident, chk.predicted, out=ident)
        return sim.result().metrics, (chk, sg, ident)


def fault_free(n_dist: int, runs: int, seed: int) -> None:
    system = dataclasses.replace(
        reference_system(), plausibility_limit=1e300, identified_limit=1e300
    )
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    sg_all, id_all = [], []
    for i in range(n_dist):
        d = draw_disturbance(rng)
        seeds = [np.random.SeedSequence(seed, spawn_key=(i, j)) for j in range(runs)]
        m, (_, sg, ident) = _run(system, [], seeds, d)
        sg_all.append(sg)
        id_all.append(ident)
        print(f"{i:3d} {d!s:62s} small-gain {sg.max():.4f} identified {ident.max():.6f} "
              f"iso {m['isolation_db'].min():.1f} dB", flush=True)  # fmt: skip
    a, b = np.concatenate(sg_all), np.concatenate(id_all)
    print(f"{a.size} processors: small-gain max {a.max():.4f}, identified max {b.max():.6f}")


SWEEP = [
    s * g for s in (5e-4, 1e-3, 1.5e-3, 2e-3, 3e-3, 5e-3, 1e-2, 3e-2, 0.1, 0.4) for g in (1, -1)
]


def sweep(n_dist: int, per: int, seed: int) -> None:
    system = reference_system()
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    caught: dict[float, list[tuple[bool, bool, bool]]] = {s: [] for s in SWEEP}
    for i in range(n_dist):
        d = draw_disturbance(rng)
        sizes = np.array([s for s in SWEEP for _ in range(per)])
        n = len(sizes)
        ch = rng.integers(1, 4, n)
        at = np.array([draw_onset(rng) for _ in range(n)])
        faults = [
            Fault(
                "controller", c, "compute", at=np.where(ch == c, at, np.inf), size=np.array(sizes)
            )
            for c in (1, 2, 3)
        ]
        seeds = [np.random.SeedSequence(seed, spawn_key=(i, j)) for j in range(n)]
        m, (chk, _, _) = _run(system, faults, seeds, d)
        imp = chk.implausible.reshape(n, 3)
        for j, s in enumerate(sizes.tolist()):
            others = np.delete(imp[j], ch[j] - 1)
            iso = m[f"controller.{ch[j]}.isolated"][j] == 1
            caught[s].append((bool(imp[j, ch[j] - 1]), bool(others.any()), bool(iso)))
        print(f"{i} {d}", flush=True)
    for s in SWEEP:
        c = caught[s]
        k, h, iso = (sum(x[i] for x in c) for i in range(3))
        print(f"size {s:+.4f}: withheld {k}/{len(c)}, healthy withheld {h}, "
              f"isolated by the node {iso}/{len(c)}")  # fmt: skip


FIRST = ["offset", "stuck", "bitflip", "omission", "compute"]
SECOND = ["offset", "bitflip", "compute"]
GAPS = {"0": (0.0, 0.0), "0-50ms": (0.0, 0.05), "50-500ms": (0.05, 0.5)}


def _size(rng: np.random.Generator, kind: str, lo: float) -> dict[str, float]:
    """Sizes at or above the declared ones: offset 40-2000 LSB, bit 6-11, compute lo-0.5."""
    if kind == "offset":
        v = float(round(math.exp(rng.uniform(math.log(40), math.log(2000)))))
        return {"size": v * float(rng.choice([-1, 1]))}
    if kind == "bitflip":
        return {"bit": float(rng.integers(6, 12))}
    if kind == "compute":
        v = math.exp(rng.uniform(math.log(lo), math.log(0.5)))
        return {"size": v * float(rng.choice([-1, 1]))}
    return {}


def _cases(rng: np.random.Generator, runs: int, lo: float) -> list[dict[str, Any]]:
    cases = []
    for second in SECOND:
        for gname, (glo, ghi) in GAPS.items():
            for _ in range(runs):
                c1, c2 = rng.choice([1, 2, 3], 2, replace=False)
                k1 = FIRST[int(rng.integers(len(FIRST)))]
                at1 = draw_onset(rng)
                gap = round(round(float(rng.uniform(glo, ghi)) / 5e-4) * 5e-4, 4)
                f1 = (int(c1), k1, at1, _size(rng, k1, lo))
                f2 = (int(c2), second, round(at1 + gap, 4), _size(rng, second, lo))
                cases.append({"cell": (second, gname), "f1": f1, "f2": f2})
    order = rng.permutation(len(cases))
    return [cases[i] for i in order]


def matrix(runs: int, batch: int, seed: int, lo: float) -> None:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    system = reference_system()
    cases = _cases(rng, runs, lo)
    results: dict[tuple[str, str], list[tuple[bool, str, dict[str, Any], str]]] = {}
    t0 = time.time()
    for b0 in range(0, len(cases), batch):
        part = cases[b0 : b0 + batch]
        n = len(part)
        faults = []
        for j, cs in enumerate(part):
            for c, k, at, p in (cs["f1"], cs["f2"]):
                ats = np.full(n, np.inf)
                ats[j] = at
                faults.append(Fault("controller", c, k, at=ats, **p))
        d = draw_disturbance(rng)
        seeds = [np.random.SeedSequence(seed, spawn_key=(b0, j)) for j in range(n)]
        m, _ = _run(system, faults, seeds, d)
        for j, cs in enumerate(part):
            healthy = ({1, 2, 3} - {cs["f1"][0], cs["f2"][0]}).pop()
            iso_h = m[f"controller.{healthy}.isolated"][j] == 1
            status = VoterStatus(int(m["controller.status"][j]))
            fs = not math.isnan(m["system.failsafe_at"][j])
            db = float(m["isolation_db"][j])
            failed = status is VoterStatus.FAILED
            op = not iso_h and not failed and not fs and db >= 40.0
            why = ("ok" if op else "healthy isolated" if iso_h else "FAILED" if failed
                   else "fail-passive" if fs else f"{db:.1f} dB")  # fmt: skip
            results.setdefault(cs["cell"], []).append((op, why, cs, str(d)))
        print(f"batch {b0 // batch}: {n} runs, {time.time() - t0:.0f} s", flush=True)
    for cell in sorted(results):
        rs = results[cell]
        print(f"{cell[0]:8s} {cell[1]:9s} operative {sum(r[0] for r in rs)}/{len(rs)}")
        for op, why, cs, dist in rs:
            if not op:
                print(f"    {why}: {cs['f1']} then {cs['f2']} | {dist}")


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    for name, args in (("ff", ("n_dist", "runs", "seed")), ("sweep", ("n_dist", "per", "seed")),
                       ("matrix", ("runs", "batch", "seed", "lo"))):  # fmt: skip
        p = sub.add_parser(name)
        for arg in args:
            p.add_argument(arg, type=float if arg == "lo" else int)
    a = ap.parse_args()
    if a.what == "ff":
        fault_free(a.n_dist, a.runs, a.seed)
    elif a.what == "sweep":
        sweep(a.n_dist, a.per, a.seed)
    else:
        matrix(a.runs, a.batch, a.seed, a.lo)


if __name__ == "__main__":
    main()
