"""denoc-bench render: a PNG of the robot drawn offscreen, and its bad input.

The picture is checked as a picture: a PNG that decodes to the size asked for, not one flat
colour, with the end-effector's red sphere (the export's visual marker, docs/export.md) in
it; and the robot's silhouette moves with ``--q``: a bent UR5 changes a large share of the
pixels and moves the sphere.  Bad input (an unknown robot, --q of the wrong length, an
output that cannot be written, a name that is not .png) is one line on stderr, exit 2, and
no file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from robot_helpers import robot_data_file

from reports.cli.main import main

UR5 = ("ur_description/urdf/ur5_robot.urdf", "tool0")
W, H = 320, 240


def _render(tmp_path: Path, name: str, *q: str) -> np.ndarray:
    from matplotlib import image

    out = tmp_path / f"{name}.png"
    argv = ["render", robot_data_file(UR5[0]), "--ee-link", UR5[1], "-o", str(out)]
    argv += ["--width", str(W), "--height", str(H)]
    if q:
        argv += ["--q", *q]
    assert main(argv) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = image.imread(out)
    assert img.shape[:2] == (H, W)
    return img[..., :3]


def _red(img: np.ndarray) -> np.ndarray:
    """(row, column) of the pixels of the end-effector's red sphere."""
    mask = (img[..., 0] > 0.55) & (img[..., 1] < 0.25) & (img[..., 2] < 0.25)
    return np.argwhere(mask)


@pytest.mark.slow  # two offscreen renders, each in its own process
def test_render_draws_the_robot_and_follows_q(tmp_path):
    straight = _render(tmp_path, "zero")
    bent = _render(tmp_path, "bent", "1", "-1", "1", "-1", "1", "-1")
    for img in (straight, bent):
        assert img.std() > 0.05  # not a blank canvas
        assert len(_red(img)) > 20  # the end-effector's sphere is in the picture
    changed = np.abs(straight - bent).max(axis=2) > 0.1
    assert changed.mean() > 0.02, changed.mean()  # the silhouette moved
    moved = np.linalg.norm(_red(straight).mean(axis=0) - _red(bent).mean(axis=0))
    assert moved > 10, moved  # px: the end-effector is elsewhere


BAD = [
    (["r2d2", "-o", "{tmp}/x.png"], "r2d2"),
    (["rp", "--q", "0.1", "-o", "{tmp}/x.png"], "--q"),
    (["rp", "--q", "0.1", "nan", "-o", "{tmp}/x.png"], "--q"),
    (["rp", "-o", "/proc/denoc-bench/x.png"], "-o"),
    (["rp", "-o", "{tmp}/x.jpg"], ".png"),
    (["rp", "--width", "9000", "-o", "{tmp}/x.png"], "--width"),
]


@pytest.mark.parametrize("args,word", BAD, ids=[f"{i}-{b[1]}" for i, b in enumerate(BAD)])
def test_render_bad_input_is_one_line(tmp_path, capsys, args, word):
    argv = ["render", *(a.format(tmp=tmp_path) for a in args)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err and "Traceback" not in err, err
    assert not list(tmp_path.glob("x.*"))
