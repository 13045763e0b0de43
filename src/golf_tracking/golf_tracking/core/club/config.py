"""Parameters of the club tracker, one frozen dataclass per concern, and the package's error type.

:class:`ClubConfig` holds what the club_tracker node exposes (``lookahead``, ``grip_extension``,
``max_gap`` as :func:`~golf_tracking.core.config.setting` fields) and one sub-config per stage:

* :class:`EvidenceConfig`: the per-frame shaft hypotheses (thin-bar evidence, LSD, pairing, merging);
* :class:`GateConfig`: the fixed-lag dynamic programme (residual scales, gates, costs, the start);
* :class:`FollowConfig`: following a hypothesis' line along the thin-bar profile (:func:`follow_shaft`);
* :class:`RefineConfig`: where the output hands go (body attachment, crown, finish, robust fit, bridges).

Pixel sizes are for a 480-px-high image and scale linearly with the image height; angles in degrees
unless the name says otherwise; weights and fractions are unitless.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from golf_tracking.core.config import setting

__all__ = ["ClubConfig", "ClubError", "EvidenceConfig", "FollowConfig", "GateConfig", "RefineConfig"]


class ClubError(ValueError):
    """Bad input to the club package: an invalid configuration, image or track."""


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ClubError(message)


def _positive(config: object, names: tuple[str, ...]) -> None:
    for name in names:
        _require(getattr(config, name) > 0, f"ClubConfig.{name} must be > 0, got {getattr(config, name)}")


def _non_negative(config: object, names: tuple[str, ...]) -> None:
    for name in names:
        _require(getattr(config, name) >= 0, f"ClubConfig.{name} must be >= 0, got {getattr(config, name)}")


@dataclass(frozen=True)
class EvidenceConfig:
    """Shaft hypotheses of one frame (:func:`~golf_tracking.core.club.candidates.detect_shaft_candidates`)."""

    roi_margin_px: float = 6.0  # dilation of the foreground mask for in-front-of-body evidence
    thin_kernel_px: float = 7.0  # top-hat width: bars thinner than this are shaft evidence
    blur_kernel_px: float = 13.0  # top-hat width against the plate (a blurred shaft is wider)
    evidence_gain: float = 3.0  # evidence image = this x (top-hat + black-hat), grey levels
    evidence_floor: int = 18  # evidence (after gain) below this is noise, grey levels
    illumination_stride: int = 8  # px between the samples of the plate's illumination gain
    illumination_floor: float = 16.0  # grey levels: darker plate samples count as this in the gain
    illumination_tol: float = 2e-3  # a plate gain within this of 1 is left uncorrected
    lsd_scale: float = 0.6  # LSD's internal image scale (speed vs. accuracy)
    min_height_px: int = 400  # smaller images are upsampled by an integer factor for detection
    min_segment_px: float = 10.0  # shortest LSD segment considered
    max_pair_angle_deg: float = 5.0  # two edges of one shaft are parallel within this
    max_pair_width_px: float = 9.0  # widest shaft (incl. mild blur) whose edges are paired
    min_pair_width_px: float = 0.3  # edges closer than this (unscaled px) are one edge, not a pair
    min_pair_overlap: float = 0.4  # overlap along the shaft / shorter edge length
    pair_score_gain: float = 2.0  # a pair's score: this x its overlap, px (two edges support it)
    single_min_px: float = 30.0  # an unpaired segment this long is a (weaker) hypothesis; 0 = off
    single_score_gain: float = 0.5  # ... scored this x its length, px
    merge_angle_deg: float = 3.0  # hypotheses on one line are parallel within this
    merge_gap_px: float = 30.0  # largest gap along the line between merged pieces
    merge_offset_px: float = 3.0  # ... and their ends within this of the line
    max_candidates: int = 12  # per frame, best-scored kept

    def __post_init__(self) -> None:
        _positive(
            self,
            (
                "roi_margin_px",
                "min_segment_px",
                "max_pair_angle_deg",
                "max_pair_width_px",
                "merge_angle_deg",
                "merge_offset_px",
            ),
        )
        _require(
            0.0 <= self.min_pair_overlap <= 1.0,
            f"min_pair_overlap must be in [0, 1], got {self.min_pair_overlap}",
        )
        _require(
            0.1 <= self.lsd_scale <= 1.0 and self.thin_kernel_px >= 3 and self.evidence_gain > 0,
            "lsd_scale in [0.1, 1], thin_kernel_px >= 3 and evidence_gain > 0 required",
        )
        _require(
            0 <= self.evidence_floor < 255, f"evidence_floor must be in [0, 255), got {self.evidence_floor}"
        )
        _require(
            self.max_candidates >= 1, "max_candidates >= 1, lookahead >= 0 and max_gap >= 1 are required"
        )
        _require(self.single_min_px >= 0, "single_min_px, grip_extension and init_bar_weight must be >= 0")


@dataclass(frozen=True)
class GateConfig:
    """The fixed-lag dynamic programme over the look-ahead (:mod:`golf_tracking.core.club.dp`) and the
    start of a track (:mod:`golf_tracking.core.club.start`)."""

    angle_sigma_deg: float = 4.0  # residual scale of the constant-velocity angle prediction
    angle_gate_deg: float = 25.0  # + step_share x |predicted angular step|
    position_sigma_px: float = 8.0  # residual scale of the hands prediction (+ step_share x |hands step|)
    position_gate_px: float = 40.0  # + |predicted hands step|
    step_share: float = 0.5  # share of the predicted step added to the angle gate and the hands sigma
    step_sigma_share: float = 0.25  # share of the predicted angular step added to the angle sigma
    gap_gate_growth: float = 0.25  # both gates grow by this fraction per frame since the last detection
    gap_sigma_growth: float = 0.5  # the angle sigma grows by this fraction per such frame
    gap_gate_cap: int = 4  # frames: the hands gate stops growing here (a long bridge reaches limbs)
    foreshortened: float = 0.5  # a shaft shorter than this x the reference length is foreshortened
    foreshortened_sigma_deg: float = 45.0  # ... its angle residual scale at least this (gate open)
    fresh_sigma_share: float = 0.25  # the sigmas of the first step after a re-acquisition: this x its gates
    hands_residual_weight: float = 0.5  # DP weight of the hands' distance to the prediction (vs. the line)
    miss_cost: float = 9.0  # DP cost of declaring a frame a miss (vs. squared normalised residuals)
    init_angle_deg: float = 4.0  # smooth-triple tolerance (second difference) for initialisation
    init_step_deg: float = 40.0  # largest turn between the first two frames of a smooth triple
    init_offset_px: float = 6.0  # ... midpoints within twice this of the other hypothesis' line
    init_bar_weight: float = 2.0  # init ranks smooth triples by score + this x bar length (px); 0 = off
    score_weight: float = 6.0  # DP reward of a fully supported shaft (vs. squared residuals)
    score_ref_min_px: float = 20.0  # the reward's reference length is at least this
    score_cap: float = 1.5  # the reward saturates at this x score_weight
    dp_beam: int = 4  # hypotheses per frame kept as predecessors in the DP
    birth_cost: float = 14.0  # DP cost of re-acquiring the club without the motion prediction
    birth_min_length: float = 0.5  # a re-acquired hypothesis is at least this x the reference length
    birth_gap: int = 2  # misses a re-acquisition counts as (its next gates are that wide)
    fresh_gate_deg: float = 60.0  # angle gate of the first step after a re-acquisition
    fresh_gate_px: float = 60.0  # hands gate of that step
    free_weight: float = 0.0  # DP cost of a hypothesis whose head end does not stick out of the body
    free_fraction: float = 0.3  # ... "sticks out": farther from the body than this x the reference length
    free_min_px: float = 10.0  # ... or this, whichever is larger
    inside_placed_cost: float = 2.0  # DP cost: hands placed far up a hypothesis wholly in the body; 0 = off
    inside_placed_lead: float = 0.5  # ... "far": over this x the shaft length from the hypothesis' near end
    resume_min_score_px: float = 12.0  # after 2+ misses, weaker hypotheses do not resume the track; 0 = off
    resume_after: int = 2  # frames since the last detection from which resume_min_score_px applies
    end_weight: float = 1.0  # DP weight of "the hands end is the one touching the body"
    end_scale_px: float = 10.0  # ... per this much of the head end being nearer the body than the hands
    end_cap: float = 4.0  # ... at most this many of them
    end_margin_px: float = 15.0  # body-distance difference that decides which end is the hands
    attach_px: float = 24.0  # the hands point lies within this of the body (not a line elsewhere)
    silhouette_top: float = 0.15  # hands on the silhouette's edge only this high in it; 0 = off
    placed_tol_px: float = 6.0  # a hypothesis' near end within this of the predicted hands is the hands
    full_length: float = 0.9  # a hypothesis this x the tracked length or longer is the whole shaft
    long_length: float = 1.5  # ... up to this x it, the tracked length is smoothed toward it
    piece_length: float = 0.6  # a shorter piece this x the tracked length or longer updates the length
    new_gain: float = 0.7  # weight of the newest step in the angular / hands velocity estimates
    old_gain: float = 0.3  # ... and of the previous estimate (new_gain + old_gain = 1)
    length_keep: float = 0.7  # weight of the tracked length against a whole shaft's ...
    length_gain: float = 0.3  # ... length (length_keep + length_gain = 1)
    piece_keep: float = 0.8  # weight of the tracked length against a long piece's ...
    piece_gain: float = 0.2  # ... length (piece_keep + piece_gain = 1)
    placed_decay: float = 0.5  # hands placed from the prediction keep this x the previous hands velocity
    ref_decay: float = 0.995  # per frame: the longest recent shaft (reference length) decays by this

    def __post_init__(self) -> None:
        _positive(
            self,
            (
                "angle_sigma_deg",
                "angle_gate_deg",
                "position_sigma_px",
                "position_gate_px",
                "miss_cost",
                "init_angle_deg",
                "init_offset_px",
                "fresh_gate_deg",
                "fresh_gate_px",
            ),
        )
        _require(self.init_bar_weight >= 0, "single_min_px, grip_extension and init_bar_weight must be >= 0")
        _require(0.0 <= self.silhouette_top <= 1.0, "silhouette_top and crown_fraction must be in [0, 1]")
        _require(
            self.inside_placed_cost >= 0 and self.inside_placed_lead >= 0 and self.resume_min_score_px >= 0,
            "inside_placed_cost, inside_placed_lead and resume_min_score_px must be >= 0",
        )
        _require(self.dp_beam >= 1, f"dp_beam must be >= 1, got {self.dp_beam}")


@dataclass(frozen=True)
class FollowConfig:
    """Following an estimate's line along the thin-bar profile
    (:func:`~golf_tracking.core.club.follow.follow_shaft`)."""

    extend_px: float = 120.0  # hypotheses are followed along their line this far beyond their ends; 0 = off
    extend_gap_px: float = 3.0  # gaps in the thin-bar profile bridged while following it
    extend_jump_px: float = 30.0  # longest occlusion (a hand, an arm) bridged toward the hands
    extend_min_run_px: float = 8.0  # ... when the bar beyond it runs at least this long
    extend_colour_tol: float = 40.0  # ... and has the colour of the shaft within this (grey levels)
    extend_colour_trim_px: float = 16.0  # the hands end goes back over an off-colour tail this long; 0 = off
    extend_fraction: float = 0.35  # the bar goes on while its contrast is above this x its detected median
    extend_min_contrast: float = 8.0  # grey levels: weaker hypotheses are not followed
    ridge_half_px: float = 4.0  # centre-to-side distance of the thin-bar profile
    ridge_half_min_px: float = 2.0  # ... at least this (unscaled px)
    extend_angle_deg: float = 4.5  # a hypothesis is re-aimed within +- this before it is followed
    aim_step_deg: float = 0.75  # ... in steps of this
    shift_px: float = 1.5  # ... and shifted across by -this, 0, +this (px at 480 lines, at least 1x)
    shift_tie: float = 0.01  # rad per px: ranking of equally long bars, re-aim against shift
    min_cover: float = 0.5  # the bar covers at least this fraction of the estimate
    floor_share: float = 0.5  # ... and goes on while above this x extend_min_contrast too

    def __post_init__(self) -> None:
        _require(
            0.0 < self.extend_fraction <= 1.0,
            f"extend_fraction must be in (0, 1], got {self.extend_fraction}",
        )
        _non_negative(
            self,
            (
                "extend_px",
                "extend_gap_px",
                "extend_jump_px",
                "extend_min_run_px",
                "extend_angle_deg",
                "extend_min_contrast",
                "extend_colour_tol",
                "ridge_half_px",
                "extend_colour_trim_px",
            ),
        )
        _positive(self, ("aim_step_deg",))


@dataclass(frozen=True)
class RefineConfig:
    """Where the output hands go (:mod:`golf_tracking.core.club.refine`,
    :mod:`golf_tracking.core.club.bridge`): along the shaft, onto the silhouette's crown at the top, up
    a hanging club at the finish, onto a robust fit over time; and the confidences of the estimates."""

    body_open_px: float = 9.0  # opening that removes the shaft (not the arms) from the mask
    crown_fraction: float = 0.10  # output hands this high in the silhouette go to its crown; 0 = off
    crown_radius_px: float = 25.0  # ... the highest body point within this of the estimated hands
    crown_drop_px: float = 4.0  # ... this far below it (the grip is inside the fists, below their top)
    colour_trim_top: float = 0.3  # no colour trim for hands this high in the silhouette (the top, the finish)
    colour_trim_max_deg: float = 15.0  # ... nor while the shaft turns faster than this per frame (blur)
    colour_trim_min_deg: float = 1.0  # ... only once the club moves: it turns this much per frame
    colour_trim_min_px: float = 2.0  # ... or its hands move this far per frame
    trim_px: float = 8.0  # the hands refinement moves measured hands at most this far toward the head
    placed_trim: float = 0.5  # ... placed hands at most this x the shaft length
    colour_stretch: float = 0.5  # a bar starting inside the estimate up to this x its length may be taken
    off_colour_share: float = 0.5  # a stretch is off the bar's colour when more than this of it differs
    reuse_px: float = 3.0  # a frame's refined hands are reused when its DP hands moved less than this
    smooth_past: int = 4  # past frames in the robust hands fit along the shaft (with the look-ahead); 0 = off
    smooth_tol_px: float = 8.0  # inlier distance of the robust hands fit
    smooth_min_inliers: int = 4  # frames that must agree before a hands point is moved to the fit
    hang_min_deg: float = 30.0  # the finish: the club hangs from the hands (shaft this far below level)
    hang_top_px: float = 10.0  # ... and the hands end is the silhouette's top within this; 0 = off
    hang_start: float = 0.3  # ... the output hands go up the line from this high in the silhouette
    hang_walk_px: float = 80.0  # ... to where it leaves the foreground within this; 0 = off
    hang_gap_px: float = 40.0  # ... across foreground gaps this long (the shaft over a pale sky)
    hang_reach: float = 0.9  # a hypothesis ending before this x the DP's shaft is a hanging club's
    output_window: int = 5  # frames of emitted hands a bridge without a detection ahead extrapolates
    output_min: int = 4  # ... of which at least this many
    detection_base: float = 0.5  # confidence of a detection with no support ...
    detection_gain: float = 0.5  # ... plus this x its support (score / (2 x length)), at most 1
    bridge_decay: float = 0.7  # per frame: the velocity extrapolated over a gap decays by this
    bridge_confidence: float = 0.5  # confidence of a frame interpolated between detections
    extrapolated_confidence: float = 0.45  # ... of the first extrapolated frame, minus the next per frame
    extrapolated_decay: float = 0.05  # confidence lost per extrapolated frame
    extrapolated_min: float = 0.1  # lowest confidence of an extrapolated frame

    def __post_init__(self) -> None:
        _positive(self, ("colour_trim_max_deg", "colour_trim_min_deg", "colour_trim_min_px"))
        _non_negative(self, ("trim_px",))
        _require(0.0 <= self.crown_fraction <= 1.0, "silhouette_top and crown_fraction must be in [0, 1]")
        _require(
            0.0 <= self.colour_trim_top <= 1.0,
            f"colour_trim_top must be in [0, 1], got {self.colour_trim_top}",
        )
        _require(
            self.crown_radius_px > 0 and self.crown_drop_px >= 0,
            "crown_radius_px > 0 and crown_drop_px >= 0 are required",
        )
        _require(
            0.0 < self.hang_min_deg <= 90.0 and 0.0 <= self.hang_start <= 1.0,
            "hang_min_deg in (0, 90] and hang_start in [0, 1] are required",
        )
        _require(
            self.hang_top_px >= 0 and self.hang_walk_px >= 0 and self.hang_gap_px >= 0,
            "hang_top_px, hang_walk_px and hang_gap_px must be >= 0",
        )
        _require(
            self.smooth_past >= 0 and self.smooth_tol_px > 0 and self.smooth_min_inliers >= 3,
            "smooth_past >= 0, smooth_tol_px > 0 and smooth_min_inliers >= 3 are required",
        )
        _require(
            1 <= self.output_min <= self.output_window,
            f"output_min must be in [1, output_window], got {self.output_min}",
        )


@dataclass(frozen=True)
class ClubConfig:
    """Parameters of the shaft detector and tracker: the node's settings and one sub-config per stage
    (see the module docstring)."""

    lookahead: int = setting(3, "Frames of look-ahead of the club smoother (its latency)", lo=0, hi=30)
    grip_extension: float = setting(
        0.04, "Hands point = visible shaft end + this x shaft length", lo=0.0, hi=0.5
    )  # kept on the foreground
    max_gap: int = setting(20, "Frames bridged without a detection before the track is lost", lo=1, hi=1000)
    evidence: EvidenceConfig = field(default_factory=EvidenceConfig)
    gates: GateConfig = field(default_factory=GateConfig)
    follow: FollowConfig = field(default_factory=FollowConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)

    def __post_init__(self) -> None:
        _require(self.grip_extension >= 0, "single_min_px, grip_extension and init_bar_weight must be >= 0")
        _require(
            self.lookahead >= 0 and self.max_gap >= 1,
            "max_candidates >= 1, lookahead >= 0 and max_gap >= 1 are required",
        )
