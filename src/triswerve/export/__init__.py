"""Code generation: the tracker step as a C library for a robot's microcontroller.

``export_c(ExportSpec(params, config), out)`` writes the library; :mod:`.native` builds
and loads it on the host (the tests run it beside the Python tracker), :mod:`.mcu`
cross-compiles it for a Cortex-M4F and runs it in QEMU.
"""

from triswerve.export.generator import ExportSpec, export_c

__all__ = ["ExportSpec", "export_c"]
