"""C export of the flight software (``adcs-opt codegen``): C99, no heap, libm alone.

:func:`export_scenario` writes a scenario's flight software with its header, build files, example
program, recorded inputs and README; :mod:`adcs_opt.codegen.build` compiles and checks the emitted
folder; :class:`adcs_opt.codegen.sil.CFlightSoftware` runs it in the simulator through ctypes.
"""

from adcs_opt.codegen.csource import CodegenError
from adcs_opt.codegen.emit import EmittedSoftware, emit_flight_software, export_scenario

__all__ = ["CodegenError", "EmittedSoftware", "emit_flight_software", "export_scenario"]
