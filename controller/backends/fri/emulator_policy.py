"""The FRI emulator's session-state and connection-quality policy: its own choice (KUKA does not publish the
robot's thresholds; PROTOCOL.md "The robot side"), documented in docs/robot.md "The FRI emulator".

Quality: the fraction of the last QUALITY_WINDOW monitoring messages whose answer came back on time (before
the next message was due, with the joint position the protocol asks for and, in COMMANDING states, the joint
torque): >= 0.98 EXCELLENT, >= 0.90 GOOD, >= 0.70 FAIR, else POOR; POOR until MIN_JUDGED messages were judged.

States: MONITORING_WAIT -> MONITORING_READY at GOOD or better; READY -> COMMANDING_WAIT after READY_CYCLES
messages in READY (the robot application starting its motion; never with monitor_only); COMMANDING_WAIT ->
COMMANDING_ACTIVE after WAIT_CYCLES on-time commanding answers. Below GOOD in a COMMANDING state, or on a
safety stop, commanding ends for good (the application's motion has ended): MONITORING_READY, or
MONITORING_WAIT at POOR; READY falls back to WAIT at POOR. idle() (the robot-side stop) ends the FRI session:
IDLE from then on.
"""

from __future__ import annotations

from collections import deque

from controller.backends.fri.protocol import COMMANDING_STATES, ConnectionQuality, SessionState

MIN_PERIOD_MS, MAX_PERIOD_MS = 1, 100  # the send periods the emulator offers
QUALITY_WINDOW = 100  # messages
MIN_JUDGED = 20  # messages judged before the quality can rise above POOR
EXCELLENT_FRACTION, GOOD_FRACTION, FAIR_FRACTION = 0.98, 0.90, 0.70  # answers on time in the window
READY_CYCLES = 20  # messages in MONITORING_READY before the application starts commanding
WAIT_CYCLES = 20  # on-time commanding answers in COMMANDING_WAIT before COMMANDING_ACTIVE


def quality_of(on_time_fraction: float, judged: int) -> ConnectionQuality:
    """The connection quality for a fraction of answers on time among `judged` messages."""
    if judged < MIN_JUDGED or on_time_fraction < FAIR_FRACTION:
        return ConnectionQuality.POOR
    if on_time_fraction < GOOD_FRACTION:
        return ConnectionQuality.FAIR
    if on_time_fraction < EXCELLENT_FRACTION:
        return ConnectionQuality.GOOD
    return ConnectionQuality.EXCELLENT


class SessionPolicy:
    """The robot side's session state and quality, advanced once per monitoring message by record()."""

    def __init__(self, monitor_only: bool = False) -> None:
        self.state = SessionState.MONITORING_WAIT
        self.quality = ConnectionQuality.POOR
        self._window: deque[bool] = deque(maxlen=QUALITY_WINDOW)
        self._monitor_only = monitor_only
        self._commanding_over = False
        self._forced: ConnectionQuality | None = None
        self._in_state = 0  # messages judged in the current state (READY: cycles; COMMANDING_WAIT: good answers)

    def force_quality(self, quality: ConnectionQuality) -> None:
        """From now on report `quality` whatever the answers (the quality-drop fault)."""
        self._forced = quality
        self.quality = quality

    def idle(self) -> None:
        """The robot application closed the FRI session: IDLE for good."""
        self.state = SessionState.IDLE
        self._commanding_over = True

    def stop_commanding(self) -> None:
        """Commanding ends for good (a safety stop): COMMANDING states fall back to MONITORING_READY."""
        self._commanding_over = True
        if self.state in COMMANDING_STATES:
            self._enter(SessionState.MONITORING_READY)

    def _enter(self, state: SessionState) -> None:
        self.state = state
        self._in_state = 0

    def record(self, answered_on_time: bool) -> SessionState:
        """Judge the last message (answered on time and correctly, or not); returns the state for the next."""
        self._window.append(answered_on_time)
        judged = len(self._window)
        forced = self._forced
        self.quality = forced if forced is not None else quality_of(sum(self._window) / judged, judged)
        q, s = self.quality, self.state
        if s == SessionState.IDLE:
            return s
        if s in COMMANDING_STATES and q < ConnectionQuality.GOOD:
            self._commanding_over = True
            self._enter(SessionState.MONITORING_WAIT if q == ConnectionQuality.POOR else SessionState.MONITORING_READY)
        elif s == SessionState.MONITORING_WAIT and q >= ConnectionQuality.GOOD:
            self._enter(SessionState.MONITORING_READY)
        elif s == SessionState.MONITORING_READY:
            if q == ConnectionQuality.POOR:
                self._enter(SessionState.MONITORING_WAIT)
            elif q >= ConnectionQuality.GOOD and not (self._monitor_only or self._commanding_over):
                self._in_state += 1
                if self._in_state >= READY_CYCLES:
                    self._enter(SessionState.COMMANDING_WAIT)
        elif s == SessionState.COMMANDING_WAIT and answered_on_time:
            self._in_state += 1
            if self._in_state >= WAIT_CYCLES:
                self._enter(SessionState.COMMANDING_ACTIVE)
        return self.state
