"""Which passwords an account may have, in the manner of NIST SP 800-63B-4 (section 3.1.1.2, passwords).

- At least MIN_CHARS = 15 characters: the minimum SP 800-63B-4 sets for a password that is the only factor, as
  every cuffguard login is. Any character may be used, spaces too (a passphrase), up to 1024; no composition
  rules (SP 800-63B-4 forbids requiring mixtures of character kinds).
- Not a commonly used, expected or compromised one: not one of the 30,000 most common passwords (the list the
  `zxcvbn` package ships, FREQUENCY_LISTS["passwords"], from leaked password sets), compared case-insensitively;
  not mostly the account's name or the product's (fewer than 8 characters left without them); and not
  guessable in fewer than 10**8 guesses by zxcvbn's estimator (repeats such as "passwordpassword", sequences,
  keyboard walks, dates, common words).
A refusal says why, and never shows the password.
"""

from __future__ import annotations

from functools import lru_cache

from zxcvbn import zxcvbn
from zxcvbn.frequency_lists import FREQUENCY_LISTS

MIN_CHARS = 15
MAX_CHARS = 1024
MIN_GUESSES_LOG10 = 8.0  # zxcvbn's score 3 and above
ESTIMATE_CHARS = 64  # zxcvbn's time grows with the length: the first 64 characters decide
CONTEXT_WORDS = ("cuffguard",)
MIN_REST_CHARS = 8  # what must remain with the account's and the product's names taken out


@lru_cache(maxsize=1)
def _common() -> frozenset[str]:
    return frozenset(FREQUENCY_LISTS["passwords"])


def password_problem(password: str, username: str) -> str | None:
    """None if `password` may be the password of account `username`, else why not (without the password)."""
    if len(password) < MIN_CHARS:
        return f"a password needs at least {MIN_CHARS} characters (a few words are easiest), got {len(password)}"
    if len(password) > MAX_CHARS:
        return f"a password has at most {MAX_CHARS} characters"
    folded = password.casefold()
    if folded in _common():
        return "this is one of the 30,000 most common passwords; choose another"
    rest = folded
    for word in (username.casefold(), *CONTEXT_WORDS):
        if len(word) >= 3:
            rest = rest.replace(word, "")
    if len(rest) < MIN_REST_CHARS:
        return "a password must not be mostly the account's name or the product's; choose another"
    estimate = zxcvbn(password[:ESTIMATE_CHARS], user_inputs=[username, *CONTEXT_WORDS])
    if float(estimate["guesses_log10"]) < MIN_GUESSES_LOG10:
        warning = str(estimate["feedback"].get("warning") or "it follows a common pattern")
        return f"this password is too easy to guess ({warning.rstrip('.')}); a few unrelated words are better"
    return None
