"""Tests of the trainable keyframe backbones (plugins/backbones)."""
