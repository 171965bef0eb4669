"""The exit statuses of every command, named once, and the one a command reports for the trust level it
reached (:mod:`jumpopt.check.trust`; ``docs/usage.md`` documents them).

A command assesses up to a level: ``solve``, ``design``, ``sweep`` and ``baseline`` up to *verified on the
model*; ``track`` and ``compare`` (with mismatched trials) up to *robust*. It exits 0 when the plan reaches
the highest level the command assesses, and otherwise says which level it did reach.
"""

from __future__ import annotations

from jumpopt.check.trust import LEVELS

EXIT = {"ok": 0, "solve_failed": 1, "bad_input": 2, "verification_failed": 3, "not_robust": 4, "interrupted": 130,
        "terminated": 143}

#: the exit status for the level reached, when the command assesses up to "robust" / up to "verified"
_BY_LEVEL = {"none": EXIT["solve_failed"], "planned": EXIT["verification_failed"],
             "verified": EXIT["not_robust"], "robust": EXIT["ok"]}


def exit_for_level(level: str, assessed: str) -> int:
    """The exit status of a command that assesses up to ``assessed`` ("planned" with ``--no-verify``,
    "verified" or "robust") and whose plan reached ``level``: 0 when it reached ``assessed``."""
    if LEVELS.index(level) >= LEVELS.index(assessed):
        return EXIT["ok"]
    return _BY_LEVEL[level]
