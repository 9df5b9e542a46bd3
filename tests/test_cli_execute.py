"""`tenaci-opt execute`, `emulate` and `calibrate` from the command line: bad input is one
clear line and a non-zero exit with nothing sent; the emulator is a program of its own."""

import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest
from PIL import Image

from tenaci_opt.cli import main
from tenaci_opt.hardware.emulator.emulator import BusEmulator
from tenaci_opt.hardware.emulator.emulator_process import EmulatorProcess
from tenaci_opt.plans.plan_file import save_plan
from tenaci_opt.robot.robot_file import load_servo_model

from .conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
# runs that reach the emulator allow the tries the executor's fault tests do: a loaded
# machine can hold the emulator's replies past their timeout (docs/testing.md)
TRIES = ("--retries", "6")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def plan_file(planned, tmp_path_factory):
    """The verified plan's first stage: no longer the plan verified, so the tests pass
    --allow-unverified, as a user insists."""
    plan = planned(TASK_2A, "optimised").plan
    path = tmp_path_factory.mktemp("plans") / "short.json"
    save_plan(replace(plan, stages=plan.stages[:1]), path)
    return path


def one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tenaci-opt: error:")
    return lines[0]


def test_a_port_that_does_not_exist(plan_file, tmp_path, capsys):
    code, _, err = run(capsys, "execute", plan_file, "--allow-unverified",
                       "--port", "/dev/ttyNOPE0", "--log", tmp_path / "run.log")
    assert code == 2 and "/dev/ttyNOPE0 does not exist" in one_error_line(err)
    assert not (tmp_path / "run.log").exists()


def test_a_busy_port(plan_file, tmp_path, capsys):
    with BusEmulator() as emulator:
        holder = os.open(emulator.path, os.O_RDWR | os.O_NOCTTY)
        fcntl.flock(holder, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another program has it
        try:
            code, _, err = run(capsys, "execute", plan_file, "--allow-unverified",
                               "--port", emulator.path, "--log", tmp_path / "run.log")
        finally:
            os.close(holder)
        assert code == 2 and "is busy" in one_error_line(err)
        assert emulator.packets() == []


def test_a_baud_rate_the_sdk_refuses(plan_file, tmp_path, capsys):
    with BusEmulator() as emulator:
        code, _, err = run(capsys, "execute", plan_file, "--allow-unverified",
                           "--port", emulator.path, "--baud", "12345",
                           "--log", tmp_path / "run.log")
        line = one_error_line(err)
        assert code == 2 and "baud rate 12345" in line and "115200" in line
        assert emulator.packets() == []


@pytest.mark.parametrize("value", ["11", "-1", "two"])
def test_retries_out_of_range(plan_file, tmp_path, capsys, value):
    with pytest.raises(SystemExit) as stopped:
        main(["execute", str(plan_file), "--port", "/dev/null", "--retries", value])
    assert stopped.value.code == 2
    assert "--retries" in capsys.readouterr().err


def test_a_file_that_is_not_a_plan(tmp_path, capsys):
    bogus = tmp_path / "notes.json"
    bogus.write_text('{"hello": 1}')
    with BusEmulator() as emulator:
        code, _, err = run(capsys, "execute", bogus, "--port", emulator.path)
        assert code == 2 and "notes.json" in one_error_line(err)
        assert "not a tenaci-opt plan" in err
        assert emulator.packets() == []


def test_the_emulator_program_and_a_dry_run_against_it(plan_file, tmp_path):
    emulate = subprocess.Popen([sys.executable, "-m", "tenaci_opt.cli", "emulate", "--at",
                                str(plan_file), "--fault", "overload:12@0.2"],
                               stdout=subprocess.PIPE, text=True)
    try:
        line = emulate.stdout.readline()
        assert line.startswith("emulated bus on /dev/")
        port = line.split()[3]
        dry = subprocess.run([sys.executable, "-m", "tenaci_opt.cli", "execute",
                              str(plan_file), "--allow-unverified", "--port", port, *TRIES,
                              "--dry-run", "--log",
                              str(tmp_path / "dry.log")], capture_output=True, text=True,
                             timeout=120)
        assert dry.returncode == 0, dry.stderr
        assert "run completed (dry run: nothing moved)" in dry.stdout
        # for real, the injected overload stops it: exit 3, the servo and the bit named
        real = subprocess.run([sys.executable, "-m", "tenaci_opt.cli", "execute",
                               str(plan_file), "--allow-unverified", "--port", port, *TRIES,
                               "--log",
                               str(tmp_path / "real.log")], capture_output=True, text=True,
                              timeout=120)
        assert real.returncode == 3
        assert "servo 12 (joint 2) reports a hardware error: overload" in real.stderr
        assert "holds position" in real.stderr
    finally:
        emulate.send_signal(signal.SIGTERM)
        assert emulate.wait(timeout=10) == 0


def test_ctrl_c_stops_the_arm_and_exits_non_zero(planned, tmp_path):
    plan = planned(TASK_2A, "optimised").plan
    save_plan(plan, tmp_path / "plan.json")
    emulate = subprocess.Popen([sys.executable, "-m", "tenaci_opt.cli", "emulate", "--at",
                                str(tmp_path / "plan.json")], stdout=subprocess.PIPE, text=True)
    try:
        port = emulate.stdout.readline().split()[3]
        execute = subprocess.Popen([sys.executable, "-m", "tenaci_opt.cli", "execute",
                                    str(tmp_path / "plan.json"), "--port", port, *TRIES,
                                    "--log",
                                    str(tmp_path / "run.log")], stderr=subprocess.PIPE,
                                   text=True)
        for _ in range(200):  # until the motion is under way
            if (tmp_path / "run.log").exists() and '"phase":"plan"' in (
                    tmp_path / "run.log").read_text():
                break
            time.sleep(0.05)
        execute.send_signal(signal.SIGINT)
        _, err = execute.communicate(timeout=60)
        assert execute.returncode == 3
        assert "SIGINT received" in err and "holds position" in err
        records = [json.loads(line) for line in (tmp_path / "run.log").read_text().splitlines()]
        assert records[-1]["type"] == "summary" and records[-1]["fault_kind"] == "interrupted"
    finally:
        emulate.send_signal(signal.SIGTERM)
        emulate.wait(timeout=10)


def test_calibrate_prints_the_fitted_servo_model(plan_file, tmp_path, capsys):
    with EmulatorProcess(start_ticks={}) as emulator:
        code, out, err = run(capsys, "execute", plan_file, "--allow-unverified",
                             "--port", emulator.path, "--move-to-start", *TRIES,
                             "--log", tmp_path / "run.log")
    assert code == 0, err
    code, out, _ = run(capsys, "calibrate", tmp_path / "run.log")
    assert code == 0 and "[servo_model]" in out and "position_gain = " in out
    assert "per joint: joint 1 " in out and " joint 4 " in out
    # the table it prints, pasted into a robot file, reads back as the fit
    table = out[out.index("[servo_model]"):]
    robot = (REPO / "robots" / "lab-default.toml").read_text()
    robot = robot[:robot.index("[servo_model]")] + table
    (tmp_path / "robot.toml").write_text(robot)
    fitted = load_servo_model(tmp_path / "robot.toml")
    printed = next(line for line in table.splitlines() if line.startswith("position_gain"))
    assert fitted.position_gain == tuple(
        float(v) for v in printed.split("[")[1].split("]")[0].split(","))
    assert fitted.baud_rate == 1_000_000
    code, _, err = run(capsys, "calibrate", plan_file)
    assert code == 2 and "not a tenaci-opt run log" in one_error_line(err)
    code, out, _ = run(capsys, "show-run", tmp_path / "run.log", "--out", tmp_path / "run.png")
    assert code == 0 and Image.open(tmp_path / "run.png").size[0] > 500
