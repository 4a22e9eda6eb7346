"""denoc-bench render: a PNG picture of a robot, drawn offscreen (no display needed).

    denoc-bench render ROBOT -o robot.png [--q Q...] [--ee-link LINK] [--width PX] [--height PX]

The robot is exported to MJCF with its visual geometry (the scene ``denoc-bench export`` writes,
docs/export.md) and drawn by MuJoCo's renderer from the scene's overview camera, at the joint
values ``--q`` (default: zero).  MuJoCo reads ``MUJOCO_GL`` once, when it is imported, so each
OpenGL backend is tried in its own process: ``MUJOCO_GL`` if set, else ``egl`` (a GPU's or
Mesa's EGL, headless), then ``osmesa`` (Mesa's software renderer); ``make system-deps``
installs both.  For a user on a headless machine, where ``python -m mujoco.viewer`` cannot
open a window.

Exit 0 when written; 2 on bad input (unknown robot, --q of the wrong length or not finite, an
output that cannot be written, not a .png); 1 when no OpenGL backend can render (each one's
error named).  The PNG is written atomically: never half a file.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from reports.cli.commands._args import add_ee_link, load_cli_robot, positive_int

HELP = "draw a robot offscreen into a PNG (MuJoCo's renderer on EGL or OSMesa; no display)"

#: OpenGL backends tried in turn when MUJOCO_GL is not set
GL_BACKENDS = ("egl", "osmesa")
#: the largest picture side (px): MuJoCo's offscreen buffer and the PNG stay reasonable
MAX_SIDE = 8192


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name, or a .toml or .urdf file")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="PNG file to write")
    add_ee_link(p)
    p.add_argument(
        "--q",
        type=float,
        nargs="+",
        default=None,
        metavar="Q",
        help="joint values, n of them (rad or m; default: zero)",
    )
    p.add_argument("--width", type=positive_int, default=800, metavar="PX", help="default 800")
    p.add_argument("--height", type=positive_int, default=600, metavar="PX", help="default 600")


def _checks(args: argparse.Namespace, model) -> list[float]:
    """The pose (n,) from --q, or UserError naming the option."""
    from reports.errors import UserError

    n = model.dof
    q = [0.0] * n if args.q is None else list(args.q)
    if len(q) != n:
        raise UserError(f"--q: the robot has {n} joints, got {len(q)} values")
    if not all(math.isfinite(v) for v in q):
        raise UserError(f"--q: values must be finite, got {q}")
    return q


def _render(xml: str, q: list[float], width: int, height: int) -> tuple:
    """(picture (H, W, 3) uint8, the MUJOCO_GL that drew it), or (None, each backend's error)."""
    import os
    import subprocess
    import sys
    import tempfile

    import numpy as np

    root = str(Path(__file__).resolve().parents[3])  # the project: the child imports from it
    given = os.environ.get("MUJOCO_GL")
    errors = []
    with tempfile.TemporaryDirectory(prefix="denoc-render-") as tmp:
        scene, out = Path(tmp) / "scene.xml", Path(tmp) / "rgb.npy"
        scene.write_text(xml, encoding="utf-8")
        for gl in (given,) if given else GL_BACKENDS:
            env = {**os.environ, "MUJOCO_GL": gl}
            env.pop("PYOPENGL_PLATFORM", None)  # let MuJoCo set it for its backend
            env["PYTHONPATH"] = os.pathsep.join([root, env.get("PYTHONPATH", "")]).rstrip(
                os.pathsep
            )
            cmd = [sys.executable, "-m", "reports.cli.commands._render_child", str(scene)]
            cmd += [str(out), str(width), str(height), *(repr(float(v)) for v in q)]
            try:
                res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
            except subprocess.TimeoutExpired:
                errors.append(f"MUJOCO_GL={gl}: no picture within 300 s")
                continue
            if res.returncode == 0 and out.is_file():
                return np.load(out), gl
            last = (res.stderr.strip().splitlines() or [f"exit {res.returncode}"])[-1]
            errors.append(f"MUJOCO_GL={gl}: {last}")
    return None, errors


def run(args: argparse.Namespace) -> int:
    import io

    from rich.console import Console

    from reports.cli.commands.export_cmd import export_text
    from reports.cli.term import plural
    from reports.errors import UserError
    from reports.io import write_bytes_atomic
    from reports.runs.outdir import ensure_writable_file

    out = Path(args.output)
    if out.suffix.lower() != ".png":
        raise UserError(f"-o: the picture is a PNG file, ending in .png; got '{out}'")
    for flag, v in (("--width", args.width), ("--height", args.height)):
        if v > MAX_SIDE:
            raise UserError(f"{flag}: at most {MAX_SIDE} px, got {v}")
    ensure_writable_file(out, "-o")  # before the work: an unwritable place fails now
    model = load_cli_robot(args.robot, args.ee_link).model
    q = _checks(args, model)
    rgb, how = _render(export_text(model, "mjcf"), q, args.width, args.height)
    con = Console(highlight=False, soft_wrap=True)
    if rgb is None:
        Console(stderr=True, highlight=False, soft_wrap=True).print(
            "denoc-bench render: error: no OpenGL backend could draw offscreen ("
            + "; ".join(how)
            + "); `make system-deps` installs Mesa's EGL and OSMesa",
            markup=False,
        )
        return 1
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import image

    buf = io.BytesIO()
    image.imsave(buf, rgb, format="png")
    try:
        write_bytes_atomic(out, buf.getvalue())
    except OSError as exc:
        raise UserError(f"-o: cannot write '{out}': {exc.strerror or exc}") from None
    outside = [
        f"{j.name} {v:g}"
        for j, v in zip(model.joints, q, strict=True)
        if j.limits.has_position and not j.limits.lower <= v <= j.limits.upper
    ]
    con.print(
        f"wrote {out} (robot '{model.name}', {plural(model.dof, 'joint')}, q = {q}, "
        f"{args.width} x {args.height} px, MUJOCO_GL={how})",
        markup=False,
    )
    if outside:
        con.print(f"note: outside the declared joint limits: {', '.join(outside)}", markup=False)
    return 0
