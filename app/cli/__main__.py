"""`python -m app.cli`: the `cuffguard` command."""

import sys

from app.cli import main

sys.exit(main())
