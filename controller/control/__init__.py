"""The control process: one per session and robot.

messages    the telemetry and log message types (pydantic, one source for MCAP schemas, UDP and browser)
modes       exercise modes (free, fixed_ar, fixed_position) as constraints on the safety input and reference
guard       the command guard every joint-torque command passes through
law         the control law: SafetyController, (robot state, dt) -> joint torque command and everything to log
null_space  the arm's self-motion (7 joints, 6-D task): posture, damping, limit and alignment springs, projected
session_log the MCAP session log (its writer process: log_writer; the scene in Foxglove schemas: log_scene;
            the precision kept: log_precision), chunked, readable after a kill, safe on a full disk
log_reader  reading a session log back for the summary (controller.logs: the researchers API)
telemetry   decimated, never-blocking UDP telemetry out and commands in
commands    the names of the commands the loop takes (shared with the server's supervisor) and their builders
loop        the session loop around a backend, its states (LoopState)
safe_state  the hold (safe state, pause, end of session) and the deadline monitor
zone_swap   new zones built in a helper process and swapped in at a tick boundary
session     a session built from its SessionConfig and run (the module entry point, __main__, calls it)
"""
