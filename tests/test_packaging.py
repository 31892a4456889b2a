"""The lock installs from the public package index alone."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict[str, str]:
    lines = (ROOT / "constraints.txt").read_text().splitlines()
    return dict(line.split("==", 1) for line in lines if line and not line.startswith("#"))


def test_the_lock_pins_every_package_to_one_public_release():
    pins = _pins()
    assert "torch" in pins and "mujoco" in pins
    # a local version label (torch's "+cpu") exists only where a wheel index serves it
    assert {name: v for name, v in pins.items() if not re.fullmatch(r"[0-9][0-9A-Za-z.]*", v)} \
        == {}


def test_make_lock_strips_local_labels():
    # the sed program of `make lock`'s freeze, run on a freeze with a local label
    import subprocess

    recipe = (ROOT / "Makefile").read_text()
    program = re.search(r"sed -E '([^']+)'", recipe).group(1)
    freeze = "numpy==2.4.6\ntorch==2.13.0+cpu\ntriton==3.1.0+git1a2b\n"
    out = subprocess.run(["sed", "-E", program], input=freeze, capture_output=True, text=True,
                         check=True).stdout
    assert out == "numpy==2.4.6\ntorch==2.13.0\ntriton==3.1.0\n"
