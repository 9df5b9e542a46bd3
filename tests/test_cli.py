import subprocess
import sys

from tenaci_opt.cli import main


def test_demo_squares_writes_png_and_gif(tmp_path, capsys):
    assert main(["demo", "squares", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "squares.png").stat().st_size > 10_000
    assert (tmp_path / "squares.gif").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out


def test_bad_robot_file_is_one_clear_line(tmp_path, capsys):
    robot = tmp_path / "robot.toml"
    robot.write_text("[limits]\nlower = [0, 2, 0, 0]\nupper = [1, 1, 1, 1]\n")
    assert main(["demo", "squares", "--robot", str(robot), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tenaci-opt: error:") and "Traceback" not in err
    assert "joint 2: lower limit 2.0 must be below upper limit 1.0" in err
    assert not (tmp_path / "o").exists()


def test_console_script_entry_point_runs():
    result = subprocess.run(
        [sys.executable, "-m", "tenaci_opt.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "demo" in result.stdout


def test_output_piped_into_a_reader_that_stops_early_is_no_traceback(tmp_path):
    """`tenaci-opt ... | head -1` where head has gone before the output comes: the output is
    dropped quietly, with the shell's exit status for a broken pipe, and the plan written."""
    from .conftest import REPO

    process = subprocess.Popen(
        [sys.executable, "-m", "tenaci_opt.cli", "plan", str(REPO / "tasks" / "3-demo-day.toml"),
         "--planner", "baseline", "--out", str(tmp_path / "plan.json")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stdout is not None and process.stderr is not None
    process.stdout.close()  # the reader is gone
    code = process.wait(timeout=120)
    err = process.stderr.read()
    process.stderr.close()
    assert code == 141 and "Traceback" not in err and "Exception" not in err, err
    assert (tmp_path / "plan.json").stat().st_size > 1000
