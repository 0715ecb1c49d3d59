// Numbers as text, written one way everywhere. Internal to the library.
#pragma once

#include <cstdio>
#include <string>

namespace mimic {

// For messages: the shortest form that reads well (printf's %g: 0.025, 30,
// 1e-07), as an ostream writes a double.
inline std::string FormatNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

// For CSV files: 9 significant digits, enough that a float read back is the
// same float and a double is within 1e-9 of itself relative (%.9g).
inline std::string FormatCsvNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  return buffer;
}

}  // namespace mimic
