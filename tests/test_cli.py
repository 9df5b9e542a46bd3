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
