#!/usr/bin/python3
"""check_sequence.py: validates a sequence folder as mimic-synth writes it
(mimic_analysis/sequence.py; --help for the command line).

Runs from the source tree's python/ and from an installed share/mimic/python/:
Python puts a script's own folder first on sys.path, and the mimic_analysis
package sits in that folder.
"""

import sys

from mimic_analysis import sequence

if __name__ == "__main__":
    sys.exit(sequence.main())
