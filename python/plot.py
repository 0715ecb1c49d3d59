#!/usr/bin/python3
"""plot.py: figures of a tracker run, as PNG files
(mimic_analysis/plot.py; --help for the command line).

Runs from the source tree's python/ and from an installed share/mimic/python/:
Python puts a script's own folder first on sys.path, and the mimic_analysis
package sits in that folder.
"""

import sys

from mimic_analysis import plot

if __name__ == "__main__":
    sys.exit(plot.main())
