#!/usr/bin/python3
"""evaluate.py: the seed's error table of a tracker run against the ground truth
(mimic_analysis/evaluate.py; --help for the command line).

Runs from the source tree's python/ and from an installed share/mimic/python/:
Python puts a script's own folder first on sys.path, and the mimic_analysis
package sits in that folder.
"""

import sys

from mimic_analysis import evaluate

if __name__ == "__main__":
    sys.exit(evaluate.main())
