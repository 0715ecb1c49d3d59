// Numbers and messages as text, written one way everywhere. Internal to the library.
#pragma once

#include <algorithm>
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

// A library's message (assimp's, urdfdom's) as one line of ours: line breaks
// become spaces, trailing spaces go; "no reason given" when nothing is left.
inline std::string OneLine(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  std::replace(text.begin(), text.end(), '\r', ' ');
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text.empty() ? "no reason given" : text;
}

}  // namespace mimic
