"""The base class of every error the package raises for bad input.

Each error names the field or key, the value and what is allowed (CONVENTIONS, "Parameters as frozen
dataclasses"). All of them derive from :class:`AdcsOptError`, itself a ``ValueError``, so callers can
catch the package's input errors without catching every ``ValueError`` (a programming error inside the
package, or in a library it calls, is not one of them and is left to propagate).

Under it: :class:`adcs_opt.scenario.ScenarioError` (a scenario key or a CLI option) and the
parameter errors of the models and tools (``SensorParameterError``, ``EstimatorConfigError``,
``WheelGeometryError``, ``CMGGeometryError``, ``MagnetorquerParameterError``, ``MotorParameterError``,
``IgrfInputError``, ``OrbitError``, ``CatalogueError``, ...; ``grep -rn "(AdcsOptError)" adcs_opt``
lists them all). Each class stays importable from the module that defines it.
"""

from __future__ import annotations


class AdcsOptError(ValueError):
    """Bad input to adcs_opt: the message names the field or key, the value and what is allowed."""
