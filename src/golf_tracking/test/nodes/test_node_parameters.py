"""The ROS parameters of the nodes that declare them from config classes (club_tracker, joint_tracker,
motion_optimizer): names, types, defaults, ranges, read_only, constraints and descriptions, against the
table a ROS user sees (``ros2 param describe``). A change here changes the nodes' interface."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import pytest
from node_harness import private_context
from rclpy.context import Context

from golf_tracking.core.club.config import ClubConfig
from golf_tracking.core.club.phases import PhaseConfig
from golf_tracking.core.fit.config import FitConfig
from golf_tracking.core.joints.wsl_config import WSLConfig
from golf_tracking.nodes import motion_optimizer
from golf_tracking.nodes.base import GolfNode
from golf_tracking.nodes.club_tracker import ClubTrackerNode, model_key_times
from golf_tracking.nodes.joint_tracker import JointTrackerNode
from golf_tracking.nodes.motion_optimizer import MotionOptimizerNode

pytestmark = pytest.mark.dds

# (name, ParameterType, default (None = an empty array), float range, integer range, read_only,
#  additional constraints, description)
Row = tuple[str, int, Any, "tuple[float, float, float] | None", "tuple[int, int, int] | None", bool, str, str]

CLUB_TRACKER: list[Row] = [
    ('flush_timeout_s', 3, 0.5, (0.05, 60.0, 0.0), None, False, '',
     'Live: seconds without a new image after which every pending image is finalised. Offline '
     "(the stream ends on bag_player's end-of-stream marker): seconds of silence after which a"
     ' graph that never delivered a mask or a plate is processed without them'),
    ('fps', 3, 0.0, (0.0, 1000.0, 0.0), None, True, '',
     'Frame rate for phase timing, Hz (0 = from the image stamps)'),
    ('grip_extension', 3, 0.04, (0.0, 0.5, 0.0), None, True, '',
     'Hands point = visible shaft end + this x shaft length'),
    ('key_times', 8, None, None, None, True, '',
     'Normalised model times of address, top, impact, finish for mu_init (empty = the shipped '
     "motion model's)"),
    ('lookahead', 2, 3, None, (0, 30, 1), True, '',
     'Frames of look-ahead of the club smoother (its latency)'),
    ('mask_wait_frames', 2, 2, None, (0, 100, 1), True, '',
     'Newer images after which an image is processed without its mask (live runs; offline runs'
     ' wait for every mask, up to flush_timeout_s, so results do not depend on timing)'),
    ('max_age_s', 3, 0.5, (0.0, 60.0, 0.0), None, True, '',
     "Live: a frame older than this (image stamp vs the node's clock) is dropped, not processed, and "
     "counted in the diagnostics' dropped_frames; 0 = never (offline runs drop nothing)"),
    ('max_gap', 2, 20, None, (1, 1000, 1), True, '',
     'Frames bridged without a detection before the track is lost'),
    ('nominal_swing_s', 3, 2.0, (0.2, 20.0, 0.0), None, True, '',
     'Nominal address-to-finish duration, s (mu before the next key posture is seen)'),
    ('offline', 1, False, None, None, True, '',
     'Reliable QoS on the image topic (lossless offline runs)'),
    ('stroke', 4, 'auto', None, None, True, 'one of: auto, swing, putt',
     'Stroke whose phase rules are used: swing, putt, or auto (putt while the hands stay under '
     'PuttConfig.swing_rise shaft lengths above address, core.club.stroke)'),
    ('use_background', 1, True, None, None, True, '',
     'Use the background plate for shaft evidence when it is published'),
    ('use_mask', 1, True, None, None, True, '',
     'Join each image with its foreground mask'),
]

JOINT_TRACKER: list[Row] = [
    ('auto_init', 1, True, None, None, True, '',
     'Without explicit initial positions, fit the mean address posture to the foreground mask'),
    ('forgetting', 3, 0.05, (0.001, 0.5, 0.0), None, True, '',
     'Online EM forgetting factor alpha per frame'),
    ('handedness', 4, 'auto', None, None, True, 'one of: auto, right, left',
     "Golfer handedness of the automatic initialisation's templates: right, left, or auto (both; "
     'core.joints.handed_init)'),
    ('init_file', 4, '', None, None, True, '',
     "YAML file {joints: {name: [u, v]}} of initial positions px ('' = none)"),
    ('init_min_iou', 3, 0.6, (0.0, 1.0, 0.0), None, False, '',
     'Smallest silhouette IoU accepted by the automatic initialisation'),
    ('initial_uv', 8, None, None, None, True, '',
     "Initial positions u0, v0, u1, v1, ... px in 'joints' order (empty = not given)"),
    ('iterations', 2, 4, None, (1, 50, 1), True, '',
     'Gauss-Newton iterations per pyramid level'),
    ('joints', 9, ['head', 'left_knee', 'right_knee', 'left_ankle', 'right_ankle'], None, None, True, '',
     'Joint names to track, in output order (skeleton joint names)'),
    ('lost_frames', 2, 6, None, (1, 1000, 1), True, '',
     'Frames of collapsed likelihood before a joint is flagged lost'),
    ('mask_topic', 4, '/golf/foreground_mask', None, None, True, '',
     'mono8 foreground mask topic used by the automatic initialisation'),
    ('mask_wait_s', 3, 2.0, (0.0, 60.0, 0.0), None, True, '',
     'Longest wait (wall time) for the mask of a buffered image before it is published empty'),
    ('max_age_s', 3, 0.5, (0.0, 60.0, 0.0), None, True, '',
     "Live: a frame older than this (image stamp vs the node's clock) is dropped, not processed, and "
     "counted in the diagnostics' dropped_frames; 0 = never (offline runs drop nothing)"),
    ('max_pending', 2, 2, None, (1, 1000, 1), True, '',
     'Images buffered while waiting for the mask of the initialisation frame (keep below the '
     "player's max_lead)"),
    ('offline', 1, False, None, None, True, '',
     'Reliable image QoS (bag replay)'),
    ('orientations', 2, 4, None, (1, 16, 1), True, '',
     'Quadrature filter orientations'),
    ('patch_radius_px', 2, 12, None, (4, 64, 1), True, '',
     'Half side of the tracked patch, px'),
    ('pyramid_levels', 2, 2, None, (1, 4, 1), True, '',
     'Coarse-to-fine pyramid levels'),
    ('reacquire_radius_px', 2, 24, None, (1, 256, 1), True, '',
     'Search radius around the last good position for re-acquisition, px'),
    ('report_hidden', 1, False, None, None, True, '',
     'After an automatic initialisation, publish confidence 0 for joints hidden behind a '
     "nearer one at address while their patch still coincides with the nearer joint's"),
    ('scale_with_image', 1, True, None, None, True, '',
     'Pixel sizes below are for 480-line images; scale them by image height / 480 (patch, '
     'wavelength, margins)'),
    ('search_margin_px', 2, 16, None, (0, 128, 1), True, '',
     'Largest unpredicted motion per frame the coarse level covers, px'),
    ('use_background', 1, True, None, None, True, '',
     'Ignore patch data matching the background plate'),
    ('wavelength_px', 3, 8.0, (3.0, 64.0, 0.0), None, True, '',
     'Quadrature filter wavelength, px'),
]

MOTION_OPTIMIZER: list[Row] = [
    ('club_head_reach', 3, 0.83, (0.5, 1.0, 0.0), None, False, '',
     "Fraction of the club's length (grip to head) at which the observed club head lies"),
    ('club_head_sigma_px', 3, 10.0, (0.0, 100.0, 0.0), None, False, '',
     "Club head observation sigma while the body scale is refined, px (0 = the table's)"),
    ('correspondence_points', 2, 16, None, (0, 500, 1), False, '',
     'Most point correspondences per frame pair (0 = off)'),
    ('decision_frames', 2, 90, None, (1, 1000, 1), True, '',
     "With handedness or stroke 'auto': most frames held back until the address and top postures are "
     'known (then the choice is made on what arrived)'),
    ('default_mu', 3, 0.0, (0.0, 1.0, 0.0), None, False, '',
     'Normalised time of the first frame when no mu_init arrived'),
    ('handedness', 4, 'auto', None, None, True, 'one of: auto, right, left',
     "The golfer's handedness: 'left' fits the mirror image of the right-handed motion model; 'auto' "
     "chooses by the models' costs at the key postures (core.fit.choice)"),
    ('height', 3, 0.0, (0.0, 2.5, 0.0), None, False, '',
     "Golfer's standing height, m: a strong prior on the body scale (0 = unknown)"),
    ('init_yaws', 2, 8, None, (1, 72, 1), False, '',
     'Orientations about the vertical tried at initialisation (8 = every 45 deg from face-on: the '
     'textbook views, their opposites and the views between)'),
    ('max_age_s', 3, 0.5, (0.0, 60.0, 0.0), None, True, '',
     "Live: a frame older than this (image stamp vs the node's clock) is dropped, not processed, and "
     "counted in the diagnostics' dropped_frames; 0 = never (offline runs drop nothing)"),
    ('max_jacobians', 2, 1, None, (1, 100, 1), False, '',
     'Jacobians (Levenberg-Marquardt steps) per window in steady state'),
    ('max_pending', 2, 30, None, (1, 1000, 1), False, '',
     'Most frames waiting for inputs'),
    ('model_file', 4, '', None, None, True, '',
     'Motion model file (.npz of `golf-swing model build`) fitted instead of the shipped full-swing model; '
     'empty = the shipped one'),
    ('offline', 1, False, None, None, True, '',
     'Reliable QoS on the image topic (lossless offline runs)'),
    ('offline_wait_s', 3, 30.0, (0.0, 600.0, 0.0), None, False, '',
     "Longest wait for a frame's inputs when offline, s"),
    ('refine_focal', 1, False, None, None, False, '',
     'Estimate a focal-length factor over the first windows'),
    ('refine_scale', 1, True, None, None, False, '',
     'Estimate a global body scale over the first windows'),
    ('refine_windows', 2, 12, None, (0, 10000, 1), False, '',
     'Windows over which scale/focal are refined'),
    ('root_override', 8, None, None, None, False, '',
     "Initial pose of the model's golfer frame in camera_optical [x, y, z (m), rx, ry, rz "
     '(rad, rotation vector)] instead of the silhouette guess; empty = automatic'),
    ('scale_guess', 3, 1.0, (0.5, 2.0, 0.0), None, False, '',
     'Body size relative to the model skeleton (1.52 m standing)'),
    ('silhouette_samples', 2, 80, None, (0, 2000, 1), False, '',
     'Foreground samples per frame for the silhouette term'),
    ('stroke', 4, 'auto', None, None, True, 'one of: auto, swing, putt',
     "The stroke: 'swing' (full-swing model), 'putt' (putt model) or 'auto' (chosen like handedness)"),
    ('sync_wait_s', 3, 2.0, (0.0, 60.0, 0.0), None, False, '',
     "Longest wait for a frame's inputs, s"),
    ('use_landmarks', 1, True, None, None, True, '',
     'Fit the learned body landmarks (/golf/body_landmarks, when published) as joint-projection terms'),
    ('wait_for', 9, ['mask', 'joints_2d', 'club', 'mu_init', 'landmarks'], None, None, False, '',
     'Inputs a frame waits for (subset of mask, joints_2d, club, mu_init, landmarks; only those with a '
     'publisher are waited for)'),
    ('weight_correspondences', 3, 1.0, (0.0, 1000.0, 0.0), None, False, '',
     'Weight of the correspondences term (0 = off)'),
    ('weight_joints', 3, 1.0, (0.0, 1000.0, 0.0), None, False, '',
     'Weight of the joints term (0 = off)'),
    ('weight_outside', 3, 1.0, (0.0, 1000.0, 0.0), None, False, '',
     'Weight of the outside term (0 = off)'),
    ('weight_silhouette', 3, 1.0, (0.0, 1000.0, 0.0), None, False, '',
     'Weight of the silhouette term (0 = off)'),
    ('window', 2, 3, None, (1, 10, 1), True, '',
     'Frames per sliding window (f)'),
]


@pytest.fixture
def ctx() -> Iterator[Context]:
    with private_context(17) as c:
        yield c


def parameter_table(node: GolfNode) -> list[Row]:
    """The node's declared parameters as rows, sorted by name (rclpy's own two left out)."""
    rows: list[Row] = []
    for name in sorted(node.get_parameters_by_prefix("")):
        if name in ("start_type_description_service", "use_sim_time"):
            continue
        d = node.describe_parameter(name)
        value = node.get_parameter_or(name).value
        if value is not None and not isinstance(value, (bool, int, float, str)):
            value = list(value)
        fr = [(r.from_value, r.to_value, r.step) for r in d.floating_point_range]
        ir = [(r.from_value, r.to_value, r.step) for r in d.integer_range]
        rows.append((name, d.type, value, fr[0] if fr else None, ir[0] if ir else None, d.read_only,
                     d.additional_constraints, d.description))
    return rows


@pytest.mark.parametrize(("make", "expected"), [
    (ClubTrackerNode, CLUB_TRACKER),
    (JointTrackerNode, JOINT_TRACKER),
    (MotionOptimizerNode, MOTION_OPTIMIZER),
], ids=["club_tracker", "joint_tracker", "motion_optimizer"])
def test_declared_parameters(ctx: Context, make: Any, expected: list[Row]) -> None:
    node = make(context=ctx)
    try:
        got = parameter_table(node)
        assert [r[0] for r in got] == [r[0] for r in expected]
        for g, e in zip(got, expected, strict=True):
            assert g == e
    finally:
        node.destroy_node()


def test_default_configs(ctx: Context) -> None:
    """With no overrides the nodes run the configs' own defaults (the shipped model's key times)."""
    club, joints = ClubTrackerNode(context=ctx), JointTrackerNode(context=ctx)
    fit = MotionOptimizerNode(context=ctx)
    try:
        assert club.club_config == ClubConfig()
        assert club.phase_config == PhaseConfig(key_times=model_key_times())
        assert joints.cfg.wsl == WSLConfig()
        # the configs' defaults, but for what the club tracker's club head is (the fit's default is the
        # ground truth's club head)
        tracker = motion_optimizer.CLUB_TRACKER
        assert fit.fit_config == replace(FitConfig(), club_head_reach=tracker["club_head_reach"],
                                         club_head_sigma_px=tracker["club_head_sigma_px"])
        assert fit.fit_config.solver.max_njev == 1 and fit.fit_config.matching.max_points == 16
    finally:
        for n in (club, joints, fit):
            n.destroy_node()
