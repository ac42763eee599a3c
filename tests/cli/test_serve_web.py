"""serve says clearly when the console's web app has not been built (the API still runs)."""

import os
import subprocess
import sys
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
            for _ in range(4):  # the map line, the token line, then the note on stderr
                if "not built" in err.read_text():
                    break
                proc.stdout.readline()
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    text = err.read_text()
    assert "web app is not built" in text and "make web" in text
