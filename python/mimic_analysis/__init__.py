"""mimic's analysis library: what the Python commands beside this package
(python/evaluate.py, plot.py, report.py, timing.py, check_sequence.py,
mimic_csv.py) do, and what the tests read mimic's files with.

  csv_files   the CSV files' schemas (data/csv_columns.txt) and validating readers
  yaml_files  the YAML files, read with cv2.FileStorage as the C++ side reads them
  png         a PNG file's size, depth and colour type, without decoding it
  sequence    the checks of a sequence folder (check_sequence.py)
  evaluate    the seed's error table against the ground truth (evaluate.py)
  timing      the speed of runs from their stats.csv (timing.py)
  plot        figures of a run (plot.py)
  report      a one-page report of a run (report.py)

Each command module has main(argv=None) -> exit status. Only the standard
library, numpy, matplotlib (plot, report) and cv2 (yaml_files) are used, all
from Debian (python3-numpy, python3-matplotlib, python3-opencv).
"""
