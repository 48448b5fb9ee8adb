"""``deltaest estimate``: the estimators side by side over a recorded log (docs/logs.md).

    deltaest estimate LOG [--robot ROBOT.toml] [--set akf.n_r=1e4 ...] [--estimators akf,lfdm]
                      [--map theta1=joint_a_pos ...] [log options] [--out DIR]

ROBOT.toml is scenario-like: [robot] (with [model] on top where given: the model the controller
used) is the robot model, [akf], [lfdm], [momentum] and [eso] the tuning, [friction] (e.g.
written by ``identify``) the friction model the model-aided AKF ("akf_model") predicts. Writes
estimates.csv, summary.json and figures. The log options here are shared with ``identify``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ..consistency import summary_lines
from ..estimation import ESTIMATORS, OBSERVERS, TUNING
from ..logs import Log, LogStream, iter_log, load_log, parse_mapping
from ..scenario import Scenario
from ..streaming import estimate_stream
from . import utils
from .simulate import apply_override

HELP = "run the estimators over a recorded log"
DESCRIPTION = (
    "Run the AKF, LFDM and AMB (and on request the momentum observer, the ESO and the "
    "model-aided AKF) side by side over a log (CSV, NPZ, Parquet or a ROS 2 bag; docs/logs.md) "
    "and write estimates.csv, summary.json and figures."
)
#: Seconds at the start of the log left out of the consistency report by default.
WARMUP = 0.5
#: The options that only a ROS 2 bag reads, with their defaults.
BAG_OPTIONS = {"joint_topic": "/joint_states", "imu_topic": "/imu", "joints": None}


def add_log_arguments(parser: argparse.ArgumentParser, default_out: str) -> None:
    """The log, the robot and tuning, the reader's options and the output directory."""
    parser.add_argument("log", type=Path, metavar="LOG", help=".csv, .npz, .parquet or .mcap")
    parser.add_argument("--robot", type=Path, metavar="ROBOT.toml",
                        help="scenario-like TOML/JSON: [robot] (and [model]), [akf], [lfdm], "
                        "[momentum], [eso], [friction]")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE", help="override a value of ROBOT.toml")
    parser.add_argument("--map", dest="mapping", action="append", default=[],
                        metavar="SCHEMA=COLUMN", help="the file's name of a schema column")
    parser.add_argument("--torque", choices=("held", "at_sample"), default="held",
                        help="each row's torque was held over the interval before it (default)"
                        " or applied from it on")
    parser.add_argument("--angle-unit", choices=("rad", "deg"), default="rad",
                        help="unit of theta and dtheta (default rad)")
    parser.add_argument("--counts-per-rev", type=utils.positive_float, metavar="N",
                        help="theta and dtheta are encoder counts of N per revolution")
    parser.add_argument("--accel-includes-gravity", action="store_true",
                        help="the accelerometer reads specific force (gravity included)")
    parser.add_argument("--dt", type=utils.positive_float, metavar="S",
                        help="sample time T (default: recorded in the file, else inferred)")
    parser.add_argument("--jitter", type=utils.nonnegative_float, default=0.1, metavar="F",
                        help="accepted timing jitter, a fraction of T (default 0.1)")
    parser.add_argument("--joint-topic", default=BAG_OPTIONS["joint_topic"],
                        help="ROS 2 bags: the sensor_msgs/JointState topic")
    parser.add_argument("--imu-topic", default=BAG_OPTIONS["imu_topic"],
                        help="ROS 2 bags: the sensor_msgs/Imu topic ('' for none)")
    parser.add_argument("--joints", metavar="A,B,C",
                        help="ROS 2 bags: the three joint names in order")
    utils.add_output_arguments(parser, default_out)


def config_from_args(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, Any]]:
    """(robot keys, {akf, lfdm, momentum, eso, friction}) from --robot and --set."""
    config: dict[str, Any] = {}
    if args.robot is not None:
        config = Scenario.from_file(args.robot).to_dict()
    for assignment in args.overrides:
        apply_override(config, assignment)
    Scenario(config)
    robot = {**config.get("robot", {}), **config.get("model", {})}
    return robot, {k: v for k, v in config.items() if k in (*TUNING, "friction")}


def _reader_options(args: argparse.Namespace) -> dict[str, Any]:
    if Path(args.log).suffix.lower() != ".mcap":
        for key, default in BAG_OPTIONS.items():
            if getattr(args, key) != default:
                raise utils.CliError(
                    f"--{key.replace('_', '-')} applies to ROS 2 bags (.mcap) only, not to"
                    f" {Path(args.log).name}"
                )
    return {
        "columns": parse_mapping(args.mapping), "torque": args.torque,
        "angle_unit": args.angle_unit, "counts_per_rev": args.counts_per_rev,
        "accel_includes_gravity": args.accel_includes_gravity, "dt": args.dt,
        "jitter": args.jitter, "joint_topic": args.joint_topic,
        "imu_topic": args.imu_topic or None,
        "joints": None if args.joints is None else utils.names(args.joints, "--joints"),
    }


def log_from_args(args: argparse.Namespace) -> Log:
    """The whole log (``identify``)."""
    return load_log(args.log, **_reader_options(args))


def stream_from_args(args: argparse.Namespace) -> LogStream:
    """The log read in chunks (``estimate``: bounded memory, docs/logs.md "Memory")."""
    return iter_log(args.log, **_reader_options(args))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_log_arguments(parser, "deltaest-estimate")
    parser.add_argument("--estimators", metavar="LIST",
                        help=f"comma-separated subset of {','.join(ESTIMATORS + OBSERVERS)} "
                        f"(default: {','.join(ESTIMATORS)} as far as the log allows; the AMB "
                        "needs ax, ay, az)")
    parser.add_argument("--warmup", type=utils.nonnegative_float, default=WARMUP, metavar="S",
                        help=f"seconds left out of the consistency report (default {WARMUP:g})")


def run(args: argparse.Namespace) -> int:
    robot, config = config_from_args(args)
    estimators = None if args.estimators is None else utils.names(args.estimators, "--estimators")
    log = stream_from_args(args)
    out = utils.prepare_out(args.out, args.force)
    friction = config.pop("friction", None)
    if friction is not None and "akf_model" not in (estimators or ()):
        friction = None  # the [friction] section tunes only the model-aided AKF
    # The estimates go to estimates.csv chunk by chunk; the report and the figures are
    # accumulated on the way (the same numbers as de.estimate's, docs/logs.md "Memory").
    res = estimate_stream(log, robot=robot, estimators=estimators, config=config,
                          friction=friction, after=args.warmup, progress=True)
    files = [utils.write_atomic(out / "estimates.csv", res.run)]
    after = args.warmup if log.t_last - log.t_first > 2 * args.warmup else 0.0
    if not args.no_figures:
        files += [utils.write_figure(out / name, fig) for name, fig in res.figures(after).items()]
    summary = res.summary(after)
    summary["files"] = [p.name for p in files] + ["summary.json"]
    utils.write_json(out / "summary.json", summary)
    print(f"{log.source}: {log.rows} rows, T = {log.dt:g} s, {log.dropped} dropped samples, "
          f"{3 * len(res.estimators)} estimate columns ({', '.join(res.estimators)})")
    if "mse" in summary:
        print("MSE against the log's ground truth, (N·m)^2, joints 1/2/3:")
        width = max(5, *(len(name) + 1 for name in res.estimators))
        for name, mse in res.mse().items():
            print(f"  {name.upper():{width}s} " + " / ".join(f"{v:.3e}" for v in np.asarray(mse)))
    if "consistency" in summary:
        print(f"AKF consistency (t ≥ {after:g} s after the first sample):")
        for line in summary_lines(summary["consistency"]):
            print("  " + line)
    print(f"wrote {len(files) + 1} files to {out}")
    return 0
