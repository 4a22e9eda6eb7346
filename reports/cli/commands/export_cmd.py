"""denoc-bench export: write a robot as URDF or MJCF, exactly as the bench models it.

See docs/export.md.  Exit 0 when written, 2 on bad input (unknown robot, bad file, unknown
format, an output path that cannot be written, MJCF without MuJoCo).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from reports.cli.commands._args import add_ee_link, load_cli_robot
from reports.cli.term import plural

HELP = "export a robot (built-in name, .toml or .urdf) as a URDF or MJCF file"

FORMATS = ("urdf", "mjcf")
_SUFFIX_FORMAT = {".urdf": "urdf", ".mjcf": "mjcf", ".xml": "mjcf"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT", help="built-in robot name, or a .toml or .urdf file")
    p.add_argument(
        "--format",
        choices=FORMATS,
        default=None,
        help="output format (default: from the -o suffix, .urdf -> urdf, .xml/.mjcf -> mjcf)",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="file to write")
    add_ee_link(p)
    p.add_argument(
        "--drop-armature",
        action="store_true",
        help="URDF only: leave joint armature out (URDF cannot express it) instead of refusing",
    )
    p.add_argument(
        "--principal-inertia",
        action="store_true",
        help="URDF only: write each inertia in its principal axes (needed by PyBullet for "
        "full precision, see docs/export.md)",
    )
    p.add_argument(
        "--no-visuals",
        action="store_true",
        help="leave out the visual-only geometry (capsules, end-effector sphere; in MJCF also "
        "floor, light and camera) that lets viewers show the robot; dynamics are the same",
    )


def _format(args: argparse.Namespace) -> str:
    from reports.errors import UserError

    if args.format:
        return args.format
    fmt = _SUFFIX_FORMAT.get(Path(args.output).suffix.lower())
    if fmt is None:
        raise UserError(
            f"--format: not given, and the suffix of '{args.output}' names no format; "
            f"use --format {' or --format '.join(FORMATS)}"
        )
    return fmt


def export_text(
    model,
    fmt: str,
    *,
    principal_inertia: bool = False,
    drop_armature: bool = False,
    visuals: bool = True,
) -> str:
    """The file text of ``model`` in format ``fmt`` ("urdf" or "mjcf"), with the visual-only
    geometry of :mod:`backends.visuals` unless ``visuals`` is false."""
    from reports.errors import UserError

    if fmt == "urdf":
        from backends.urdf_writer import ArmatureNotRepresentable, to_urdf

        try:
            return to_urdf(
                model,
                principal_inertia=principal_inertia,
                drop_armature=drop_armature,
                visuals=visuals,
            )
        except ArmatureNotRepresentable as exc:
            raise UserError(f"{exc} (--format mjcf, or --drop-armature)") from None
    for flag, given in (
        ("--principal-inertia", principal_inertia),
        ("--drop-armature", drop_armature),
    ):
        if given:
            raise UserError(f"{flag}: applies to --format urdf only")
    try:
        from backends.mjcf import to_mjcf_xml
    except ImportError as exc:
        raise UserError(
            f"--format mjcf needs MuJoCo ({exc}); pip install 'denoc-bench[mujoco]'"
        ) from None
    return to_mjcf_xml(model, visuals=visuals)


def run(args: argparse.Namespace) -> int:
    from reports.errors import UserError
    from reports.io import write_text_atomic

    fmt = _format(args)
    model = load_cli_robot(args.robot, args.ee_link).model
    text = export_text(
        model,
        fmt,
        principal_inertia=args.principal_inertia,
        drop_armature=args.drop_armature,
        visuals=not args.no_visuals,
    )
    out = Path(args.output)
    try:
        write_text_atomic(out, text)
    except OSError as exc:
        raise UserError(f"-o: cannot write '{out}': {exc.strerror or exc}") from None
    visuals = "no visuals" if args.no_visuals else "with visual geometry"
    con = Console(highlight=False, soft_wrap=True)
    con.print(
        f"wrote {out} ({fmt}, robot '{model.name}', {plural(model.dof, 'joint')}, {visuals})",
        markup=False,
    )
    if fmt == "mjcf" and not args.no_visuals:
        con.print(f"view it: python -m mujoco.viewer --mjcf {out}", markup=False)
    if fmt == "urdf":
        from backends.urdf_writer import URDF_GRAVITY, gravity_is_standard

        if not gravity_is_standard(model):
            g = " ".join(repr(float(x)) for x in model.gravity)
            Console(stderr=True, highlight=False, soft_wrap=True).print(
                f"denoc-bench export: note: robot '{model.name}' has gravity {g} m/s^2 in its "
                "base frame; URDF has no field for it and readers assume "
                f"{' '.join(map(str, URDF_GRAVITY))} (it is kept in a comment; MJCF keeps it)",
                markup=False,
            )
    return 0
