"""The executor's clock and its cycle's time budget, against the bus emulator running as its own
program (`tenaci-opt emulate`, as a user would run it), over a real pty with the real SDK.

    pip install -e . && python benchmarks/executor.py

For each (baud, period): the jitter of the goal writes against their monotonic schedule (p50,
p99, max), and the cycle's budget: the Sync Write, the Sync Read of every servo, and ruckig's
compute per cycle (the stream is computed before the run; this is what an online streamer
would add). The peer: the reference's way of sending one set-point (each of four goals written
and acknowledged in turn), timed on the same bus, against one Sync Write.

Goal (issue 6): p99 jitter under 2 ms at a 20 ms period.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from dynamixel_sdk import PacketHandler

from tenaci_opt import Arm, plan_task, save_plan
from tenaci_opt.hardware.execute import (
    USB_LATENCY_S,
    CycleBudget,
    Executor,
    ExecutorSettings,
    ServoBus,
    open_port,
)
from tenaci_opt.servo import StreamSettings, stream_plan

TASK = Path(__file__).resolve().parents[1] / "tasks" / "2a-demo-day.toml"
CASES = ((1_000_000, 0.01), (1_000_000, 0.02), (115_200, 0.02))


def emulator(plan_path: Path, baud: int):
    process = subprocess.Popen([sys.executable, "-m", "tenaci_opt.cli", "emulate", "--at",
                                str(plan_path), "--baud", str(baud)], stdout=subprocess.PIPE,
                               text=True)
    return process, process.stdout.readline().split()[3]


def cycles_of(log_path: Path) -> list[dict]:
    return [r for r in map(json.loads, log_path.read_text().splitlines())
            if r["type"] == "cycle"]


def reference_vs_sync(port_path: str, baud: int, arm: Arm, n: int = 200) -> tuple[float, float]:
    """ms per set-point: four acknowledged writes, and one Sync Write handed to the port."""
    port = open_port(port_path, baud)
    try:
        packets, bus = PacketHandler(2.0), ServoBus(port, {})
        ticks = {i: 2048 for i in arm.servos.joint_ids}
        for i in ticks:
            packets.write1ByteTxRx(port, i, 64, 0)  # torque off: nothing moves
        start = time.perf_counter()
        for _ in range(n):
            for i, value in ticks.items():
                packets.write4ByteTxRx(port, i, 116, value)
        reference = (time.perf_counter() - start) / n
        start = time.perf_counter()
        for _ in range(n):
            bus.sync_write("goal_position", ticks)
        sync = (time.perf_counter() - start) / n
    finally:
        port.closePort()
    return reference * 1000, sync * 1000


def main():
    arm = Arm.default()
    plan = plan_task(TASK, "optimised", arm).plan
    folder = Path(tempfile.mkdtemp())
    plan_path = save_plan(plan, folder / "plan.json")
    print(f"plan: {TASK.name}, optimised, {plan.duration:.2f} s of motion\n")
    print(f"{'baud':>8} {'period':>7} | {'jitter p50':>10} {'p99':>6} {'max':>6} {'late':>5} | "
          f"{'write p50':>9} {'read p50':>8} {'read p99':>8} {'ruckig':>7} | reads")
    for baud, period in CASES:
        process, port = emulator(plan_path, baud)
        try:
            log_path = folder / f"run-{baud}-{period}.log"
            summary = Executor(arm, ExecutorSettings(port=port, baud_rate=baud, period=period),
                               log_path).run(plan)
        finally:
            process.terminate()
            process.wait()
        cycles = cycles_of(log_path)
        header = json.loads(log_path.read_text().splitlines()[0])
        writes = np.array([c["write_ms"] for c in cycles])
        reads = np.array([c["read_ms"] for c in cycles if "read_ms" in c])
        ruckig_us = stream_plan(plan, arm.limits, StreamSettings.for_period(period)).compute_us
        worst = np.max(np.abs(_interval_errors(cycles, period)))
        print(f"{baud:>8} {period * 1000:>5.0f}ms | {summary.jitter_p50_ms:>8.2f}ms "
              f"{summary.jitter_p99_ms:>5.2f} {worst:>6.2f} {summary.late_cycles:>5} | "
              f"{np.median(writes):>7.2f}ms {np.median(reads):>6.2f}ms "
              f"{np.percentile(reads, 99):>6.2f}ms {np.median(ruckig_us):>5.0f}us | every "
              f"{header['read_every']} cycle(s)")
    print("\none set-point sent: the reference's way (4 writes, each acknowledged) against one "
          "Sync Write (no reply: its bus time is its bytes at the baud rate)")
    for baud in (1_000_000, 115_200):
        process, port = emulator(plan_path, baud)
        try:
            reference, handed = reference_vs_sync(port, baud, arm)
        finally:
            process.terminate()
            process.wait()
        wire = CycleBudget.of(0.05, baud).write_s * 1000 - USB_LATENCY_S * 1000
        print(f"  {baud:>8} Bd: reference {reference:6.2f} ms; Sync Write {handed:.2f} ms to "
              f"hand over, {wire:.2f} ms on the wire (ratio {wire / reference:.2f})")


def _interval_errors(cycles: list[dict], period: float) -> np.ndarray:
    """ms each plan-phase write's interval from the previous one was off the period."""
    t = np.array([c["t"] for c in cycles if c["phase"] == "plan"])
    return (np.diff(t) - period) * 1000


if __name__ == "__main__":
    main()
