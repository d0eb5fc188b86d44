"""The mutation check: apply each hand-made mutant of ``tools/mutants.py`` to a copy of the
tree, run the tests that should catch it, and print the score.

    python tools/mutation.py              # every mutant, one at a time
    python tools/mutation.py --list       # the list, nothing run
    python tools/mutation.py --only voter-flag-ge --only glr-alarm-gt
    python tools/mutation.py --jobs 2     # two copies side by side (the machine has 2 cores)

The real working tree is only ever read: the files git knows (``git ls-files``, plus those not
yet added and not ignored, so the copy imports as the tree does) are copied once to a snapshot
in a temporary directory, and each worker copies the snapshot to its own tree. A mutant is
applied there and the tests run there, with that tree first on ``PYTHONPATH`` and as the
current directory, so the installed (editable) package is shadowed; the script checks once
per tree that ``triplex`` and ``faults`` are imported from it, and refuses to write a file
outside it. Then the file is restored from the snapshot (same bytes, same mtime).

Why one tree per worker and a baseline first: each worker first runs the union of the
selected tests on the unmutated tree (they must all pass, or a kill would mean nothing). That
also fills the tree's numba cache (``NUMBA_CACHE_DIR`` inside the temporary directory), which
is saved and put back after each mutant, so only the mutated kernel file recompiles. Python's
bytecode cache is off (``PYTHONDONTWRITEBYTECODE``): two mutants of one file may have the same
size and mtime second, and a stale ``.pyc`` would run the wrong one.

Outcome of a mutant: ``killed`` (pytest exit status 1: a test failed), ``survived`` (0: every
selected test passed), ``timeout`` (the run took longer than ``--timeout``: counted as killed,
a mutant that hangs the tests is caught), ``error`` (the snippet is not exactly once in the
file, or pytest could not run the selection: exit 2-5; counted as not killed). Exit status 0
when every non-equivalent mutant is killed, 1 otherwise, 2 on a bad argument or a failing
baseline.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutants import MUTANTS, Mutant

ROOT = Path(__file__).resolve().parent.parent
PYTEST = [sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider"]


@dataclass
class Outcome:
    """What running one mutant gave."""

    mutant: Mutant
    result: str  # killed, survived, timeout, error, equivalent
    seconds: float
    detail: str = ""


def tree_files(root: Path) -> list[str]:
    """The files to copy: tracked, plus untracked ones not ignored (that still exist)."""
    out = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=root, check=True, capture_output=True,
    ).stdout.decode()  # fmt: skip
    return sorted({f for f in out.split("\0") if f and (root / f).is_file()})


def copy_tree(src: Path, dst: Path, files: list[str]) -> None:
    """Copy ``files`` (relative) from ``src`` to ``dst`` with their mtimes."""
    for f in files:
        target = dst / f
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src / f, target)


class Worker:
    """One copy of the tree, its numba cache and its saved warm cache."""

    def __init__(self, base: Path, snapshot: Path, files: list[str], index: int) -> None:
        self.snapshot = snapshot
        self.dir = base / f"worker{index}"
        self.tree = self.dir / "tree"
        self.cache = self.dir / "numba-cache"
        self.warm = self.dir / "numba-cache-warm"
        copy_tree(snapshot, self.tree, files)
        self.env = dict(os.environ)
        self.env["PYTHONPATH"] = os.pathsep.join(
            [str(self.tree)] + ([self.env["PYTHONPATH"]] if self.env.get("PYTHONPATH") else [])
        )
        self.env["NUMBA_CACHE_DIR"] = str(self.cache)
        self.env["PYTHONDONTWRITEBYTECODE"] = "1"
        self.env.pop("PYTEST_ADDOPTS", None)

    def check_imports(self) -> None:
        """``triplex`` and ``faults`` must come from this tree, not the installed package."""
        code = "import triplex, faults; print(triplex.__file__); print(faults.__file__)"
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=self.tree, env=self.env, check=True,
            capture_output=True, text=True,
        ).stdout.split()  # fmt: skip
        for path in out:
            if not Path(path).resolve().is_relative_to(self.tree.resolve()):
                raise SystemExit(f"mutation: {path} is imported instead of the copy in {self.tree}")

    def pytest(self, nodes: list[str], k: str, timeout: float) -> tuple[int | None, str, float]:
        """Run ``nodes`` (narrowed by ``-k k`` if given); (exit status or None on timeout, the
        tail of the output, seconds)."""
        args = PYTEST + (["-k", k] if k else []) + nodes
        t0 = time.perf_counter()
        try:
            p = subprocess.run(
                args, cwd=self.tree, env=self.env, capture_output=True, text=True,
                timeout=timeout,
            )  # fmt: skip
        except subprocess.TimeoutExpired:
            return None, "", time.perf_counter() - t0
        tail = "\n".join((p.stdout + p.stderr).strip().splitlines()[-15:])
        return p.returncode, tail, time.perf_counter() - t0

    def baseline(self, mutants: list[Mutant], timeout: float) -> tuple[int | None, str, float]:
        """Every selection on the unmutated tree, one pytest run per distinct ``-k``; then the
        numba cache it filled is saved as the warm cache."""
        total = 0.0
        for k, nodes in _selections(mutants).items():
            rc, tail, dt = self.pytest(nodes, k, timeout)
            total += dt
            if rc != 0:
                return rc, tail, total
        shutil.rmtree(self.warm, ignore_errors=True)
        if self.cache.exists():
            shutil.copytree(self.cache, self.warm)
        return 0, "", total

    def target(self, m: Mutant) -> Path:
        """The mutant's file in this tree (never outside it)."""
        path = (self.tree / m.file).resolve()
        if not path.is_relative_to(self.tree.resolve()):
            raise SystemExit(f"mutation: {m.id}: {m.file} is outside the copy")
        return path

    def run(self, m: Mutant, timeout: float) -> Outcome:
        """Apply ``m``, run its tests, restore the file and the numba cache."""
        path = self.target(m)
        text = path.read_text()
        n = text.count(m.original)
        if n != 1:
            return Outcome(m, "error", 0.0, f"snippet found {n} times in {m.file}")
        try:
            path.write_text(text.replace(m.original, m.replacement))
            rc, tail, dt = self.pytest(list(m.tests), m.k, timeout)
        finally:
            shutil.copy2(self.snapshot / m.file, path)
            shutil.rmtree(self.cache, ignore_errors=True)
            if self.warm.exists():
                shutil.copytree(self.warm, self.cache)
        if rc is None:
            return Outcome(m, "timeout", dt, f"no result after {timeout:.0f} s")
        result = {0: "survived", 1: "killed"}.get(rc, "error")
        return Outcome(m, result, dt, tail if result != "killed" else _first_failure(tail))


def _selections(mutants: list[Mutant]) -> dict[str, list[str]]:
    """The union of the mutants' tests, per ``-k`` expression (``""``: none)."""
    out: dict[str, list[str]] = {}
    for m in mutants:
        nodes = out.setdefault(m.k, [])
        nodes += [t for t in m.tests if t not in nodes]
    return out


def _first_failure(tail: str) -> str:
    lines = [s for s in tail.splitlines() if s.startswith("FAILED") or s.startswith("ERROR")]
    return lines[0][:150] if lines else ""


def _table(outcomes: list[Outcome]) -> str:
    w = max(len(o.mutant.id) for o in outcomes)
    rows = [f"{'id':<{w}}  {'result':<10} {'s':>6}  file: what"]
    for o in outcomes:
        m = o.mutant
        rows.append(f"{m.id:<{w}}  {o.result:<10} {o.seconds:6.1f}  {m.file}: {m.description}")
        if o.result in ("survived", "error") and o.detail:
            rows += ["      " + s for s in o.detail.splitlines()[-5:]]
        elif o.result == "killed" and o.detail:
            rows.append(f"      by {o.detail}")
    return "\n".join(rows)


def score(outcomes: list[Outcome]) -> tuple[int, int, list[Outcome]]:
    """(killed, non-equivalent, equivalent mutants)."""
    eq = [o for o in outcomes if o.result == "equivalent"]
    real = [o for o in outcomes if o.result != "equivalent"]
    killed = sum(o.result in ("killed", "timeout") for o in real)
    return killed, len(real), eq


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    p.add_argument("--only", action="append", default=[], metavar="ID", help="run this mutant")
    p.add_argument("--list", action="store_true", help="list the mutants and exit")
    p.add_argument("--jobs", type=int, default=1, help="copies run side by side (default 1)")
    p.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant (900)")
    p.add_argument("--keep", action="store_true", help="keep the temporary directory")
    return p.parse_args(argv)


def _list(chosen: list[Mutant]) -> None:
    for m in chosen:
        tests = " ".join(m.tests) + (f" -k '{m.k}'" if m.k else "")
        note = f"  [equivalent: {m.equivalent}]" if m.equivalent else ""
        print(f"{m.id}: {m.file}: {m.description}{note}\n    {tests}")
    print(f"{len(chosen)} mutants")


def _run_all(chosen: list[Mutant], base: Path, jobs: int, timeout: float) -> list[Outcome] | None:
    """Snapshot, workers, baseline, then every mutant; None if the baseline fails."""
    files = tree_files(ROOT)
    snapshot = base / "snapshot"
    copy_tree(ROOT, snapshot, files)
    to_run = [m for m in chosen if not m.equivalent]
    jobs = max(1, min(jobs, len(to_run)))
    workers = [Worker(base, snapshot, files, i) for i in range(jobs)]
    for w in workers:
        w.check_imports()
    print(f"mutation: {len(files)} files copied to {base}; triplex imported from the copy")
    outcomes = {m.id: Outcome(m, "equivalent", 0.0, m.equivalent) for m in chosen if m.equivalent}
    if to_run:
        with ThreadPoolExecutor(jobs) as ex:
            runs = list(ex.map(lambda w: w.baseline(to_run, timeout * 4), workers))
        for rc, tail, _ in runs:
            if rc != 0:
                print(f"mutation: the unmutated tree fails its tests (exit {rc}):\n{tail}",
                      file=sys.stderr)  # fmt: skip
                return None
        print(f"mutation: baseline passed in {runs[0][2]:.0f} s; {len(to_run)} mutants to run")
    queue = list(to_run)

    def drain(w: Worker) -> None:
        while True:
            try:
                m = queue.pop(0)
            except IndexError:
                return
            o = w.run(m, timeout)
            outcomes[m.id] = o
            print(f"  {m.id}: {o.result} ({o.seconds:.0f} s)", flush=True)

    with ThreadPoolExecutor(jobs) as ex:
        list(ex.map(drain, workers))
    return [outcomes[m.id] for m in chosen]


def main(argv: list[str] | None = None) -> int:
    """Run the check; see the module docstring."""
    a = _parse(argv)
    known = {m.id for m in MUTANTS}
    bad = [i for i in a.only if i not in known]
    if bad or a.jobs < 1:
        print(f"mutation: error: unknown mutant {bad[0]}" if bad else
              "mutation: error: --jobs: expected at least 1", file=sys.stderr)  # fmt: skip
        return 2
    chosen = [m for m in MUTANTS if not a.only or m.id in a.only]
    if a.list:
        _list(chosen)
        return 0
    t_start = time.perf_counter()
    base = Path(tempfile.mkdtemp(prefix="triplex-mutation-"))
    try:
        ordered = _run_all(chosen, base, a.jobs, a.timeout)
        if ordered is None:
            return 2
    finally:
        if a.keep:
            print(f"mutation: kept {base}")
        else:
            shutil.rmtree(base, ignore_errors=True)
    print()
    print(_table(ordered))
    killed, n, equiv = score(ordered)
    why = "".join(f"; {o.mutant.id}: {o.mutant.equivalent}" for o in equiv)
    print(f"\nkilled {killed} of {n} non-equivalent ({len(equiv)} equivalent{why})")
    print(f"total {time.perf_counter() - t_start:.0f} s with --jobs {a.jobs}")
    return 0 if killed == n else 1


if __name__ == "__main__":
    sys.exit(main())
