"""Embedded C for a designed controller, and the generated C run in the simulated loop.

* :func:`generate` / :func:`write_code`: portable C99 (``tvsmc_controller.h`` / ``.c``,
  ``example_main.c``, ``Makefile``) from a :class:`~tvsmc.control.SlidingModeController`, double
  or float (``float32=True``), the design baked in as constants (``tvsmc codegen`` on the
  command line);
* :func:`build_shared` and :class:`CController`: the generated C compiled with the system
  compiler and run as the controller of :func:`tvsmc.simulate`, inside the compiled loop;
* :func:`build_controller`: the two in one call;
* :func:`generate_pipeline`: the controller plus the on-target sensor estimator and DAC as one
  ``tvsmc_step`` (encoder counts in, DAC codes out; ``tvsmc codegen --pipeline``).

See docs/codegen.md.
"""

from __future__ import annotations

import os
from pathlib import Path

from .build import ArmSize, CompileError, CompilerNotFound, arm_object_size, build_shared, compile_c, host_compiler
from .ccontroller import CController, CModel
from .emitters import supported
from .generate import FILES, CCode, generate, write_code
from .pipeline import PIPELINE_FILES, generate_pipeline

__all__ = ["generate", "generate_pipeline", "write_code", "CCode", "FILES", "PIPELINE_FILES", "supported", "build_shared", "build_controller",
           "CController", "CModel", "compile_c", "host_compiler", "arm_object_size", "ArmSize", "CompileError",
           "CompilerNotFound"]


def build_controller(controller, workdir: str | os.PathLike, *, float32: bool = False, flags=()) -> CController:
    """Generate the C of ``controller``, build it in ``workdir`` and load it.

    Parameters
    ----------
    controller : SlidingModeController
    workdir : path
        Folder for the sources and the library (created if missing; files are overwritten).
    float32 : bool
        Generate the float build.
    flags : sequence of str
        Extra host compiler flags.

    Returns
    -------
    CController
        Runs the generated C; ``dataclasses.replace(experiment, controller=...)`` puts it in a run.
    """
    workdir = Path(workdir)
    write_code(generate(controller, float32=float32), workdir, force=True)
    return CController(build_shared(workdir, flags=flags))
