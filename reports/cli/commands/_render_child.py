"""One offscreen render in its own process (MuJoCo reads MUJOCO_GL once, at import):

    MUJOCO_GL=egl|osmesa python -m reports.cli.commands._render_child SCENE.xml OUT.npy W H Q...

Writes the (H, W, 3) uint8 picture of :func:`backends.render.render_mjcf` to OUT.npy; exit 1
with the error on stderr when the GL backend cannot render (the parent then tries the next).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def main(argv: list[str]) -> int:
    from backends.render import render_mjcf

    scene, out, w, h, *q = argv
    rgb = render_mjcf(Path(scene).read_text(encoding="utf-8"), np.array(q, float), int(w), int(h))
    np.save(out, rgb)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
