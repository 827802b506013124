"""Run the ORCASat architecture study (the same as ``adcs-opt study orcasat``).

python studies/orcasat/run.py [--quick] [--runs N] [--workers W] [--out DIR] [--resume] [--duration S]
"""

import sys

from adcs_opt.cli import main

if __name__ == "__main__":
    sys.exit(main(["study", "orcasat", *sys.argv[1:]]))
