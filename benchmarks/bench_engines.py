"""Benchmark: the process engine against the batched engine, and what a killed channel costs.

1. **Engine overhead.** For B = 1, 100 and 1000 runs, the same fault-free system with each
   engine, in this process, median over repeats (with min-max): wall time per frame, run-steps/s
   (one run advanced one 0.5 ms frame) and the ratio processes / batched, from the frame loop's
   wall time as ``SimulationResult.timing`` gives it; the process engine's start-up (spawning
   three interpreters and building their channels) is its set-up time, shown apart.
2. **One monitor for three.** The batched engine evaluates one sensor monitor for its three
   stacked channels (their words are identical without an asymmetric fault) against three,
   at B = 1000, with the same command words in every frame.
3. **The agreement's cost.** SM(1) on the sensor words (signed words, one more exchange per
   frame: :mod:`triplex.system.agreement`) on and off, each engine, fault-free: seconds per
   frame and the ratio on / off in the same run, and whether both give the same bits.
4. **A killed channel.** Channel 2's process is killed at 1.0 s in 2.5 s runs (process engine,
   checked bit for bit against the batched engine): frames it lost, time from the kill to its
   isolation in each plane, isolation (dB) before and after.

Run: ``python benchmarks/bench_engines.py [--quick] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

import triplex
from faults import Fault


def _time(engine: str, batch: int, duration: float, repeat: int) -> tuple[list[float], float]:
    """Frame-loop wall times (s) over ``repeat`` runs, and the median set-up time."""
    system = triplex.reference_system()
    frames, setup = [], []
    for _ in range(repeat):
        r = triplex.simulate(system, [], duration=duration, seeds=range(batch), engine=engine)
        frames.append(r.timing["frames"])
        setup.append(r.timing["setup"])
    return frames, statistics.median(setup)


def overhead(batches: tuple[int, ...], duration: float, repeat: int) -> list[dict[str, float]]:
    """Per batch size: seconds per frame for each engine and their ratio (the frame loop as
    :func:`triplex.simulate` times it; the process engine's start-up is its ``setup``)."""
    dt = triplex.reference_system().loop.controller.dt
    frames = round(duration / dt)
    rows = []
    for b in batches:
        bat, _ = _time("batched", b, duration, repeat)
        pro, startup = _time("processes", b, duration, repeat)
        rows.append(
            {
                "batch": b,
                "frames": frames,
                "batched_ms_per_frame": 1e3 * statistics.median(bat) / frames,
                "batched_min_max": [1e3 * min(bat) / frames, 1e3 * max(bat) / frames],
                "processes_ms_per_frame": 1e3 * statistics.median(pro) / frames,
                "processes_min_max": [1e3 * min(pro) / frames, 1e3 * max(pro) / frames],
                "batched_run_steps_per_s": b * frames / statistics.median(bat),
                "processes_run_steps_per_s": b * frames / statistics.median(pro),
                "ratio": statistics.median(pro) / statistics.median(bat),
                "process_startup_s": startup,
            }
        )
    return rows


def monitor_sharing(batch: int, duration: float, repeat: int) -> dict[str, float]:
    """The batched engine with one monitor evaluated for the three channels (the default,
    their words being identical) against three monitors: seconds per frame, and whether every
    frame's command words are the same."""
    from faults import FaultInjector
    from triplex.loop.closed_loop import Disturbance
    from triplex.system.engines import BatchedChannels, step_frame
    from triplex.system.node import VotingNode
    from triplex.system.physics import Physics

    system = triplex.reference_system()
    dt = system.loop.controller.dt
    n = round(duration / dt)
    times: dict[bool, list[float]] = {True: [], False: []}
    words: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for _ in range(repeat):
        for share in (True, False):
            inj = FaultInjector([], batch)
            phys = Physics(system, range(batch), Disturbance.sine(1000.0, 135.72), inj, n)
            bank = BatchedChannels(system, batch, inj, share_monitor=share)
            node = VotingNode(system, batch, 2 * len(system.loop.controller.harmonics))
            t0 = time.perf_counter()
            out = [step_frame(k, phys, bank, node).commands for k in range(n)]
            times[share].append(time.perf_counter() - t0)
            words[share] = out
    same = all(np.array_equal(a, b) for a, b in zip(words[True], words[False], strict=True))
    shared, own = statistics.median(times[True]), statistics.median(times[False])
    return {
        "batch": batch,
        "shared_ms_per_frame": 1e3 * shared / n,
        "own_monitors_ms_per_frame": 1e3 * own / n,
        "ratio": own / shared,
        "same_commands": float(same),
    }


def agreement_cost(batch: int, duration: float, repeat: int) -> dict[str, float]:
    """The frame loop with the agreement on and off, each engine (fault-free: the same
    outcome, so the difference is the exchange and the decision): ms per frame and ratios."""
    import dataclasses

    on = triplex.reference_system()
    off = dataclasses.replace(on, agreement=False)
    dt = on.loop.controller.dt
    frames = round(duration / dt)
    out: dict[str, float] = {"batch": batch}
    for engine in ("batched", "processes"):
        t: dict[str, list[float]] = {"on": [], "off": []}
        metrics: dict[str, dict[str, np.ndarray]] = {}
        for _ in range(repeat):
            for name, system in (("on", on), ("off", off)):
                r = triplex.simulate(system, [], duration=duration, seeds=range(batch),
                                     engine=engine)  # fmt: skip
                t[name].append(r.timing["frames"])
                metrics[name] = r.metrics
        ms_on = 1e3 * statistics.median(t["on"]) / frames
        ms_off = 1e3 * statistics.median(t["off"]) / frames
        out[f"{engine}_on_ms_per_frame"] = ms_on
        out[f"{engine}_off_ms_per_frame"] = ms_off
        out[f"{engine}_ratio"] = ms_on / ms_off
        out[f"{engine}_same_bits"] = float(
            all(
                np.array_equal(v, metrics["off"][k], equal_nan=True)
                for k, v in metrics["on"].items()
            )
        )
    return out


def killed_channel(seeds: int, duration: float = 2.5, at: float = 1.0) -> dict[str, float]:
    """What killing channel 2 at ``at`` costs, medians over ``seeds`` runs, measured with the
    process engine (a real SIGKILL) and checked bit for bit against the batched engine."""
    args = {
        "faults": [Fault("channel", 2, "kill", at=at)],
        "duration": duration,
        "seeds": range(seeds),
    }
    r = triplex.simulate(triplex.reference_system(), engine="processes", **args)  # type: ignore[arg-type]
    b = triplex.simulate(triplex.reference_system(), **args)  # type: ignore[arg-type]
    m = r.metrics
    out = {
        "same_bits_as_batched": float(
            all(np.array_equal(v, b.metrics[k], equal_nan=True) for k, v in m.items())
        ),
        "exit_code": float(r.processes[1].exit_code or 0),
        "frames_lost": float(np.median(m["channel.2.omitted_frames"])),
        "isolation_db_before": float(np.median(m["channel.2.kill.isolation_db_before"])),
        "isolation_db_after": float(np.median(m["channel.2.kill.isolation_db_after"])),
        "isolation_db_end": float(np.median(m["isolation_db"])),
        "peak_force_n": float(np.median(m["channel.2.kill.peak_force_n"])),
        "all_isolated": float(
            np.mean([m[f"{p}.2.isolated"].min() for p in ("sensor", "controller", "actuator")])
        ),
    }
    for p in ("sensor", "controller", "actuator"):
        out[f"{p}_isolated_after_ms"] = 1e3 * float(np.median(m[f"{p}.2.isolated_at"] - at))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (CI: it still works)")
    ap.add_argument("--json", type=Path, default=Path("triplex-out/bench_engines.json"))
    a = ap.parse_args()
    if a.quick:
        batches, duration, repeat, seeds = (1, 4), 0.01, 1, 1
    else:
        batches, duration, repeat, seeds = (1, 100, 1000), 0.25, 3, 20
    rows = overhead(batches, duration, repeat)
    print(f"{'B':>6} {'batched ms/frame':>22} {'processes ms/frame':>24} {'ratio':>7} start-up")
    for r in rows:
        bmin, bmax = r["batched_min_max"]
        pmin, pmax = r["processes_min_max"]
        print(
            f"{r['batch']:>6} {r['batched_ms_per_frame']:>8.3f} ({bmin:.3f}-{bmax:.3f}) "
            f"{r['processes_ms_per_frame']:>10.3f} ({pmin:.3f}-{pmax:.3f}) {r['ratio']:>7.2f} "
            f"{r['process_startup_s']:.2f} s"
        )
    share = monitor_sharing(4 if a.quick else 1000, 0.01 if a.quick else 0.1, repeat)
    print(
        f"batched, B = {share['batch']}: one monitor for three {share['shared_ms_per_frame']:.2f} "
        f"ms per frame, three monitors {share['own_monitors_ms_per_frame']:.2f} "
        f"({share['ratio']:.2f}x), same command words: {bool(share['same_commands'])}"
    )
    agree = agreement_cost(4 if a.quick else 100, 0.01 if a.quick else 0.25, repeat)
    print(f"SM(1) on the sensor words, B = {agree['batch']}, fault-free (on / off, ms per frame):")
    for engine in ("batched", "processes"):
        print(
            f"  {engine:<10} {agree[f'{engine}_on_ms_per_frame']:.3f} / "
            f"{agree[f'{engine}_off_ms_per_frame']:.3f} = {agree[f'{engine}_ratio']:.2f}x, "
            f"same bits: {bool(agree[f'{engine}_same_bits'])}"
        )
    kill = killed_channel(seeds, duration=1.4 if a.quick else 2.5)
    print(f"channel 2 killed at 1.0 s (medians over {seeds} runs):")
    for k, v in kill.items():
        print(f"  {k:<28} {v:10.3f}")
    a.json.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.json.with_suffix(".tmp")
    result = {"overhead": rows, "monitor_sharing": share, "agreement": agree,
              "killed_channel": kill}  # fmt: skip
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(a.json)
    print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
