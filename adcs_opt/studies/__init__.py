"""Design studies run from the command line (``adcs-opt study NAME``): each a package module with its
folder under ``studies/<name>/`` (README, scenario, script).

* :mod:`adcs_opt.studies.orcasat`: the ORCASat architecture study (seed sections 14-17).
"""

STUDIES = ("orcasat",)
