"""Run limits shared by the command line and the executors.

This module imports nothing, so the CLI can show these defaults in ``--help`` without
loading numpy or the executors.
"""

#: Wall-clock seconds an episode may take before it is recorded as ``wall_timeout``
#: (``--episode-timeout``; 0 turns the limit off). Far above any healthy episode here.
DEFAULT_EPISODE_TIMEOUT_S = 900.0
