"""decograsp: robotic grasping with perception and control trained separately.

Perception (Mask R-CNN + PCA) turns an RGB frame into object poses on the table; a PPO
policy trained on privileged simulator poses turns those poses into gripper motions. See
``docs/architecture.md`` for the data flow and ``decograsp.loop.system`` for the loop.
"""

import importlib
import importlib.util
import os

# MuJoCo picks its OpenGL backend when it is first imported, from MUJOCO_GL. Without a
# display only EGL (Mesa's llvmpipe on a CPU) works, so default to it before any module of
# ours imports mujoco; set MUJOCO_GL yourself to override.
os.environ.setdefault("MUJOCO_GL", "glfw" if os.environ.get("DISPLAY") else "egl")

# Triton (installed with torch's Linux wheels) and Mesa's llvmpipe each bring an LLVM, and
# triton loaded after a Mesa GL context segfaults the process. Torch loads it lazily, the
# first time an optimizer is made (torch._dynamo), which an experiment run does after its
# renders (the end-to-end baseline trains PPO after the protocols). Loading it first,
# about 0.1 s, is safe in either order.
if importlib.util.find_spec("triton") is not None:
    importlib.import_module("triton")

__version__ = "0.1.0"
