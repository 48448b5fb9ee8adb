"""``deltaest identify``: the friction of eq. (36) fitted per joint to a log (docs/logs.md).

    deltaest identify LOG [--robot ROBOT.toml] [--estimator amb|akf] [log options] [--out DIR]

Writes friction.toml (a [friction] section for a scenario), identify.json (parameters, 95 %
intervals, residuals, visited velocity ranges, what is not identifiable) and friction.png.
"""

from __future__ import annotations

import argparse

from ..identify import identify_friction
from . import utils
from .estimate import add_log_arguments, config_from_args, log_from_args

HELP = "identify the joint friction of eq. (36) from a log"
DESCRIPTION = (
    "Fit the friction of eq. (36) per joint to what the estimated disturbance leaves after the "
    "model's own terms, and write friction.toml, identify.json and friction.png."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_log_arguments(parser, "deltaest-identify")
    parser.add_argument("--estimator", choices=("amb", "akf"),
                        help="the disturbance estimate fitted (default: the AMB when the log has "
                        "an accelerometer, else the AKF)")


def run(args: argparse.Namespace) -> int:
    robot, config = config_from_args(args)
    log = log_from_args(args)
    out = utils.prepare_out(args.out, args.force)
    fit = identify_friction(log, robot=robot, config=config, estimator=args.estimator)
    text = fit.to_toml()
    files = [utils.write_atomic(out / "friction.toml", lambda p: p.write_text(text))]
    if not args.no_figures:
        files.append(utils.write_figure(out / "friction.png", fit.figure()))
    summary = {**fit.summary(), "files": [p.name for p in files] + ["identify.json"]}
    utils.write_json(out / "identify.json", summary)
    print(f"{log.source}: {fit.source['zeta']}; {fit.source['ddtheta']}")
    for j, jf in enumerate(fit.joints, start=1):
        gammas = ", ".join(f"{g:.4g}" for g in jf.gamma)
        print(f"  joint {j}: gamma1..6 = [{gammas}], residual RMS {jf.rms:.3g} N·m, "
              f"visited {jf.velocity_range[0]:.3g}..{jf.velocity_range[1]:.3g} rad/s")
    for note in fit.notes:
        print("  note: " + note)
    print(f"wrote {len(files) + 1} files to {out}")
    return 0
