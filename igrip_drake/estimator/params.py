"""The estimator's parameters: one block per system, defaults in code."""

import dataclasses

from igrip_drake.estimator.systems.grip_selector import GripSelectorParams
from igrip_drake.estimator.systems.hand_state_estimator import HandStateEstimatorParams
from igrip_drake.estimator.systems.intent_metrics import IntentMetricsParams
from igrip_drake.estimator.systems.object_pose_source import ObjectPoseSourceParams
from igrip_drake.estimator.systems.target_selector import TargetSelectorParams
from igrip_drake.estimator.systems.trajectory_predictor import (
    TrajectoryPredictorParams,
)


@dataclasses.dataclass
class EstimatorParams:
    """Parameters of the whole estimator, one block per system.

    Attributes:
      update_period: the estimator's tick (s), the camera's frame period.
    """

    update_period: float = 1.0 / 30.0
    hand_state_estimator: HandStateEstimatorParams = dataclasses.field(
        default_factory=HandStateEstimatorParams
    )
    trajectory_predictor: TrajectoryPredictorParams = dataclasses.field(
        default_factory=TrajectoryPredictorParams
    )
    intent_metrics: IntentMetricsParams = dataclasses.field(
        default_factory=IntentMetricsParams
    )
    target_selector: TargetSelectorParams = dataclasses.field(
        default_factory=TargetSelectorParams
    )
    grip_selector: GripSelectorParams = dataclasses.field(
        default_factory=GripSelectorParams
    )
    object_pose_source: ObjectPoseSourceParams = dataclasses.field(
        default_factory=ObjectPoseSourceParams
    )
