"""The rotator-cuff tendons a strain map can hold: the one list of their names.

`Tendon` is the type (for pydantic models and signatures), `TENDONS` its values in the canonical order
(the order of a set's last strain axis when all four are present).
"""

from __future__ import annotations

from typing import Literal, get_args

Tendon = Literal["supraspinatus", "infraspinatus", "subscapularis", "teres_minor"]
TENDONS: tuple[Tendon, ...] = get_args(Tendon)
