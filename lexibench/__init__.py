"""lexibench: an evaluation harness for keyframe manipulation policies (LexiconVLA protocol)."""

__version__ = "0.1.0"
