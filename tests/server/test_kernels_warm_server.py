"""The console's own compiled kernels are loaded when its session is made, not in a cycle.

As for the navigator's (tests/plan/test_kernels_warm.py): a kernel compiled (or loaded
from numba's cache) on its first call inside a control cycle stalls it, with the session's
lock held, for seconds on a busy machine with a cold cache. Checked in a fresh interpreter.
"""

import subprocess
import sys
import textwrap

PROBE = textwrap.dedent(
    """
    import sys
    from numba.core.registry import CPUDispatcher
    from server.app import create_app
    from server.settings import load_settings

    create_app(load_settings({"map": "cluttered", "data_dir": ""}, env={}))
    found = [
        (f"{name}.{attr}", bool(value.signatures))
        for name, module in list(sys.modules.items())
        if name.startswith("server.")
        for attr, value in vars(module).items()
        if isinstance(value, CPUDispatcher)
    ]
    print(len(found), *[n for n, warm in found if not warm])
    """
)


def test_making_the_session_loads_the_consoles_compiled_kernels() -> None:
    out = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, timeout=600
    ).stdout.split()
    kernels, cold = int(out[0]), out[1:]
    assert kernels >= 1, out  # the grid's quantisation kernel was found at all
    assert cold == [], f"compiled on first use inside a control cycle: {cold}"
