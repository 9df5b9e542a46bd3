import numpy as np
import pytest
from PIL import Image

from tenaci_opt.core.atomic_io import OutputError
from tenaci_opt.studies.squares import trace_all_squares
from tenaci_opt.viz import arm_plots as plotting


def test_squares_picture_and_animation(arm, tmp_path):
    squares = trace_all_squares(arm, period=0.1)
    png = plotting.plot_squares(arm, squares, tmp_path / "squares.png")
    image = Image.open(png)
    assert image.width > 1000 and image.height > 300
    gif = plotting.animate_squares(arm, squares, tmp_path / "squares.gif", stride=6)
    with Image.open(gif) as anim:
        assert anim.n_frames == sum(len(range(0, len(s.q), 6)) for s in squares)
    assert not list(tmp_path.glob(".*"))  # no partial files left


def test_arm_drawing_puts_links_at_the_fk_frames(arm):
    import matplotlib.pyplot as plt

    fig = plt.figure()
    ax = plotting.new_3d_axes(fig)
    drawing = plotting.ArmDrawing(ax, arm)
    q = np.array([0.3, -0.2, 0.4, 0.1])
    drawing.update(q)
    xs, ys, zs = drawing.links.get_data_3d()
    np.testing.assert_allclose(np.column_stack([xs, ys, zs])[1:], arm.link_frames(q)[:, :3, 3])
    assert len(drawing.axes_lines) == 6 and all(len(lines) == 3 for lines in drawing.axes_lines)
    plt.close(fig)


def test_fk_sweep_moves_one_joint_at_a_time(arm):
    configurations = plotting.fk_sweep_configurations(arm, steps=5)
    moving = np.abs(configurations) > 0
    assert (moving.sum(axis=1) <= 1).all()
    assert set(np.flatnonzero(moving.any(axis=0))) == {0, 1, 2, 3}
    assert arm.within_limits(configurations).all()


def test_unknown_animation_format(arm, tmp_path):
    with pytest.raises(OutputError, match="allowed: .gif, .mp4"):
        plotting.animate_fk_sweep(arm, tmp_path / "sweep.avi")


def test_fk_sweep_animation(arm, tmp_path):
    gif = plotting.animate_fk_sweep(arm, tmp_path / "sweep.gif", steps=3)
    configurations = plotting.fk_sweep_configurations(arm, steps=3)
    # the GIF writer merges identical consecutive frames (each joint's turn-around point)
    distinct = 1 + int(np.any(np.diff(configurations, axis=0) != 0, axis=1).sum())
    with Image.open(gif) as anim:
        assert anim.n_frames == distinct
