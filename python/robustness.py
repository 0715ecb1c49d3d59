#!/usr/bin/python3
"""robustness.py: generate, track and score every real-motion scenario, two
tables (mimic_analysis/robustness.py; --help for the command line)."""

import sys

from mimic_analysis import robustness

if __name__ == "__main__":
    sys.exit(robustness.main())
