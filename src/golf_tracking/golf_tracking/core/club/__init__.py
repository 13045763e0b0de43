"""The club: the shaft tracked in the image (hands and head per frame) and the swing's key postures.

One module per job: ``config`` (:class:`ClubConfig` and its sub-configs, :class:`ClubError`),
``candidates`` (per-frame shaft hypotheses), ``follow`` (the thin bar along a line), ``silhouette``
(the foreground as the tracker sees it), ``dp`` (the fixed-lag dynamic programme), ``start`` (a
track's start), ``refine`` (where the output hands go), ``bridge`` (frames without a detection),
``hands`` (the output hands over time), ``smooth`` (the robust fit they use), ``tracker``
(:class:`ClubTracker`, composing them) and ``phases`` (:class:`PhaseDetector`: address, top, impact,
finish and the swing time ``mu``).
"""

from golf_tracking.core.club.candidates import Candidates, detect_shaft_candidates, shaft_evidence
from golf_tracking.core.club.config import (
    ClubConfig,
    ClubError,
    EvidenceConfig,
    FollowConfig,
    GateConfig,
    RefineConfig,
)
from golf_tracking.core.club.follow import follow_shaft
from golf_tracking.core.club.phases import (
    DEFAULT_KEY_TIMES,
    PHASES,
    PhaseConfig,
    PhaseDetection,
    PhaseDetector,
    mu_from_keys,
)
from golf_tracking.core.club.refine import crown_hands
from golf_tracking.core.club.silhouette import TrackFrame, body_distance
from golf_tracking.core.club.tracker import ClubEstimate, ClubTracker, track_frames

__all__ = [
    "DEFAULT_KEY_TIMES",
    "PHASES",
    "Candidates",
    "ClubConfig",
    "ClubError",
    "ClubEstimate",
    "ClubTracker",
    "EvidenceConfig",
    "FollowConfig",
    "GateConfig",
    "PhaseConfig",
    "PhaseDetection",
    "PhaseDetector",
    "RefineConfig",
    "TrackFrame",
    "body_distance",
    "crown_hands",
    "detect_shaft_candidates",
    "follow_shaft",
    "mu_from_keys",
    "shaft_evidence",
    "track_frames",
]
