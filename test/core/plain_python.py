"""Run a script with numba's kernels compiled or as their plain-Python source.

With ``NUMBA_DISABLE_JIT=1`` every ``@njit`` kernel runs as the Python it is written in: the
reference a compiled fast path is tested against. The script prints one JSON document.
"""

import json
import os
import subprocess
import sys


def run_json(script: str, jit: bool, timeout: float = 600.0):
    """The JSON the script printed, run in a fresh interpreter with or without numba's jit."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="0" if jit else "1")
    done = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                          capture_output=True, text=True, timeout=timeout)
    return json.loads(done.stdout)
