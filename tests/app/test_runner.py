"""ReusedDiagrams: one built diagram replayed on new inputs gives the same
logs as a fresh diagram per input."""

import dataclasses

import numpy as np

from igrip_drake.app.runner import ReusedDiagrams, RunScenario
from igrip_drake.app.scenario import LoadScenario, LoadScenarioInputs, Simulated
from igrip_drake.simulation.simulator import TrialSpec
from tests.scenes import Reach, Scene

SCENARIO = Scene(Reach())


def Inputs(scenario, seed):
    scenario = dataclasses.replace(
        scenario, source=dataclasses.replace(scenario.source, seed=seed)
    )
    return scenario, LoadScenarioInputs(scenario)


def test_a_reused_diagram_gives_the_fresh_figures():
    base = LoadScenario(data=SCENARIO)
    assert isinstance(base.source, Simulated)
    reused = ReusedDiagrams()
    runs = [Inputs(base, seed) for seed in (3, 4, 3)]
    # A recording of other trials: another length, other object poses.
    other = dataclasses.replace(
        base.source,
        seed=5,
        trials=[TrialSpec(hand="right", target="005_tomato_soup_can", grip="palmar")],
    )
    runs.append((dataclasses.replace(base, source=other), None))
    runs[-1] = (runs[-1][0], LoadScenarioInputs(runs[-1][0]))
    for scenario, inputs in runs:
        fresh = RunScenario(scenario, inputs=inputs)
        again = reused.Run(scenario, inputs)
        assert again.simulated_time == fresh.simulated_time
        for hand, log in fresh.hands.items():
            np.testing.assert_array_equal(again.hands[hand].times, log.times)
            for name, values in log.outputs.items():
                np.testing.assert_array_equal(
                    again.hands[hand].outputs[name], values, err_msg=name
                )
    assert len(reused._entries) == 1  # one diagram for the four runs
