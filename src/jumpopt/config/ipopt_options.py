"""IPOPT's own option list (names, types, ranges, allowed strings), read from the installed IPOPT.

IPOPT prints its option documentation (``print_options_documentation``, doxygen mode, which names each
option's type and valid range) to standard output from C, so it is read once in a child process and
cached per CasADi version (in memory, and in ``~/.cache/jumpopt`` when that is writable). A config's
``solver.ipopt`` is then checked against it before any solver is built, so a typo is a one-line
config error, not a CasADi assertion later.
"""

from __future__ import annotations

import difflib
import functools
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

_DOC_SCRIPT = (
    "import casadi as ca\n"
    "x = ca.SX.sym('x')\n"
    "s = ca.nlpsol('s', 'ipopt', {'x': x, 'f': x ** 2}, {'print_time': False,\n"
    "    'ipopt.print_options_documentation': 'yes', 'ipopt.print_options_mode': 'doxygen',\n"
    "    'ipopt.print_advanced_options': 'yes'})\n"
    "s(x0=1)\n")


class IpoptOptionError(ValueError):
    def __init__(self, key, value, expected):
        super().__init__(f"{key} = {value!r}: expected {expected}")
        self.key, self.value, self.expected = key, value, expected


@dataclass(frozen=True)
class IpoptOption:
    name: str
    kind: str                      # "real", "integer" or "string"
    lower: float | None = None
    lower_strict: bool = False
    upper: float | None = None
    upper_strict: bool = False
    values: tuple = ()             # allowed strings (empty: any string)


_ANCHOR = re.compile(r"^\\anchor OPT_(\S+)\s*$", re.M)
_RANGE = re.compile(r"The valid range for this (real|integer) option is (.*?) and its default value is")
_BOUND = re.compile(r"^\s*(?:(?P<lo>[-+0-9.eE]+|-inf) (?P<lop>&le;|<) )?(?P<name>\w+)"
                    r"(?: (?P<upp>&le;|<) (?P<hi>[-+0-9.eE]+|\+?inf))?\s*$")


def parse_documentation(text: str) -> dict[str, IpoptOption]:
    """The options of IPOPT's doxygen-mode documentation."""
    out: dict[str, IpoptOption] = {}
    anchors = list(_ANCHOR.finditer(text))
    for k, m in enumerate(anchors):
        name = m.group(1)
        body = text[m.end(): anchors[k + 1].start() if k + 1 < len(anchors) else len(text)]
        r = _RANGE.search(body)
        if r:
            kind, rng = r.group(1), r.group(2)
            lo = hi = None
            lo_s = hi_s = False
            b = _BOUND.match(rng.replace("unrestricted", name)) if rng != "unrestricted" else None
            if b:
                if b.group("lo") and b.group("lo") != "-inf":
                    lo, lo_s = float(b.group("lo")), b.group("lop") == "<"
                if b.group("hi") and "inf" not in b.group("hi"):
                    hi, hi_s = float(b.group("hi")), b.group("upp") == "<"
            out[name] = IpoptOption(name, kind, lo, lo_s, hi, hi_s)
        elif "string option" in body:
            values = tuple(re.findall(r"^ - (\S+?):", body.split("Possible values:")[1], re.M)) \
                if "Possible values:" in body else ()
            out[name] = IpoptOption(name, "string", values=values)
    return out


def _cache_file() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "jumpopt" / f"ipopt-options-casadi-{ca.__version__}.json"


@functools.lru_cache(maxsize=1)
def ipopt_option_table() -> dict[str, IpoptOption]:
    """Every option the installed IPOPT knows (read once per process; cached on disk)."""
    f = _cache_file()
    try:
        data = json.loads(f.read_text())
        return {k: IpoptOption(**v) for k, v in data.items()}
    except (OSError, ValueError, TypeError):
        pass
    r = subprocess.run([sys.executable, "-c", _DOC_SCRIPT], capture_output=True, text=True, timeout=120)
    table = parse_documentation(r.stdout)
    if len(table) < 50:                       # something else went wrong: do not cache, do not check
        return {}
    try:
        f.parent.mkdir(parents=True, exist_ok=True)
        tmp = f.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({k: {**v.__dict__, "values": list(v.values)} for k, v in table.items()}))
        os.replace(tmp, f)
    except OSError:
        pass
    return table


def _range_text(o: IpoptOption) -> str:
    parts = []
    if o.lower is not None:
        parts.append(f"{'>' if o.lower_strict else '>='} {o.lower:g}")
    if o.upper is not None:
        parts.append(f"{'<' if o.upper_strict else '<='} {o.upper:g}")
    return " and ".join(parts)


def check_ipopt_options(options: dict) -> None:
    """Raise :class:`IpoptOptionError` for the first option IPOPT would refuse."""
    if not options:
        return
    table = ipopt_option_table()
    if not table:
        return
    for key, value in options.items():
        o = table.get(key)
        if o is None:
            near = difflib.get_close_matches(str(key), list(table), n=3)
            hint = f" (did you mean {', '.join(near)}?)" if near else ""
            raise IpoptOptionError(key, value, f"an IPOPT option; unknown{hint}")
        if o.kind == "string":
            if not isinstance(value, str):
                raise IpoptOptionError(key, value, f"a string{': one of ' + ', '.join(o.values) if o.values else ''}")
            if o.values and "*" not in o.values and value not in o.values:
                raise IpoptOptionError(key, value, f"one of {', '.join(o.values)}")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise IpoptOptionError(key, value, f"{'an integer' if o.kind == 'integer' else 'a number'}")
        if o.kind == "integer" and not isinstance(value, int):
            raise IpoptOptionError(key, value, "an integer")
        v = float(value)
        bad = (o.lower is not None and (v < o.lower or (o.lower_strict and v == o.lower))) or \
              (o.upper is not None and (v > o.upper or (o.upper_strict and v == o.upper)))
        if bad or v != v:
            raise IpoptOptionError(key, value, f"a number {_range_text(o)}")
