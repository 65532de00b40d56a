"""Real-time scheduling of the control loop's thread (Linux SCHED_FIFO), where the process may have it.

A real-time session's loop must not wait behind the server, a browser or a map job on the same machine: under
ordinary (CFS) scheduling it did, and a 200 Hz session went to the safe state for late ticks (11 of 200 in one
second) while headless Chromium rendered its patient view on the same 2-core machine (measured). Under
SCHED_FIFO the loop preempts every normal process. It sleeps between ticks (the backend's step), so it uses a
fraction of one core; should it ever spin, the kernel's real-time throttling (sched_rt_runtime_us, 95 % by
default) still leaves the machine to the rest. SCHED_RESET_ON_FORK gives the processes it starts (the log
writer, the zone helper) normal scheduling.

Getting SCHED_FIFO needs CAP_SYS_NICE or an rtprio limit (limits.conf, or the service manager's
LimitRTPRIO=); without it the loop runs at normal priority and says so in the log's metadata. Sessions
simulated as fast as possible never get it (they never sleep).
"""

from __future__ import annotations

import os


def enter_realtime(priority: int) -> str:
    """Put the calling thread under SCHED_FIFO at `priority` (1..99; 0: do not). Never raises; returns what
    it got, for the log: "SCHED_FIFO 50" or "normal (why)"."""
    if priority <= 0:
        return "normal (real-time priority off)"
    if not hasattr(os, "sched_setscheduler"):
        return "normal (no SCHED_FIFO on this platform)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
    except PermissionError:
        return "normal (no permission for SCHED_FIFO: needs CAP_SYS_NICE or an rtprio limit)"
    except OSError as exc:
        return f"normal (SCHED_FIFO refused: {exc})"
    return f"SCHED_FIFO {priority}"


def leave_realtime() -> None:
    """Back to normal scheduling (after the loop: closing the log needs no priority)."""
    if hasattr(os, "sched_setscheduler") and os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
