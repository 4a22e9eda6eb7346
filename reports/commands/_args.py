"""Command-line options that several commands share, declared once."""

from __future__ import annotations

import argparse


def add_ee_link(p: argparse.ArgumentParser) -> None:
    """``--ee-link LINK``: the end-effector link of a URDF robot (check, export, init-scenario)."""
    p.add_argument(
        "--ee-link",
        metavar="LINK",
        default=None,
        help="end-effector link of a URDF robot (default: its only leaf link)",
    )
