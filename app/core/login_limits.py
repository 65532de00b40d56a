"""Login rate limits: per account and per address, with a lockout a clinician can lift.

LoginLimiter keeps, in memory (a restart forgets them), for each username tried and each client address:
- an account: its consecutive failed logins; at LoginLimits.account_failures it is locked for account_lock_s
  (every login to it, the right password too, gets 429 until then, or until a clinician lifts the lockout);
  a successful login resets the count;
- an address: its failed logins in the last address_window_s; at address_failures, every login from it gets 429
  until the oldest of them leaves the window.
Logins under way count as failures until they end, so that many sent at once cannot all pass the check before
the first fails. check() is called before any password hashing, so a refused login costs no argon2 work. At most
max_tracked accounts and addresses are remembered (the least recently seen forgotten first), so a flood of made-up
usernames cannot fill the memory. Times are from `clock` (monotonic seconds); `wall` gives the lockouts' end
in UTC for people. Thread-safe.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import TypeVar

from app.core.errors import TooManyRequests

T = TypeVar("T")


@dataclass(frozen=True)
class LoginLimits:
    account_failures: int = 5  # consecutive failed logins that lock an account
    account_lock_s: float = 900.0  # how long a lockout lasts, in s (15 min)
    address_failures: int = 20  # failed logins from one address within the window that block it
    address_window_s: float = 60.0  # the window, in s
    max_tracked: int = 10_000  # accounts and addresses remembered, each


@dataclass
class _Account:
    failures: int = 0
    in_flight: int = 0
    locked_until: float | None = None


@dataclass
class _Address:
    failures: deque[float] = field(default_factory=deque)
    in_flight: int = 0


@dataclass(frozen=True)
class Lockout:
    username: str
    failures: int
    until: datetime  # UTC
    retry_after_s: float


class LoginLimiter:
    """Per-account and per-address login limits (see the module docstring)."""

    def __init__(self, limits: LoginLimits | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        self.limits = limits or LoginLimits()
        self._clock = clock
        self._lock = threading.Lock()
        self._accounts: OrderedDict[str, _Account] = OrderedDict()
        self._addresses: OrderedDict[str, _Address] = OrderedDict()

    def begin(self, username: str, address: str) -> None:
        """Before a login's password is checked: TooManyRequests if the account is locked or the address is
        blocked; else the attempt is under way until failed() or succeeded()."""
        with self._lock:
            now = self._clock()
            account = self._account(username, now)
            if account.locked_until is not None:
                raise TooManyRequests(
                    f"the account {username!r} is locked after {account.failures} failed logins; try again later,"
                    " or ask a clinician to lift the lockout",
                    retry_after_s=account.locked_until - now,
                )
            place = self._address(address, now)
            if len(place.failures) + place.in_flight >= self.limits.address_failures:
                wait = place.failures[0] + self.limits.address_window_s - now if place.failures else 1.0
                raise TooManyRequests(
                    f"too many failed logins from {address} in the last {self.limits.address_window_s:.0f} s;"
                    " try again later",
                    retry_after_s=wait,
                )
            if account.failures + account.in_flight >= self.limits.account_failures:
                raise TooManyRequests(f"too many logins to {username!r} under way; try again", retry_after_s=1.0)
            account.in_flight += 1
            place.in_flight += 1

    def failed(self, username: str, address: str) -> bool:
        """A login that began failed (a wrong password or username); True if this failure locked the account."""
        with self._lock:
            now = self._clock()
            account, place = self._end(username, address, now)
            account.failures += 1
            place.failures.append(now)
            if account.failures >= self.limits.account_failures and account.locked_until is None:
                account.locked_until = now + self.limits.account_lock_s
                return True
            return False

    def abandoned(self, username: str, address: str) -> None:
        """A login that began ended without a verdict (an error, no room in the password pool)."""
        with self._lock:
            self._end(username, address, self._clock())

    def succeeded(self, username: str, address: str) -> None:
        with self._lock:
            account, _ = self._end(username, address, self._clock())
            account.failures = 0

    def lockouts(self) -> list[Lockout]:
        """The accounts locked now, soonest end first."""
        with self._lock:
            now, wall = self._clock(), datetime.now(UTC)
            out = [
                Lockout(name, a.failures, wall + timedelta(seconds=a.locked_until - now), a.locked_until - now)
                for name, a in self._accounts.items()
                if a.locked_until is not None and a.locked_until > now
            ]
        return sorted(out, key=lambda lock: lock.retry_after_s)

    def lift(self, username: str) -> bool:
        """End the lockout of `username` and forget its failures; False if it was not locked."""
        with self._lock:
            now = self._clock()
            account = self._accounts.get(username)
            if account is None or account.locked_until is None or account.locked_until <= now:
                return False
            account.locked_until = None
            account.failures = 0
            return True

    def _end(self, username: str, address: str, now: float) -> tuple[_Account, _Address]:
        account, place = self._account(username, now), self._address(address, now)
        account.in_flight = max(0, account.in_flight - 1)
        place.in_flight = max(0, place.in_flight - 1)
        return account, place

    def _account(self, username: str, now: float) -> _Account:
        account = _remember(self._accounts, username, _Account, self.limits.max_tracked)
        if account.locked_until is not None and account.locked_until <= now:  # the lockout has ended
            account.locked_until = None
            account.failures = 0
        return account

    def _address(self, address: str, now: float) -> _Address:
        place = _remember(self._addresses, address, _Address, self.limits.max_tracked)
        while place.failures and place.failures[0] <= now - self.limits.address_window_s:
            place.failures.popleft()
        return place


def _remember(table: OrderedDict[str, T], key: str, make: Callable[[], T], limit: int) -> T:
    item = table.get(key)
    if item is None:
        item = table[key] = make()
        while len(table) > limit:
            table.popitem(last=False)
    else:
        table.move_to_end(key)
    return item
