#!/usr/bin/python3
"""timing.py: the speed of tracker runs from their stats.csv files
(mimic_analysis/timing.py; --help for the command line).

Runs from the source tree's python/ and from an installed share/mimic/python/:
Python puts a script's own folder first on sys.path, and the mimic_analysis
package sits in that folder.
"""

import sys

from mimic_analysis import timing

if __name__ == "__main__":
    sys.exit(timing.main())
