"""Every compiled kernel is loaded before the first control cycle, not inside it.

numba compiles (or loads from its cache) a kernel on its first call. Inside a control
cycle that is a stall of seconds on a busy machine with a cold cache, with the session's
lock held: the console stops answering. So a navigator's ``reset`` warms them all, and this
test checks it in a fresh interpreter (the test process has long warmed everything).
"""

import subprocess
import sys
import textwrap

PROBE = textwrap.dedent(
    """
    import sys
    from numba.core.registry import CPUDispatcher
    from core.nav.registry import make_navigator
    from core.plan import make_planned
    from core.robots import load_robot

    # Called from compiled kernels only, which compile it in: never from Python.
    HELPERS = {"core.plan._search_kernel.segment_cost"}
    robot = load_robot("p3at")
    for mode in ("map", "grid"):
        make_planned(make_navigator("bbfh", robot), robot, mode).reset(None)
    cold = sorted(
        f"{name}.{attr}"
        for name, module in list(sys.modules.items())
        if name.startswith("core.")
        for attr, value in vars(module).items()
        if isinstance(value, CPUDispatcher)
        and value.targetoptions.get("inline") != "always"  # compiled into its callers
        and not value.signatures
        and f"{name}.{attr}" not in HELPERS
    )
    kernels = sum(
        isinstance(v, CPUDispatcher)
        for n, m in list(sys.modules.items()) if n.startswith("core.")
        for v in vars(m).values()
    )
    print(kernels, *cold)
    """
)


def test_a_navigators_reset_loads_every_compiled_kernel() -> None:
    out = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, timeout=600
    ).stdout.split()
    kernels, cold = int(out[0]), out[1:]
    assert kernels >= 5, out  # the grid, layer and search kernels were found at all
    assert cold == [], f"compiled on first use inside a control cycle: {cold}"
