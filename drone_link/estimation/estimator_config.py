"""The onboard estimator's configuration: which velocity pipeline flies
(:class:`EstimatorKind`) and its parameters (:class:`EstimatorConfig`, the lab's filters by
default); the estimator itself is :mod:`drone_link.estimation.onboard`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

from drone_link.estimation.complementary import ComplementaryParams
from drone_link.estimation.dvo.odometry import DvoParams
from drone_link.estimation.gyro_lowpass import GyroLowPassParams
from drone_link.estimation.one_euro import OneEuroParams
from drone_link.estimation.velocity_fusion import FusionParams
from drone_link.estimation.vo_velocity import VoVelocityParams
from drone_link.frames import GRAVITY


class EstimatorKind(StrEnum):
    """Which velocity pipeline flies: the paper's (eq. 1–5 with the lab's 1€ settings, §3.2),
    the paper's with a lighter 1€ and the tracker's lead over the estimate's age
    (:meth:`EstimatorConfig.paper_lead`, docs/estimation.md) or the IMU-aided fusion
    (:mod:`drone_link.estimation.velocity_fusion`, the default)."""

    PAPER = "paper"
    PAPER_LEAD = "paper-lead"
    FUSED = "fused"


@dataclass(frozen=True)
class EstimatorConfig:
    """Parameters of the onboard estimator (defaults: the lab's filters, docs/references.md
    [R-ONE-EURO-LAB], [R-COMPLEMENTARY-LAB], [R-GYRO-LOWPASS-LAB]).

    ``depth_scale_m``: metres per depth unit of ``DepthImage.depth_mm`` (1 mm);
    ``coast_decay_s`` [s]: decay of the velocity after an odometry failure;
    ``max_coast_s`` [s]: longest coast before the estimate is declared failed;
    ``ok_age_s`` [s]: age of the last good odometry frame still counted as ``OK``;
    ``fusion``: IMU-aided velocity (None: the paper's 1€-filtered visual velocity only);
    ``dvo``: the odometry's parameters (None: :meth:`DvoParams.for_width` of the camera, i.e.
    tracking down to 320 × 240 or the camera's own resolution if smaller);
    ``accel_full_scale_mps2`` [m/s²]: accelerometer range (LIS344ALH ±2 g, paper §2); a sample
    within 1 % of it on any axis counts as clipped (module docstring);
    ``level_calibration_s`` [s]: time constant of the accelerometer average that sets the level
    calibration while at rest (module docstring); 0 turns it off;
    ``gyro_calibration_s`` [s]: the same for the gyro's offset (module docstring); 0 turns it
    off;
    ``tracker_lead``: the velocity tracker adds its own increments over the estimate's age
    (:meth:`OnboardEstimator.velocity_age_s`, :mod:`drone_link.control.velocity_tracker`);
    ``imu_link_delay_s``, ``imu_link_period_s`` [s]: the IMU samples' way from the low-level
    board to the computer that runs the estimator, a sample every period taken that long ago
    (:func:`imu_update`; both 0: each sample as it comes, as from a real link, whose delay is
    already in it; the simulator sets them from ``LatencyParams.imu_s``, ``imu_period_s``).
    """

    complementary: ComplementaryParams = field(default_factory=ComplementaryParams)
    gyro_lowpass: GyroLowPassParams = field(default_factory=GyroLowPassParams)
    dvo: DvoParams | None = None
    vo_velocity: VoVelocityParams = field(
        default_factory=lambda: VoVelocityParams(
            position_filter=FUSION_ONE_EURO, orientation_filter=FUSION_ONE_EURO
        )
    )
    fusion: FusionParams | None = field(default_factory=FusionParams)
    depth_scale_m: float = 0.001
    coast_decay_s: float = 0.3
    max_coast_s: float = 1.0
    ok_age_s: float = 0.07
    accel_full_scale_mps2: float = 2.0 * GRAVITY
    level_calibration_s: float = 1.0
    gyro_calibration_s: float = 1.0
    tracker_lead: bool = False
    imu_link_delay_s: float = 0.0
    imu_link_period_s: float = 0.0

    @classmethod
    def paper(cls) -> EstimatorConfig:
        """The paper's pipeline: lab 1€ settings on the odometry poses (eq. 2), no fusion."""
        return cls(vo_velocity=VoVelocityParams(), fusion=None)

    @classmethod
    def paper_lead(cls) -> EstimatorConfig:
        """The paper's pipeline flyable with the modelled delays (docs/estimation.md): the lab's
        1€ with f_min :data:`LEAD_ONE_EURO_MIN_CUTOFF_HZ` instead of 0.5 Hz on positions and
        orientations, and the tracker's lead over the estimate's age; no fusion."""
        lab = VoVelocityParams()
        light = [
            None if f is None else replace(f, min_cutoff_hz=LEAD_ONE_EURO_MIN_CUTOFF_HZ)
            for f in (lab.position_filter, lab.orientation_filter)
        ]
        vo = replace(lab, position_filter=light[0], orientation_filter=light[1])
        return cls(vo_velocity=vo, fusion=None, tracker_lead=True)

    @classmethod
    def of_kind(cls, kind: EstimatorKind) -> EstimatorConfig:
        """The configuration of a pipeline: :meth:`paper`, :meth:`paper_lead` or the defaults
        (fused)."""
        if kind is EstimatorKind.PAPER:
            return cls.paper()
        if kind is EstimatorKind.PAPER_LEAD:
            return cls.paper_lead()
        return cls()

    @property
    def kind(self) -> EstimatorKind:
        """``FUSED`` with the IMU-aided fusion, else ``PAPER_LEAD`` with the tracker's lead,
        else ``PAPER``."""
        if self.fusion is not None:
            return EstimatorKind.FUSED
        return EstimatorKind.PAPER_LEAD if self.tracker_lead else EstimatorKind.PAPER

    def measurement_delay_s(self, frame_period_s: float) -> float:
        """Age [s] of a visual velocity at its frame's time: half a frame interval (it is a
        difference of two poses) plus the time constant of the position 1€ filter at rest."""
        f = self.vo_velocity.position_filter
        lag = 0.0 if f is None else 1.0 / (2.0 * math.pi * f.min_cutoff_hz)
        return 0.5 * frame_period_s + lag


LEAD_ONE_EURO_MIN_CUTOFF_HZ = 2.0
"""1€ f_min [Hz] of :meth:`EstimatorConfig.paper_lead` (τ ≈ 80 ms at rest): the lowest that keeps
the loop's phase margin with the lead (docs/estimation.md)."""

FUSION_ONE_EURO: OneEuroParams = OneEuroParams(
    freq_hz=30.0, min_cutoff_hz=4.0, beta=1.0, d_cutoff_hz=1.0
)
"""1€ setting on the odometry poses when they feed the fusion: light (τ ≈ 40 ms at rest)."""
