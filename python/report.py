#!/usr/bin/python3
"""report.py: a one-page report of a tracker run: report.md and report.png
(mimic_analysis/report.py; --help for the command line).

Runs from the source tree's python/ and from an installed share/mimic/python/:
Python puts a script's own folder first on sys.path, and the mimic_analysis
package sits in that folder.
"""

import sys

from mimic_analysis import report

if __name__ == "__main__":
    sys.exit(report.main())
