// Errors that are the user's: bad configuration or input. The message is one
// line and names the file and the field, so apps/ can print it and exit
// non-zero. Broken invariants inside the library are bugs: MIMIC_CHECK (check.h).
#pragma once

#include <stdexcept>
#include <string>

namespace mimic {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace mimic
