"""FATROP's options checked before a solver is built: CasADi's FATROP interface refuses an unknown
name only when the solver first runs ("Fatrop option not supported"), so a config's ``solver.fatrop``
is tried once on a one-variable problem and the refusal becomes a one-line config error."""

from __future__ import annotations

import functools
import json
import re

import casadi as ca

from jumpopt.config.ipopt_options import IpoptOptionError


@functools.lru_cache(maxsize=256)
def _refusal(key: str, value_json: str) -> str | None:
    """What FATROP says of one option (None: taken)."""
    x = ca.SX.sym("x")
    try:
        s = ca.nlpsol("probe", "fatrop", {"x": x, "f": x ** 2, "g": x},
                      {"print_time": False, "structure_detection": "none",
                       "fatrop": {"print_level": 0, "max_iter": 1, key: json.loads(value_json)}})
        s(x0=1.0, lbg=-1.0, ubg=1.0)
    except RuntimeError as exc:
        text = " ".join(str(exc).split())
        if re.search(r"option not supported", text):
            return "an option FATROP has (tol, max_iter, acceptable_iter, mu_init, bound_push, bound_frac, ...)"
        return f"a value FATROP takes for it ({text.split(': ')[-1][:80]})"
    return None


def check_fatrop_options(opts: dict) -> None:
    """Raise :class:`~jumpopt.config.ipopt_options.IpoptOptionError` (key, value, expected) for the first
    option FATROP does not take."""
    for key, value in (opts or {}).items():
        expected = _refusal(str(key), json.dumps(value))
        if expected is not None:
            raise IpoptOptionError(key, value, expected)
