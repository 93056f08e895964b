"""Keyframe policy backbones (PerAct-, RVT-, RVT-2-, BridgeVLA- and BridgeVLA++-style)."""
