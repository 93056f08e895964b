"""Fail fast, with one clear line, when SAPIEN cannot find a Vulkan render device.

SAPIEN needs a Vulkan device even for state-only work (render materials are created
when actors are built), so without one every ManiSkill env dies deep inside SAPIEN with
a Vulkan traceback. The probe runs in a subprocess because a broken Vulkan driver can
crash or hang the process that loads it, and because SAPIEN keeps its render system
for the life of the process: probing in-process would commit this process to whatever
the probe found.
"""

from __future__ import annotations

import os
import subprocess
import sys

from lexibench.errors import LexibenchError

#: The one line users see when no device is found (what is missing, how to install it).
NO_DEVICE_MESSAGE = (
    "no Vulkan render device for SAPIEN: install Mesa >= 24.3 lavapipe "
    "(Debian 12: bash scripts/install-system.sh, which adds bookworm-backports and "
    "installs mesa-vulkan-drivers libvulkan1)"
)

# Creating the RenderSystem is exactly what ManiSkill does first; it raises
# "failed to find a rendering device" (no ICD, or Mesa too old for SAPIEN).
_PROBE = (
    "import sapien, sapien.render\n"
    "sapien.render.RenderSystem()\n"
    "print(sapien.render.get_device_summary())\n"
)

_cache: dict[str, str] = {}


def probe_render_device(timeout: float = 120.0) -> str:
    """Return SAPIEN's device summary, or raise LexibenchError with one line if none.

    The result is cached per process and per Vulkan environment (``VK_ICD_FILENAMES``),
    so only the first episode of a worker pays the subprocess start (about a second).
    """
    key = os.environ.get("VK_ICD_FILENAMES", "") + "|" + os.environ.get("VK_DRIVER_FILES", "")
    if key in _cache:
        return _cache[key]
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE],
            capture_output=True,
            text=True,
            timeout=timeout,
            env=os.environ.copy(),
        )
    except subprocess.TimeoutExpired:
        raise LexibenchError(NO_DEVICE_MESSAGE + f" [the device probe hung for {timeout:.0f} s]") from None
    if proc.returncode != 0:
        # Keep the last line of SAPIEN's error as a hint, on the same line.
        tail = (proc.stderr.strip().splitlines() or ["exit status %d" % proc.returncode])[-1]
        if "No module named" in tail:
            raise LexibenchError(f"SAPIEN is not importable here ({tail}): pip install sapien==3.0.3") from None
        raise LexibenchError(f"{NO_DEVICE_MESSAGE} [{tail.strip()}]") from None
    _cache[key] = proc.stdout
    return proc.stdout


def check_render_device() -> None:
    """Raise :class:`LexibenchError` (one line) if SAPIEN finds no render device."""
    probe_render_device()


def main() -> int:
    """Command-line probe: print the device summary, or the one-line error and exit 2."""
    try:
        print(probe_render_device().rstrip())
    except LexibenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
