"""Record ids: whole numbers 1..2**62, and nothing else taken as one (true, 1.0 or "1e0" is not an id).

StrictId   an id in a JSON body: a JSON integer only (pydantic strict)
ID_TEXT    for an id in a path or query, which arrives as text: digits only, then parsed as a number (pydantic's
           own parsing would take "1.0" for 1)
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import BeforeValidator, Field

MAX_ID = 2**62
StrictId = Annotated[int, Field(strict=True, ge=1, le=MAX_ID)]
_DIGITS = re.compile(r"[0-9]{1,19}")


def _id_text(value: object) -> object:
    if isinstance(value, str) and not _DIGITS.fullmatch(value):
        raise ValueError(f"an id is a whole number written in digits, not {value[:40]!r}")
    return value


ID_TEXT = BeforeValidator(_id_text)
