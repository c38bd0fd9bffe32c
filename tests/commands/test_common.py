"""Tests of ipd_drake.commands.common: the flags of the demo and evaluate commands reach the
config they build."""

from __future__ import annotations

from ipd_drake.cli import build_parser
from ipd_drake.commands.common import demo_config
from ipd_drake.domains.planar.experiment import PlanarEvaluationConfig


def test_demo_flags_beyond_the_protocol_reach_its_config():
    """Every option a demo command offers is set in its config, none dropped silently."""
    parser, _ = build_parser()
    args = parser.parse_args(["demo", "planar", "--segment-stall", "600",
                              "--smoothing-budget", "7", "--strict-intersection-points"])
    config = demo_config(args, PlanarEvaluationConfig)
    assert config.planner.approach_stall_iterations == 600
    assert config.smoothing.iterations == 7
    assert config.strict_intersection_points
    default = demo_config(parser.parse_args(["demo", "planar"]), PlanarEvaluationConfig)
    assert default.planner.approach_stall_iterations == 0
