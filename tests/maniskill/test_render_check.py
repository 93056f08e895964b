"""The clear one-line error when SAPIEN finds no Vulkan render device."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("sapien")

from lexibench.errors import LexibenchError  # noqa: E402


def _no_device_env():
    # An ICD list naming a file that does not exist: the Vulkan loader then finds no driver.
    return {**os.environ, "VK_ICD_FILENAMES": "/nonexistent/lexibench-no-icd.json",
            "VK_DRIVER_FILES": "/nonexistent/lexibench-no-icd.json"}


def test_render_device_found_here():
    from lexibench_plugins.maniskill.render_check import probe_render_device

    assert "Supported: 1" in probe_render_device()


def test_no_render_device_is_one_line_without_traceback():
    out = subprocess.run([sys.executable, "-m", "lexibench_plugins.maniskill.render_check"],
                         capture_output=True, text=True, timeout=120, env=_no_device_env())
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    assert lines[0].startswith("error: no Vulkan render device for SAPIEN: install Mesa >= 24.3 lavapipe "
                               "(Debian 12: bash scripts/install-system.sh, which adds bookworm-backports "
                               "and installs mesa-vulkan-drivers libvulkan1)")


def test_simulator_check_raises_lexibench_error(monkeypatch):
    from lexibench_plugins.maniskill.render_check import NO_DEVICE_MESSAGE
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    for key, value in _no_device_env().items():
        if key.startswith("VK_"):
            monkeypatch.setenv(key, value)
    with pytest.raises(LexibenchError) as info:
        ManiSkillSimulator(sim_backend="cpu").check()
    message = str(info.value)
    assert message.startswith(NO_DEVICE_MESSAGE) and "\n" not in message
