"""The process engine: three OS processes, one channel each, exchanging framed bytes.

Each channel runs in a process of its own (start method ``spawn``, the same on every OS), built
from the system configuration and the fault list alone, and holds only its own state: nothing is
shared, and a channel cannot read another's memory. The parent is the bus, the voting node and
the physics. Per controller frame, in lock-step, over one duplex pipe per channel:

=========  =================================================  =================================
phase      parent -> channel ``j``                            channel ``j`` -> parent
=========  =================================================  =================================
SENSE      its sensor's analog signals (float64 ``(B, 4)``)   three ``SENSOR`` frames (to 1-3)
PROCESS    the ``SENSOR`` frames addressed to it, ``F_t``     its ``GAIN`` frame and its report
COMMAND    the node's ``VOTED`` frame                         its ``COMMAND`` frame and report
=========  =================================================  =================================

Frames are the 12-bit words of :mod:`triplex.system.words` with a sequence number and a CRC-32
per run; the parent forwards the ``SENSOR`` frames unchanged, so every receiver sees the same
bytes (and the same omissions). The analog signals are what the channel's sensor and force
sensor see (they are physics, not data links); the report is the recorders' observation of the
channel (telemetry), never seen by another channel.

**Deadlines.** A reply that has not arrived ``deadline`` seconds after the request is an
omission for that frame, seen by every receiver, and the channel is dropped (``hung``): it is
not waited for again, so a dead or hung channel costs at most one deadline, then nothing. A
closed pipe (the process died) drops it at once (``exited``; ``killed`` when a ``kill`` fault
sent the SIGKILL). The other two carry on; the ordinary monitors isolate the dropped channel in
every plane (its sensor and gain words read ``0x000``; its servo lane, with no command word, is
de-energised and shut down by the lane monitor).

**Process faults** act on the whole process, so their ``at`` must be the same in every run of
the batch: ``kill`` (the parent sends SIGKILL before the first frame at or after ``at``),
``hang`` (the channel stops answering at that frame). ``garble`` flips a bit in the frames the
channel sends, per run, while it is active: they fail their CRC.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import struct
import time
import traceback
from collections.abc import Sequence
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from faults import Fault, FaultInjector
from triplex._arrays import BoolArray, IntArray
from triplex.errors import TriplexError
from triplex.system.channel import Channel, ChannelReport
from triplex.system.config import SystemConfig
from triplex.system.engines import ChannelProcess
from triplex.system.physics import PhysicsReport
from triplex.system.words import (
    NODE,
    OMITTED,
    FrameKind,
    decode_frame,
    encode_frame,
    garble_frame,
)

__all__ = ["EngineError", "ProcessChannels", "check_process_faults"]

_MSG = struct.Struct("<BI")  # phase, frame index
_SENSE, _PROCESS, _COMMAND, _STOP, _READY, _ERROR = range(1, 7)
_REPORT_WIDTH = sum(w for _, w in ChannelReport.fields())


class EngineError(TriplexError, RuntimeError):
    """The process engine could not run (a channel process failed to start or raised)."""


def check_process_faults(faults: Sequence[Fault], batch: int) -> None:
    """Process faults (``kill``, ``hang``) need one onset for the whole batch."""
    for f in faults:
        if f.plane == "channel" and f.kind in ("kill", "hang"):
            at = np.broadcast_to(f.at, (batch,))
            if not np.all(at == at[0]):
                raise EngineError(
                    f"{f.label}: at must be the same in every run for engine='processes' (one "
                    "process serves the whole batch); got different onsets per run"
                )


def _fault_args(faults: Sequence[Fault]) -> list[tuple[Any, ...]]:
    """Faults as plain constructor arguments (a Fault is immutable and has no pickle state)."""
    return [
        (f.plane, f.channel, f.kind, f.at, f.until, {k: v for k, v in f.params.items()})
        for f in faults
    ]


def _hang() -> None:  # pragma: no cover - runs in a child that is killed
    while True:
        time.sleep(3600.0)


def _channel_main(conn: Connection, c: int, system: SystemConfig, fault_args: list[Any],
                  batch: int) -> None:  # fmt: skip
    """Entry point of channel ``c``'s process (0-based)."""
    try:
        faults = [Fault(p, ch, kind, at=at, until=until, **params)
                  for p, ch, kind, at, until, params in fault_args]  # fmt: skip
        injector = FaultInjector(faults, batch)
        ch = Channel(system, batch, injector, ids=(c,))
        hang_at = min(
            (float(np.min(f.at)) for f in faults
             if f.plane == "channel" and f.kind == "hang" and f.channel == c + 1),
            default=np.inf,
        )  # fmt: skip
        dt = system.loop.controller.dt
        n_words = ch.n_words
        conn.send_bytes(_MSG.pack(_READY, 0))
        while True:
            msg = conn.recv_bytes()
            phase, k = _MSG.unpack_from(msg)
            body = msg[_MSG.size :]
            t = k * dt
            garbled = injector.garbled(t, channels=(c,))[:, 0]

            def out(data: bytes, n: int, garbled: BoolArray = garbled) -> bytes:
                return garble_frame(data, garbled, n) if garbled.any() else data

            if phase == _STOP:
                return
            if phase == _SENSE:
                if t >= hang_at:
                    _hang()
                sig = np.frombuffer(body, dtype=np.float64).reshape(batch, 4)
                words = ch.sense(
                    k, sig[:, 0], sig[:, 1:2], sig[:, 2:3], sig[:, 3].astype(np.bool_)
                )  # (B, 1, 3)
                frames = [
                    out(encode_frame(FrameKind.SENSOR, k, c, j, words[:, 0, j : j + 1]), 1)
                    for j in range(3)
                ]
                conn.send_bytes(b"".join(frames))
            elif phase == _PROCESS:
                f_meas = np.frombuffer(body, dtype=np.float64, count=batch)
                rest = body[8 * batch :]
                received = np.empty((batch, 1, 3), dtype=np.int64)
                for s in range(3):
                    (size,) = struct.unpack_from("<I", rest)
                    frame = rest[4 : 4 + size] if size else None
                    rest = rest[4 + size :]
                    w, _ = decode_frame(frame, FrameKind.SENSOR, k, s, c, batch, 1)
                    received[:, 0, s] = w[:, 0]
                gains, report = ch.process(k, received, f_meas)
                gain_frame = out(encode_frame(FrameKind.GAIN, k, c, NODE, gains[:, :, 0]), n_words)
                conn.send_bytes(struct.pack("<I", len(gain_frame)) + gain_frame
                                + report.pack().tobytes())  # fmt: skip
            elif phase == _COMMAND:
                voted, _ = decode_frame(body, FrameKind.VOTED, k, NODE, c, batch, n_words + 1)
                cmd = ch.command(k, voted)
                conn.send_bytes(out(encode_frame(FrameKind.COMMAND, k, c, NODE, cmd), 1))
    except (EOFError, BrokenPipeError):  # the parent is gone
        return
    except BaseException:
        try:
            conn.send_bytes(_MSG.pack(_ERROR, 0) + traceback.format_exc().encode())
        finally:
            os._exit(1)


class _Child:
    def __init__(self, c: int, proc: Any, conn: Connection) -> None:
        self.c = c
        self.proc = proc
        self.conn = conn
        self.up = True
        self.down_at: float | None = None
        self.reason = "ok"


class ProcessChannels:
    """Three channel processes for one batch (``engine="processes"``); see the module
    docstring. ``deadline`` (s) per reply; ``startup`` (s) for a process to import and build
    its channel."""

    def __init__(
        self,
        system: SystemConfig,
        batch: int,
        faults: Sequence[Fault],
        *,
        deadline: float = 2.0,
        startup: float = 120.0,
        start_method: str = "spawn",
    ) -> None:
        check_process_faults(faults, batch)
        self.batch = batch
        self.deadline = float(deadline)
        self._dt = system.loop.controller.dt
        self._n_words = 2 * len(system.loop.controller.harmonics)
        self._kills = {
            f.channel - 1: float(np.broadcast_to(f.at, (batch,))[0])
            for f in faults
            if f.plane == "channel" and f.kind == "kill"
        }
        ctx: Any = mp.get_context(start_method)
        args = _fault_args(faults)
        self._children: list[_Child] = []
        for c in range(3):
            parent, child = ctx.Pipe(duplex=True)
            proc = ctx.Process(
                target=_channel_main,
                args=(child, c, system, args, batch),
                name=f"triplex-channel-{c + 1}",
                daemon=True,
            )
            proc.start()
            child.close()
            self._children.append(_Child(c, proc, parent))
        try:
            for ch in self._children:
                self._expect_ready(ch, startup)
        except BaseException:
            self._terminate()
            raise
        self._up = np.ones((batch, 3), dtype=np.bool_)
        self._omit = np.zeros((batch, 3), dtype=np.bool_)
        self._sensor: list[bytes | None] = [None, None, None]

    def _expect_ready(self, ch: _Child, timeout: float) -> None:
        try:
            if not ch.conn.poll(timeout):
                raise EngineError(f"channel {ch.c + 1}: its process did not start in {timeout} s")
            msg = ch.conn.recv_bytes()
        except (EOFError, OSError) as e:
            ch.proc.join(timeout=5.0)
            raise EngineError(
                f"channel {ch.c + 1}: its process exited before it was ready (exit code "
                f"{ch.proc.exitcode}; with the 'spawn' start method the main module must be "
                "importable, e.g. a script file, not code piped to python)"
            ) from e
        phase, _ = _MSG.unpack_from(msg)
        if phase == _ERROR:
            raise EngineError(f"channel {ch.c + 1} failed to start:\n{msg[_MSG.size :].decode()}")

    @property
    def pids(self) -> tuple[int | None, ...]:
        """The channel processes' pids."""
        return tuple(ch.proc.pid for ch in self._children)

    def _drop(self, ch: _Child, k: int, reason: str) -> None:
        if ch.up:
            ch.up = False
            ch.down_at = k * self._dt
            ch.reason = reason

    def _ask(self, k: int, phase: int, bodies: Sequence[bytes | None]) -> list[bytes | None]:
        """Send each up channel its request, then collect the replies within the deadline."""
        for ch, body in zip(self._children, bodies, strict=True):
            if ch.up and body is not None:
                try:
                    ch.conn.send_bytes(_MSG.pack(phase, k) + body)
                except OSError:
                    self._drop(ch, k, "exited")
        replies: list[bytes | None] = [None, None, None]
        end = time.monotonic() + self.deadline
        for ch in self._children:
            if not ch.up:
                continue
            try:
                if not ch.conn.poll(max(0.0, end - time.monotonic())):
                    self._drop(ch, k, "hung")
                    continue
                msg = ch.conn.recv_bytes()
            except (EOFError, OSError):
                self._drop(ch, k, "killed" if ch.reason == "killed" else "exited")
                continue
            if len(msg) >= _MSG.size and _MSG.unpack_from(msg)[0] == _ERROR:
                self._terminate()
                raise EngineError(f"channel {ch.c + 1} raised:\n{msg[_MSG.size :].decode()}")
            replies[ch.c] = msg
        return replies

    def sense(self, k: int, ph: PhysicsReport) -> None:
        t = k * self._dt
        for c, at in self._kills.items():
            ch = self._children[c]
            if ch.up and t >= at:
                os.kill(ch.proc.pid, signal.SIGKILL)
                ch.proc.join()
                self._drop(ch, k, "killed")
        b = self.batch
        bodies: list[bytes | None] = []
        for c in range(3):
            sig = np.stack(
                [ph.delta, ph.noise[:, c], ph.fault_noise[:, c], ph.servo_flag.astype(np.float64)],
                axis=1,
            )
            bodies.append(np.ascontiguousarray(sig).tobytes())
        replies = self._ask(k, _SENSE, bodies)
        size = len(replies[0]) if replies[0] else 0
        self._sensor = [None, None, None]
        self._omit = np.zeros((b, 3), dtype=np.bool_)
        frames: list[list[bytes | None]] = []
        for c in range(3):
            r = replies[c]
            if r is None:
                frames.append([None, None, None])
                self._omit[:, c] = True
                continue
            size = len(r) // 3
            parts: list[bytes | None] = [r[j * size : (j + 1) * size] for j in range(3)]
            frames.append(parts)
            _, ok = decode_frame(parts[c], FrameKind.SENSOR, k, c, c, b, 1)
            self._omit[:, c] |= ~ok
        self._frames = frames

    def process(self, k: int, ph: PhysicsReport) -> tuple[IntArray, ChannelReport]:
        b, n = self.batch, self._n_words
        bodies: list[bytes | None] = []
        for j in range(3):
            parts = [np.ascontiguousarray(ph.f_meas, dtype=np.float64).tobytes()]
            for s in range(3):
                f = self._frames[s][j]
                parts.append(struct.pack("<I", len(f) if f else 0) + (f or b""))
            bodies.append(b"".join(parts))
        replies = self._ask(k, _PROCESS, bodies)
        words = np.full((b, n, 3), OMITTED, dtype=np.int64)
        packed = np.zeros((b, 3, _REPORT_WIDTH), dtype=np.int8)
        for c in range(3):
            r = replies[c]
            if r is None:
                self._omit[:, c] = True
                continue
            (size,) = struct.unpack_from("<I", r)
            w, ok = decode_frame(r[4 : 4 + size], FrameKind.GAIN, k, c, NODE, b, n)
            words[:, :, c] = w
            self._omit[:, c] |= ~ok
            packed[:, c, :] = np.frombuffer(r[4 + size :], dtype=np.int8).reshape(b, -1)
        self._up = np.broadcast_to(np.array([ch.up for ch in self._children]), (b, 3)).copy()
        report = ChannelReport.unpack(packed)
        return words, report

    def command(self, k: int, frame: IntArray) -> IntArray:
        b = self.batch
        bodies = [encode_frame(FrameKind.VOTED, k, NODE, c, frame) for c in range(3)]
        replies = self._ask(k, _COMMAND, bodies)
        words = np.full((b, 3), OMITTED, dtype=np.int64)
        for c in range(3):
            w, ok = decode_frame(replies[c], FrameKind.COMMAND, k, c, NODE, b, 1)
            words[:, c] = w[:, 0]
            self._omit[:, c] |= ~ok
        self._up = np.broadcast_to(np.array([ch.up for ch in self._children]), (b, 3)).copy()
        return words

    def up(self) -> BoolArray:
        return self._up

    def omitted(self) -> BoolArray:
        return self._omit

    def _terminate(self) -> None:
        for ch in self._children:
            if ch.proc.is_alive():
                ch.proc.kill()
            ch.proc.join(timeout=10.0)
            ch.conn.close()

    def close(self) -> tuple[ChannelProcess, ...]:
        for ch in self._children:
            if ch.up:
                try:
                    ch.conn.send_bytes(_MSG.pack(_STOP, 0))
                except OSError:
                    pass
        for ch in self._children:
            ch.proc.join(timeout=self.deadline if ch.up else 0.1)
        self._terminate()
        return tuple(
            ChannelProcess(
                channel=ch.c + 1,
                pid=int(ch.proc.pid or 0),
                exit_code=ch.proc.exitcode,
                down_at=ch.down_at,
                reason=ch.reason,
            )
            for ch in self._children
        )
