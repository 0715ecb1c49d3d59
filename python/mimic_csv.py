#!/usr/bin/python3
"""mimic_csv.py: validates mimic's CSV files against their schemas
(mimic_analysis/csv_files.py; --help for the command line).

Runs from the source tree's python/ and from an installed share/mimic/python/:
Python puts a script's own folder first on sys.path, and the mimic_analysis
package sits in that folder.
"""

import sys

from mimic_analysis import csv_files

if __name__ == "__main__":
    sys.exit(csv_files.main())
