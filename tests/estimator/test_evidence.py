import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from igrip_drake.estimator import evidence
from igrip_drake.estimator.evidence import NO_TARGET, EvidenceParams

PERIOD = 1 / 30
# Three upright objects 0.3 m ahead of the start, 25° apart, radius 4 cm.
OBJECTS = 0.3 * np.array([[np.sin(a), np.cos(a)] for a in np.radians([-25, 0, 25])])
RADIUS = 0.04


def Covariance(position_std=0.01, velocity_std=0.15):
    return np.diag(np.repeat([position_std**2, velocity_std**2, 1.0], 3)).ravel()


def Metrics(p, v):
    """(4, N) metrics of a hand at p (2D) moving at v (2D): no rays; the
    distance derivative to each axis; distances to the cylinders (the future
    distance is the distance a tenth of a second ahead)."""
    r = p - OBJECTS
    d = np.linalg.norm(r, axis=1)
    ddot = r @ v / d
    future = np.linalg.norm(p + 0.1 * v - OBJECTS, axis=1) - RADIUS
    return np.array([np.zeros(len(d)), ddot, d - RADIUS, future])


def Run(path, velocity, params=None, tracked=None, covariance=None, coasting=None):
    """Steps the kernel along a sampled path; returns (targets, posteriors)."""
    params = params or EvidenceParams()
    covariance = Covariance() if covariance is None else covariance
    state = evidence.EvidenceState.Initial(len(OBJECTS))
    targets, posteriors = [], []
    for k, (p, v) in enumerate(zip(path, velocity, strict=True)):
        x = np.concatenate([p, [0.05], v, [0.0], np.zeros(3)])
        ok = True if tracked is None else bool(tracked[k])
        coasts = coasting is not None and bool(coasting[k])
        state, posterior = evidence.EvidenceStep(
            params, PERIOD, state, Metrics(p, v), x, covariance, ok, None, coasts
        )
        targets.append(state.target)
        posteriors.append(posterior)
    return np.array(targets), np.array(posteriors)


def Reach(goal, duration, hold=0.0, start=(0.0, 0.0)):
    """A minimum-jerk reach from `start` to `goal` (2D), then a hold."""
    t = np.arange(0.0, duration + hold, PERIOD)
    s = np.clip(t / duration, 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    delta = np.asarray(goal) - start
    return start + shape[:, None] * delta, rate[:, None] * delta, t


def CommitTime(targets, t, expected):
    committed = np.flatnonzero(targets >= 0)
    assert len(committed), "never committed"
    assert targets[committed[0]] == expected
    return t[committed[0]]


def test_posterior_is_normalised_and_starts_at_the_prior():
    params = EvidenceParams(no_target_prior=0.4)
    p = evidence.Posterior(params, np.zeros(3))
    assert_allclose(p, [0.2, 0.2, 0.2, 0.4])
    p = evidence.Posterior(params, np.array([800.0, 0.0, 0.0]))
    assert_allclose(p.sum(), 1.0)
    assert p[0] > 0.999


def test_reach_commits_to_its_object_early_and_holds_it_to_contact():
    goal = OBJECTS[2] * (1 - RADIUS / 0.3)
    path, velocity, t = Reach(goal, duration=0.9, hold=0.5)
    targets, posteriors = Run(path, velocity)
    assert CommitTime(targets, t, 2) < 0.6 * 0.9
    assert np.all(targets[np.flatnonzero(targets >= 0)[0] :] == 2)
    assert_allclose(posteriors.sum(axis=1), 1.0)


@pytest.mark.parametrize("duration", [0.6, 1.8])
def test_evidence_counts_distance_travelled_not_speed(duration):
    """A slow reach (peak 0.3 m/s over 0.27 m) commits after about as much
    of its path as a fast one (1.1 m/s): evidence per metre, not per m/s."""
    goal = OBJECTS[0] * (1 - RADIUS / 0.3)
    path, velocity, t = Reach(goal, duration)
    targets, _ = Run(path, velocity)
    committed_at = np.linalg.norm(path[np.searchsorted(t, CommitTime(targets, t, 0))])
    assert 0.04 < committed_at < 0.16


def test_a_hand_at_rest_never_activates():
    """A still hand whose velocity estimate is noise (white, 0.15 m/s per
    axis, what the filter's covariance says) and whose position jitters by
    its σ, for a minute: no commitment."""
    rng = np.random.default_rng(0)
    steps = int(60 / PERIOD)
    velocity = rng.normal(0.0, 0.15, (steps, 2))
    path = np.array([0.0, 0.05]) + rng.normal(0.0, 0.005, (steps, 2))
    targets, posteriors = Run(path, velocity)
    assert np.all(targets == NO_TARGET)
    assert posteriors[:, -1].min() > 0.3


def test_strokes_to_and_fro_near_objects_do_not_activate():
    """In-place work 15 cm from the objects: 4 cm strokes at up to 0.3 m/s,
    toward an object and back, heading changing each stroke."""
    rng = np.random.default_rng(1)
    centre = np.array([0.0, 0.12])
    p, path, velocity = centre.copy(), [], []
    for _ in range(60):
        angle = rng.uniform(0, 2 * np.pi)
        goal = centre + 0.02 * np.array([np.cos(angle), np.sin(angle)])
        stroke, v, _ = Reach(goal, duration=0.3, start=p)
        path.append(stroke)
        velocity.append(v)
        p = goal
    targets, _ = Run(np.vstack(path), np.vstack(velocity))
    assert np.all(targets == NO_TARGET)


def test_release_when_the_hand_leaves_or_is_lost_and_hold_at_the_object():
    goal = OBJECTS[1] * (1 - RADIUS / 0.3)
    path, velocity, t = Reach(goal, duration=0.9, hold=3.0)
    targets, _ = Run(path, velocity)
    assert targets[-1] == 1  # stopped at its object: held
    back, back_v, _ = Reach(np.zeros(2), duration=0.9, start=goal)
    targets, _ = Run(np.vstack([path, back]), np.vstack([velocity, back_v]))
    leaving = len(path)
    assert targets[leaving - 1] == 1
    assert np.all(targets[leaving + int(0.4 / PERIOD) :] == NO_TARGET)
    tracked = np.ones(len(path), dtype=bool)
    tracked[int(1.5 / PERIOD)] = False
    targets, _ = Run(path, velocity, tracked=tracked)
    assert targets[int(1.5 / PERIOD) - 1] == 1
    assert targets[int(1.5 / PERIOD)] == NO_TARGET


def test_a_coasting_estimate_does_not_release_the_target():
    # The estimate flies away from the object it reached (a filter coasting
    # through an occlusion at the grasp): no measurement says the hand left.
    goal = OBJECTS[1] * (1 - RADIUS / 0.3)
    path, velocity, _ = Reach(goal, duration=0.9, hold=0.2)
    away, away_v, _ = Reach(np.zeros(2), duration=0.6, start=goal)
    path, velocity = np.vstack([path, away]), np.vstack([velocity, away_v])
    leaving = len(path) - len(away)
    coasting = np.zeros(len(path), dtype=bool)
    coasting[leaving:] = True
    plain, _ = Run(path, velocity)
    held, _ = Run(path, velocity, coasting=coasting)
    assert plain[leaving - 1] == held[leaving - 1] == 1
    assert plain[-1] == NO_TARGET
    assert np.all(held[leaving:] == 1)
    # Once measurements say the hand has left, the release comes as before.
    coasting[leaving + int(0.3 / PERIOD) :] = False
    resumed, _ = Run(path, velocity, coasting=coasting)
    assert np.all(resumed[leaving : leaving + int(0.3 / PERIOD)] == 1)
    assert resumed[-1] == NO_TARGET
    # A lost hand drops it at once, coasting or not.
    tracked = np.ones(len(path), dtype=bool)
    tracked[leaving + 3 :] = False
    lost, _ = Run(path, velocity, tracked=tracked, coasting=coasting)
    assert np.all(lost[leaving + 3 :] == NO_TARGET)


def test_a_hand_that_stops_away_from_the_objects_drops_the_decision():
    short = OBJECTS[1] * 0.45  # stops 0.16 m short of the object
    path, velocity, t = Reach(short, duration=0.6, hold=8.0)
    params = EvidenceParams()
    targets, _ = Run(path, velocity, params)
    assert CommitTime(targets, t, 1) < 0.6
    assert np.all(targets[t > 0.6 + 4 * params.leak_time_constant] == NO_TARGET)


def test_uncertain_motion_gives_no_evidence():
    """The same displacement counts less when the position is less certain
    (after a dropout): evidence scales with the heading's signal-to-noise."""
    params = EvidenceParams()
    progress = np.array([0.03, 0.0, -0.03])
    sure = evidence.EvidenceIncrements(params, PERIOD, [0, 0.03], progress, 0.003)
    unsure = evidence.EvidenceIncrements(params, PERIOD, [0, 0.03], progress, 0.015)
    assert sure[0] > unsure[0] >= 0
    assert np.all(
        evidence.EvidenceIncrements(params, PERIOD, [0, 0.03], progress, 0.03) == 0
    )


def test_goal_half_angles():
    """An object spans asin(w / (d + w)) either side of its axis: wide and
    near is wide, far or narrow is narrow, within it the whole half turn."""
    widths = np.array([0.07, 0.07, 0.03, 0.0, 0.05])
    distances = np.array([0.2, 1.0, 0.3, 0.2, -0.01])
    alpha = np.degrees(evidence.GoalHalfAngles(widths, distances))
    assert_allclose(
        alpha[:3], np.degrees(np.arcsin([0.07 / 0.27, 0.07 / 1.07, 0.03 / 0.33]))
    )
    assert alpha[3] == 0 and alpha[4] == 90
    assert np.all(evidence.GoalHalfAngles([0.05, 0.0], [np.inf, 0.0]) == 0)


def test_a_heading_into_a_wide_near_object_is_on_its_goal():
    """A heading 28° off a near, wide object's axis, 10° beyond its span, is
    evidence for it; aimed at its axis alone it is not (beyond θ₀); with no
    width the span changes nothing."""
    params = EvidenceParams()
    off = np.radians(28)
    displacement = 0.03 * np.array([np.sin(off), np.cos(off)])
    progress = np.array([0.03 * np.cos(off)])
    axis = evidence.EvidenceIncrements(params, PERIOD, displacement, progress, 0.002)
    half_angles = evidence.GoalHalfAngles([0.07], [0.15])  # about 18.5°
    span = evidence.EvidenceIncrements(
        params, PERIOD, displacement, progress, 0.002, None, half_angles
    )
    assert axis[0] < 0 < span[0]
    none = evidence.EvidenceIncrements(
        params, PERIOD, displacement, progress, 0.002, None, np.zeros(1)
    )
    assert_allclose(none, axis)


def test_commitment_needs_the_dwell():
    params = EvidenceParams(dwell=0.2)
    state = evidence.EvidenceState.Initial(2)
    posterior = np.array([0.9, 0.05, 0.05])
    for tick in range(1, 7):
        target, candidate, dwell = evidence.NextCommitment(
            params, 0.05, state, posterior
        )
        state = dataclasses.replace(
            state, target=target, candidate=candidate, dwell=dwell
        )
        assert (target == 0) == (tick >= 4)


def test_a_target_the_hand_still_moves_toward_is_not_released():
    """Below the release probability a target is kept while `held` marks it
    (the hand at it or still approaching it), dropped otherwise, and
    replaced by an object that passes the commit test in either case."""
    params = EvidenceParams()
    state = dataclasses.replace(evidence.EvidenceState.Initial(3), target=1)
    weak = np.array([0.2, 0.3, 0.1, 0.4])  # target 1 below release (0.4)
    held = np.array([False, True, False])
    kept = evidence.NextCommitment(params, PERIOD, state, weak, held)
    dropped = evidence.NextCommitment(params, PERIOD, state, weak, ~held)
    assert kept[0] == 1 and dropped[0] == NO_TARGET
    other = np.array([0.7, 0.1, 0.1, 0.1])  # object 0 passes the commit test
    assert evidence.NextCommitment(params, PERIOD, state, other, held)[0] == 0


def test_step_keeps_a_target_the_hand_still_approaches():
    """EvidenceStep holds a committed target whose posterior fell below the
    release probability while the hand's recent progress toward it is beyond
    the noise, 15 cm outside its arrival zone; without that progress it is
    released."""
    p = np.array([0.0, 0.02])
    v = 0.05 * OBJECTS[1] / np.linalg.norm(OBJECTS[1])  # slowly toward 1
    x = np.concatenate([p, [0.05], v, [0.0], np.zeros(3)])
    weak = dataclasses.replace(evidence.EvidenceState.Initial(3), target=1)
    approaching = dataclasses.replace(weak, approach=np.array([0.0, 0.1, 0.0]))
    params = EvidenceParams()
    for state, expected in ((approaching, 1), (weak, NO_TARGET)):
        after, posterior = evidence.EvidenceStep(
            params, PERIOD, state, Metrics(p, v), x, Covariance(), True
        )
        assert posterior[1] < params.release_probability
        assert after.target == expected


@pytest.mark.parametrize(
    "field, value",
    [
        ("window", 0.0),
        ("no_target_prior", 1.0),
        ("release_probability", 0.9),
        ("idle_heading_deg", 200.0),
    ],
)
def test_check_names_the_bad_field(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(EvidenceParams(), **{field: value}).Check()


def test_arrival_needs_a_movement_toward_the_object():
    """Arrival adds evidence only after an approach beyond the noise: a hand
    held 3 cm from object 1's mesh, its position noise and velocity those
    of correlated noise (σ 1 cm, 0.1 s), for 20 s: no commitment; the same
    hand moving 10 cm toward it from there commits."""
    rng = np.random.default_rng(2)
    a = np.exp(-PERIOD / 0.1)
    steps = int(20 / PERIOD)
    noise = np.zeros((steps, 2))
    for k in range(1, steps):
        noise[k] = a * noise[k - 1] + np.sqrt(1 - a * a) * rng.normal(0, 0.01, 2)
    beside = OBJECTS[1] * (1 - (RADIUS + 0.03) / 0.3)
    covariance = Covariance(position_std=0.009)
    targets, _ = Run(
        beside + noise, np.gradient(noise, PERIOD, axis=0), covariance=covariance
    )
    assert np.all(targets == NO_TARGET)
    start = OBJECTS[1] * (1 - (RADIUS + 0.13) / 0.3)
    path, velocity, t = Reach(beside, duration=0.9, hold=0.5, start=start)
    targets, _ = Run(path, velocity, covariance=covariance)
    assert CommitTime(targets, t, 1) < 0.9


def test_approached_is_a_test_against_the_displacement_noise():
    progress = np.array([0.02, 0.05, -0.05])
    assert_allclose(evidence.Approached(progress, 0.01, 3.0), [False, True, False])
    assert_allclose(evidence.Approached(progress, 0.001, 3.0), [True, True, False])
