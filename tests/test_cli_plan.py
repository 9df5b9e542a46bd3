import json
import subprocess
import sys

import pytest
from PIL import Image

from tenaci_opt.cli import main

from .conftest import REPO

TASK_2A = str(REPO / "tasks" / "2a-demo-day.toml")


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_plan_writes_the_plan_and_a_summary_even_when_it_fails(tmp_path, capsys):
    out = tmp_path / "plan.json"
    code, stdout, _ = run(capsys, "plan", TASK_2A, "--planner", "baseline", "--out", str(out))
    assert code == 0
    for words in ("18 stages", "motion time 5.25 s", "worst limit ratio", "minimum clearance",
                  "verdict: FAILED"):
        assert words in stdout
    data = json.loads(out.read_text())
    assert data["planner"] == "baseline" and data["verification"]["passed"] is False
    assert data["settings"]["task"] == str(REPO / "tasks" / "2a-demo-day.toml")


def test_verify_re_checks_and_exits_by_verdict(tmp_path, capsys):
    failing, passing = tmp_path / "a.json", tmp_path / "b.json"
    run(capsys, "plan", TASK_2A, "--out", str(failing))
    run(capsys, "plan", TASK_2A, "--planner", "optimised", "--out", str(passing))
    code, stdout, _ = run(capsys, "verify", str(failing))
    assert code == 1 and "verdict: FAILED" in stdout
    code, stdout, _ = run(capsys, "verify", str(passing))
    assert code == 0 and "verdict: PASSED" in stdout
    # a stricter margin than the plan's clearance fails it
    details = json.loads(passing.read_text())["verification"]
    stricter = details["min_clearance_in_transit_m"] + 0.002
    code, stdout, _ = run(capsys, "verify", str(passing), "--margin", f"{stricter:.4f}")
    assert code == 1 and "contacts" in stdout


def test_show_draws_png_and_gif(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    run(capsys, "plan", str(REPO / "tasks" / "3-demo-day.toml"), "--out", str(plan))
    code, stdout, _ = run(capsys, "show", str(plan), "--out", str(tmp_path / "plan.png"))
    assert code == 0 and Image.open(tmp_path / "plan.png").width > 800
    code, _, _ = run(capsys, "show", str(plan), "--out", str(tmp_path / "plan.gif"),
                     "--frames", "6")
    with Image.open(tmp_path / "plan.gif") as gif:
        assert code == 0 and gif.n_frames == 6
    code, _, err = run(capsys, "show", str(plan), "--out", str(tmp_path / "plan.bmp"))
    assert code == 2 and "allowed: .png, .gif, .mp4" in err


def write_task(tmp_path, text):
    path = tmp_path / "task.toml"
    scene = "" if "scene =" in text else f'scene = "{REPO / "scenes" / "coursework.toml"}"\n'
    path.write_text(scene + text)
    return path


@pytest.mark.parametrize(
    "text, words",
    [
        ('kind = "juggle"', "kind: unknown value 'juggle'; allowed: ['move', 'rotate', 'stack'"),
        ('kind = "move"', "cubes: a 'move' task needs at least one [[cubes]] entry"),
        ('kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]', "cubes[0].finish: missing"),
        ('kind = "rotate"\n[[cubes]]\nstart = [0.1, 0.15]\nred = "left"',
         "cubes[0].red: unknown value 'left'; allowed: ['front', 'back', 'up', 'down']"),
        ('kind = "rotate"\n[[cubes]]\nstart = [0.1, 0.15]\nred = "up"\nsize = 3',
         "cubes[0].size: unknown key"),
        ('kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [0.1, 0.16]\n'
         '[[cubes]]\nstart = [0.1, 0.16]\nfinish = [0.0, 0.2]', "overlaps"),
        ('kind = "move"\n[[cubes]]\nstart = [0.23, 0.29]\nfinish = [0.1, 0.15]',
         "cubes[0].start: 'holder at cube 1 start' at (0.230, 0.290) reaches off the board"),
        ('kind = "draw"', "strokes: a 'draw' task needs at least one [[strokes]] entry"),
        ('kind = "draw"\n[[strokes]]\npoints = [[0.1, 0.1], [0.15, 0.1]]',
         "strokes[0]: leaves the drawing sheet"),
        ('kind = "draw"\n[[strokes]]\narc = { start = [-0.1, 0.1], center = [-0.1, 0.12], '
         'angle = 0 }', "angle: must not be 0"),
        ('kind = "move"\nscene = 3', "scene: must be a string"),
    ],
)
def test_bad_tasks_write_nothing_and_say_why_in_one_line(tmp_path, capsys, text, words):
    out = tmp_path / "plan.json"
    code, stdout, err = run(capsys, "plan", str(write_task(tmp_path, text)), "--out", str(out))
    assert code == 2 and not out.exists()
    assert err.startswith("tenaci-opt: error: ") and err.count("\n") == 1, err
    assert words in err and "Traceback" not in err


def test_unreachable_cube_names_the_cube_and_the_reason(tmp_path, capsys):
    scene = tmp_path / "big.toml"
    scene.write_text("[board]\nx = [-0.5, 0.5]\ny = [-0.1, 0.5]\n")
    task = tmp_path / "far.toml"
    task.write_text(f'kind = "move"\nscene = "{scene}"\n[[cubes]]\nstart = [0.0, 0.42]\n'
                    'finish = [0.1, 0.15]')
    code, _, err = run(capsys, "plan", str(task), "--out", str(tmp_path / "p.json"))
    assert code == 2
    assert "cube 'cube 1'" in err and "unreachable with every approach" in err
    assert "facing down" in err and "facing straight" in err and "out of reach" in err


def test_missing_scene_and_unwritable_output(tmp_path, capsys):
    task = tmp_path / "task.toml"
    task.write_text('kind = "move"\nscene = "nowhere.toml"\n')
    code, _, err = run(capsys, "plan", str(task))
    assert code == 2 and "scene: no scene file at" in err
    blocked = tmp_path / "file"
    blocked.write_text("")
    code, _, err = run(capsys, "plan", TASK_2A, "--out", str(blocked / "plan.json"))
    assert code == 2 and "cannot write" in err


def test_verify_rejects_foreign_files(tmp_path, capsys):
    path = tmp_path / "plan.json"
    path.write_text('{"schema": 7}')
    code, _, err = run(capsys, "verify", str(path))
    assert code == 2 and "version 7 is not supported" in err


def test_bad_numbers_on_the_command_line(capsys):
    with pytest.raises(SystemExit) as info:
        main(["plan", TASK_2A, "--period", "-1"])
    assert info.value.code == 2 and "must be a number above 0" in capsys.readouterr().err


def test_plan_solves_as_many_motions_at_once_as_asked(tmp_path, capsys):
    out = tmp_path / "plan.json"
    code, stdout, _ = run(capsys, "plan", TASK_2A, "--planner", "optimised", "--threads", "1",
                          "--out", str(out))
    assert code == 0 and "verdict: PASSED" in stdout
    assert json.loads(out.read_text())["planner"] == "optimised"
    code, _, err = run(capsys, "plan", TASK_2A, "--threads", "1", "--out", str(out))
    assert code == 2 and "only the optimised planner" in err and "--planner baseline" in err
    for bad in ("0", "1.5"):
        with pytest.raises(SystemExit) as info:
            main(["plan", TASK_2A, "--planner", "optimised", "--threads", bad])
        assert info.value.code == 2 and "--threads" in capsys.readouterr().err


def test_the_solver_is_the_users_choice_and_each_motion_records_its_own(tmp_path, capsys):
    out = tmp_path / "plan.json"
    solvers = {}
    for solver in ("fatrop", "ipopt"):
        code, stdout, err = run(capsys, "plan", TASK_2A, "--planner", "optimised", "--solver",
                                solver, "--out", str(out))
        assert code == 0 and "verdict: PASSED" in stdout, err
        motions = json.loads(out.read_text())["settings"]["optimiser"]["motions"]
        solvers[solver] = {m["solver"] for m in motions if m["status"] == "optimised"}
    assert solvers["ipopt"] == {"ipopt"} and "fatrop" in solvers["fatrop"]
    code, _, err = run(capsys, "plan", TASK_2A, "--solver", "ipopt", "--out", str(out))
    assert code == 2 and "--solver ipopt: only the optimised planner" in err
    with pytest.raises(SystemExit) as info:
        main(["plan", TASK_2A, "--planner", "optimised", "--solver", "snopt"])
    assert info.value.code == 2 and "invalid choice: 'snopt'" in capsys.readouterr().err


def test_the_pen_lands_as_slowly_as_asked_and_the_plan_says_so(tmp_path, capsys, arm):
    from tenaci_opt.plans.plan_file import load_plan

    from .servo.test_tracking import leg_speeds

    out = tmp_path / "plan.json"
    drawing = str(REPO / "tasks" / "3-demo-day.toml")
    code, stdout, err = run(capsys, "plan", drawing, "--planner", "optimised",
                            "--pen-leg-speed", "0.02", "--pen-lift-speed", "0.04", "--out",
                            str(out))
    assert code == 0 and "verdict: PASSED" in stdout, err
    plan = load_plan(out)
    assert plan.settings["optimiser"]["pen_leg_speed_m_s"] == 0.02
    assert plan.settings["optimiser"]["pen_lift_speed_m_s"] == 0.04
    landing, lifting = leg_speeds(arm, plan)
    assert landing.max() <= 0.02 * (1 + 1e-3) and lifting.max() <= 0.04 * (1 + 1e-3)
    for option in ("--pen-leg-speed", "--pen-lift-speed"):
        code, _, err = run(capsys, "plan", drawing, option, "0.02", "--out", str(out))
        assert code == 2 and f"{option} 0.02: only the optimised planner" in err
        for bad in ("0", "-0.01", "fast"):
            with pytest.raises(SystemExit) as info:
                main(["plan", drawing, "--planner", "optimised", option, bad])
            assert info.value.code == 2 and option in capsys.readouterr().err


def test_verbose_says_what_the_planner_does(tmp_path):
    def plan(*flags):
        return subprocess.run([sys.executable, "-m", "tenaci_opt.cli", *flags, "plan",
                               str(TASK_2A), "--planner", "optimised", "--out",
                               str(tmp_path / "plan.json")], capture_output=True, text=True)

    quiet, verbose = plan(), plan("-v")
    assert quiet.returncode == verbose.returncode == 0
    assert "tenaci_opt.planners.optimised.planner" not in quiet.stderr
    said = [line for line in verbose.stderr.splitlines()
            if line.startswith("tenaci_opt.planners.optimised.planner: ")]
    assert len(said) >= 6 and any(": optimised duration" in line for line in said)


def test_a_task_nothing_can_do_is_refused_and_nothing_is_written(tmp_path, capsys):
    out = tmp_path / "plan.json"
    code, stdout, err = run(capsys, "plan", str(REPO / "tests" / "data" / "boxed-in.toml"),
                            "--planner", "optimised", "--out", str(out))
    assert code == 2 and not out.exists() and stdout == ""
    assert err.count("\n") == 1 and "'trapped' (cubes[0])" in err and "nearest miss" in err


def test_the_summary_says_what_the_task_planner_chose(planned):
    from tenaci_opt.planners import plan_summary

    text = plan_summary(planned(REPO / "tasks" / "2a-video.toml", "optimised").plan, "2a")
    assert "task planner: 3 transfers (cubes in the order cube 1, cube 2, cube 3)" in text
    assert "the reference's stops kept for" in text


def test_show_compares_two_plans(tmp_path, capsys):
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    run(capsys, "plan", TASK_2A, "--out", str(first))
    run(capsys, "plan", TASK_2A, "--planner", "baseline-scaled", "--out", str(second))
    code, _, _ = run(capsys, "show", str(first), str(second), "--out", str(tmp_path / "c.png"))
    assert code == 0 and Image.open(tmp_path / "c.png").width > 1500
    code, _, err = run(capsys, "show", str(first), str(second), "--out", str(tmp_path / "c.gif"))
    assert code == 2 and "use .png" in err


def test_simulate_streams_a_plan_through_the_servo_model(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    run(capsys, "plan", str(REPO / "tasks" / "3-demo-day.toml"), "--planner", "optimised",
        "--out", str(plan))
    code, stdout, _ = run(capsys, "simulate", str(plan))
    assert code == 0
    assert "cycles of 10 ms" in stdout and "pen tip off the strokes rms" in stdout
    assert "draw lift off:" in stdout  # a line per stop
    code, slow, _ = run(capsys, "simulate", str(plan), "--period", "0.05")
    assert code == 0 and "cycles of 50 ms" in slow
