"""A library call never hangs a plain script (issue 30 §8): a pool is not started from a main script without
a ``__main__`` guard, and few tasks run in this process anyway."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from jumpopt.workers import IN_PROCESS_MAX_TASKS, main_script_needs_guard, run_tasks

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("text, needs", [
    ("from jumpopt import load_config\ncfg = load_config('x.yaml')\nprint(cfg)\n", True),
    ("import os\n\n\ndef main():\n    print(1)\n\n\nif __name__ == '__main__':\n    main()\n", False),
    ("'''Only definitions.'''\nimport os\nX = 3\n\n\ndef f():\n    return os.getcwd()\n", False),
])
def test_an_unguarded_script_is_detected(tmp_path, text, needs):
    path = tmp_path / "script.py"
    path.write_text(text)
    assert main_script_needs_guard(str(path)) is needs


def test_few_tasks_run_in_this_process():
    import os
    pids, _ = run_tasks(_pid, [()] * IN_PROCESS_MAX_TASKS, workers=2)
    assert set(pids) == {os.getpid()}


def _pid():
    import os
    return os.getpid()


@pytest.mark.slow
def test_the_readme_api_snippet_runs_as_a_script(tmp_path):
    """Pasted into a file and run as a script (no __main__ guard), the README's API tour finishes."""
    readme = (ROOT / "README.md").read_text()
    block = re.findall(r"```python\n(.*?)```", readme, re.S)[0]
    block = block.replace("trials=4", "trials=6")          # more than run in-process anyway: the pool path
    script = tmp_path / "snippet.py"
    script.write_text(block)
    r = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "no 'if __name__" in r.stderr and "Traceback" not in r.stderr
