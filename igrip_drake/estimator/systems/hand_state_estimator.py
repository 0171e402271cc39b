"""Kalman filter of one hand's position, velocity and acceleration."""

import dataclasses

import numpy as np
from filterpy.kalman import predict, update
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from igrip_drake.estimator import motion_model
from igrip_drake.estimator.motion_model import STATE_SIZE

MEASUREMENT_BUFFER = 4
"""Frames per `hand_measurements` input (newest last), so that a tick that
sees two new camera frames processes both."""

MEASUREMENT_SIZE = 5
"""Per frame: p_WH (3, m), capture timestamp (s), valid (1 = hand seen)."""


@dataclasses.dataclass
class HandStateEstimatorParams:
    """Parameters of HandStateEstimator.

    Attributes:
      measurement_noise: σ of a hand-point measurement (m), isotropic.
      jerk_psd: spectral density of the white-noise jerk (m²/s⁵).
      initial_velocity_std: σ of the velocity when tracking starts (m/s).
      initial_acceleration_std: σ of the acceleration when tracking starts.
      gate_chi2: Mahalanobis gate (χ², 3 dof) above which a measurement is
        rejected as an outlier.
      max_consecutive_rejections: after this many rejected measurements in a
        row the filter re-initialises on the measurement (the hand really
        moved, the filter did not follow).
      reset_after: tracking is lost after this long without a measurement (s).
    """

    measurement_noise: float = 0.012
    jerk_psd: float = 30.0
    initial_velocity_std: float = 0.3
    initial_acceleration_std: float = 2.0
    gate_chi2: float = 16.27
    max_consecutive_rejections: int = 4
    reset_after: float = 0.5


# Layout of the discrete state.
_X = slice(0, STATE_SIZE)
_P = slice(STATE_SIZE, STATE_SIZE + STATE_SIZE * STATE_SIZE)
_T_FILTER = _P.stop  # time of the estimate (s)
_T_SEEN = _T_FILTER + 1  # newest processed frame's timestamp (s)
_T_MEASURED = _T_FILTER + 2  # newest accepted measurement's timestamp (s)
_TRACKED = _T_FILTER + 3  # 1 when tracking
_REJECTIONS = _T_FILTER + 4  # consecutive rejected measurements
_STATE_SIZE = _T_FILTER + 5


class HandStateEstimator(LeafSystem):
    """Estimates a hand's position, velocity and acceleration in W.

    .. pydrake_system::

        name: HandStateEstimator
        input_ports:
        - hand_measurements
        output_ports:
        - estimated_hand_state
        - hand_state_covariance
        - hand_tracking

    A constant-acceleration Kalman filter (filterpy's ``predict`` and
    ``update`` on state held in the Context). Each tick processes, in order,
    the buffered camera frames newer than the last one it saw, with the real
    time between their timestamps: a frame in which the hand was not seen
    (dropout) advances the prediction only; a measurement outside the
    Mahalanobis gate is rejected (outlier), unless several in a row are, when
    the filter restarts there. Tracking is lost after ``reset_after`` seconds
    without a measurement and restarts at the next one.

    Ports:
      hand_measurements: MEASUREMENT_BUFFER frames × [p_WH (3, m),
        timestamp (s), valid], newest last; rows of older frames may repeat.
      estimated_hand_state: [p_WH (m), v_WH (m/s), a_WH (m/s²)] in W, at the
        time of the newest processed frame.
      hand_state_covariance: the 9×9 covariance, row-major (81).
      hand_tracking: [tracked (0/1), estimate time (s)].

    Args:
      params: HandStateEstimatorParams.
      update_period: the tick (s): the camera period, or shorter.
    """

    def __init__(self, params: HandStateEstimatorParams, update_period: float):
        super().__init__()
        self._params = params
        self._measurements = self.DeclareVectorInputPort(
            "hand_measurements", MEASUREMENT_BUFFER * MEASUREMENT_SIZE
        )
        initial = np.zeros(_STATE_SIZE)
        initial[_P] = np.eye(STATE_SIZE).ravel()
        initial[_T_FILTER] = initial[_T_SEEN] = initial[_T_MEASURED] = -np.inf
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=update_period, offset_sec=0.0, update=self.DoUpdate
        )
        state_ticket = {self.discrete_state_ticket(self._state)}
        self._estimate = self.DeclareVectorOutputPort(
            "estimated_hand_state",
            STATE_SIZE,
            self.CalcEstimatedHandState,
            prerequisites_of_calc=state_ticket,
        )
        self._covariance = self.DeclareVectorOutputPort(
            "hand_state_covariance",
            STATE_SIZE * STATE_SIZE,
            self.CalcHandStateCovariance,
            prerequisites_of_calc=state_ticket,
        )
        self._tracking = self.DeclareVectorOutputPort(
            "hand_tracking",
            2,
            self.CalcHandTracking,
            prerequisites_of_calc=state_ticket,
        )

    def get_hand_measurements_input_port(self):
        return self._measurements

    def get_estimated_hand_state_output_port(self):
        return self._estimate

    def get_hand_state_covariance_output_port(self):
        return self._covariance

    def get_hand_tracking_output_port(self):
        return self._tracking

    def DoUpdate(self, context: Context, discrete_state: DiscreteValues) -> None:
        s = context.get_discrete_state(self._state).get_value().copy()
        frames = self._measurements.Eval(context).reshape(
            MEASUREMENT_BUFFER, MEASUREMENT_SIZE
        )
        params = self._params
        x, P = s[_X].copy(), s[_P].reshape(STATE_SIZE, STATE_SIZE).copy()
        for p_WH, stamp, valid in zip(
            frames[:, :3], frames[:, 3], frames[:, 4], strict=True
        ):
            if not stamp > s[_T_SEEN]:
                continue
            s[_T_SEEN] = stamp
            seen = valid > 0.5 and np.all(np.isfinite(p_WH))
            if s[_TRACKED] and stamp - s[_T_MEASURED] > params.reset_after:
                s[_TRACKED] = 0.0
            if not s[_TRACKED]:
                if seen:
                    x, P = self._Initial(p_WH)
                    s[_T_FILTER] = s[_T_MEASURED] = stamp
                    s[_TRACKED], s[_REJECTIONS] = 1.0, 0.0
                continue
            dt = stamp - s[_T_FILTER]
            x, P = predict(
                x,
                P,
                F=motion_model.TransitionMatrix(dt),
                Q=motion_model.ProcessNoise(dt, params.jerk_psd),
            )
            s[_T_FILTER] = stamp
            if not seen:
                continue
            H = motion_model.H_POSITION
            R = np.eye(3) * params.measurement_noise**2
            innovation = p_WH - H @ x
            S = H @ P @ H.T + R
            if innovation @ np.linalg.solve(S, innovation) > params.gate_chi2:
                s[_REJECTIONS] += 1
                if s[_REJECTIONS] >= params.max_consecutive_rejections:
                    x, P = self._Initial(p_WH)
                    s[_T_MEASURED], s[_REJECTIONS] = stamp, 0.0
                continue
            x, P = update(x, P, p_WH, R, H)
            s[_T_MEASURED], s[_REJECTIONS] = stamp, 0.0
        s[_X], s[_P] = x, P.ravel()
        discrete_state.set_value(self._state, s)

    def _Initial(self, p_WH: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        params = self._params
        x = np.zeros(STATE_SIZE)
        x[:3] = p_WH
        variances = np.repeat(
            [
                params.measurement_noise**2,
                params.initial_velocity_std**2,
                params.initial_acceleration_std**2,
            ],
            3,
        )
        return x, np.diag(variances)

    def CalcEstimatedHandState(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[_X])

    def CalcHandStateCovariance(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[_P])

    def CalcHandTracking(self, context: Context, output: BasicVector) -> None:
        s = context.get_discrete_state(self._state).get_value()
        stamp = s[_T_FILTER] if s[_TRACKED] else 0.0
        output.SetFromVector([s[_TRACKED], stamp])
