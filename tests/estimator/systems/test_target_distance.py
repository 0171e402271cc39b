import numpy as np
from numpy.testing import assert_allclose

from igrip_drake.estimator.systems.target_distance import TargetDistance

N = 3


def Metrics(distances):
    """(4, N) metrics whose distance row is `distances`, the others distinct."""
    metrics = np.array(
        [[0.1, 0.2, 0.3], [-0.5, -0.4, 0.3], distances, [9.0, 8.0, 7.0]], float
    )
    return metrics.ravel()


def Outputs(target, distances):
    system = TargetDistance(N)
    context = system.CreateDefaultContext()
    system.get_target_object_index_input_port().FixValue(context, [target])
    system.get_last_intent_metrics_input_port().FixValue(context, Metrics(distances))
    return (
        system.get_target_distance_output_port().Eval(context)[0],
        system.get_object_distances_output_port().Eval(context),
    )


def test_target_distance_is_the_targets_distance_row():
    distance, distances = Outputs(1, [0.30, 0.04, 0.20])
    assert distance == 0.04
    assert_allclose(distances, [0.30, 0.04, 0.20])


def test_no_target_is_infinitely_far():
    distance, distances = Outputs(-1, [0.30, 0.04, 0.20])
    assert distance == np.inf
    assert_allclose(distances, [0.30, 0.04, 0.20])


def test_untracked_hand_has_infinite_distances():
    distance, distances = Outputs(0, [np.inf] * N)
    assert distance == np.inf and np.all(np.isinf(distances))


def test_ports_and_feedthrough():
    system = TargetDistance(N)
    assert system.GetInputPort("target_object_index").size() == 1
    assert system.GetInputPort("last_intent_metrics").size() == 4 * N
    assert system.GetOutputPort("target_distance").size() == 1
    assert system.GetOutputPort("object_distances").size() == N
    # The per-object distances do not depend on the target.
    target = system.get_target_object_index_input_port().get_index()
    distances = system.get_object_distances_output_port().get_index()
    assert not system.HasDirectFeedthrough(target, distances)
