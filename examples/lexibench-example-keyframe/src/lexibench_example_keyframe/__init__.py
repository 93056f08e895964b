"""A trainable third-party keyframe backbone: ``twoview``.

The plugin registers a model class through the ``register_keyframe_models`` hook; the
lexibench backbones plugin does the rest: ``lexibench train policy --backbone twoview``
trains it with the shared loop (samples, SE(3) augmentation, resumable safetensors
checkpoints) and ``lexibench run --backbone twoview`` loads its newest checkpoint.
The model module is imported only when the model is trained or run (torch stays unloaded
for ``lexibench plugins``).
"""

from lexibench.hookspecs import hookimpl

__version__ = "0.1.0"


@hookimpl
def register_keyframe_models(register):
    register("twoview", "lexibench_example_keyframe.model:TwoView",
             "two orthographic virtual views, a small CNN with instruction FiLM (example plugin)")
