"""serve says clearly when the console's web app has not been built (the API still runs)."""

import os
import subprocess
import sys
import time
from pathlib import Path


def test_serve_without_a_built_web_app_says_how_to_build_it(tmp_path: Path) -> None:
    nfnav = Path(sys.executable).with_name("nfnav")
    env = {**os.environ, "NFNAV_WEB_DIR": str(tmp_path)}  # a folder with no index.html
    err = tmp_path / "err.txt"
    with err.open("w") as log, subprocess.Popen(
        [str(nfnav), "serve", "--port", "0", "--no-3d", "--token", "t"],
        stdout=subprocess.PIPE, stderr=log, text=True, env=env,
    ) as proc:  # fmt: skip
        try:
            assert proc.stdout is not None
            assert proc.stdout.readline().startswith("nfnav console: http://")
            # The note follows on stderr; wait for it on the file (never on stdout, which
            # may have nothing more to say), with a generous deadline for a busy machine.
            deadline = time.monotonic() + 60.0
            while "not built" not in err.read_text() and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    text = err.read_text()
    assert "web app is not built" in text and "make web" in text
