"""The exit statuses of every command, named once (``docs/modelling.md`` documents them).
"""

from __future__ import annotations

EXIT = {"ok": 0, "solve_failed": 1, "bad_input": 2, "verification_failed": 3, "interrupted": 130}

